# Set-up and the two entry points: `make demo` and `make test` (both create .venv).
PYTHON ?= python3
VENV ?= .venv
# CPU wheel on this machine's disk; override e.g. `make test TORCH_SPEC='torch==2.14.1'`.
TORCH_SPEC ?= torch==2.13.0
EXTRAS ?= train,dev,zoo
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
export OMP_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: install test test-all lint bench demo validate clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "$(TORCH_SPEC)"
	$(PY) -m pip install --quiet -e ".[$(EXTRAS)]"
	touch $(STAMP)

install: $(STAMP)

## The test suite (fast tests; `make test-all` adds the slow ones).
test: install
	$(PY) -m pytest -q -m "not slow"

test-all: install
	$(PY) -m pytest -q

lint: install
	$(PY) -m ruff check shimmy_env agents tests benchmarks
	$(PY) -m mypy

bench: install
	$(PY) benchmarks/bench_physics.py

validate: install
	$(PY) -m shimmy_env validate --out runs/demo/validation

## The main job.
demo: install
	$(PY) -m shimmy_env validate --out runs/demo/validation

clean:
	rm -rf $(VENV) runs/demo .pytest_cache .mypy_cache .ruff_cache
