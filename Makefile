# Set-up and the two entry points: `make demo` and `make test` (both create .venv).
PYTHON ?= python3
VENV ?= .venv
# CPU wheel on this machine's disk; override e.g. `make test TORCH_SPEC='torch==2.14.1'`.
TORCH_SPEC ?= torch==2.13.0
EXTRAS ?= train,dev,zoo,docs,scale
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
export OMP_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: install test test-all lint bench demo validate clean docs check-dist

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
	$(PY) -m ruff check shimmy_env agents studies tests benchmarks
	$(PY) -m mypy

## The docs site (site/): regenerates the results blocks of README.md, docs/ and studies/ from
## the results data (unchanged data: unchanged files), runs the quickstart (its figure goes into
## the docs, byte-stable), then `mkdocs build --strict` (a warning fails the build).
docs: install
	$(PY) -m studies.results.blocks
	$(PY) docs/quickstart.py
	$(PY) -m mkdocs build --strict --site-dir site

## The release check: sdist + wheel contents, the wheel installed and run outside the checkout.
check-dist: install
	bash .ci/check_dist.sh $(PY)

bench: install
	$(PY) benchmarks/bench_physics.py

validate: install
	$(PY) -m shimmy_env validate --out runs/demo/validation

## The main job.
## make demo: a short PPO run (~3 min), evaluation of it, the shipped policy and the baselines,
## and the paper validation, all into runs/demo/ (report: runs/demo/eval/report.md).
DEMO_TIMESTEPS ?= 3000000
DEMO_CONTROLLERS := passive:50,passive:100,passive:150,passive:200,scheduled,onoff,clipped,runs/demo/train/model.zip,ppo_default
demo: install
	@echo "== demo 1/3: short PPO training run ($(DEMO_TIMESTEPS) env-steps, config ppo) -> runs/demo/train"
	rm -rf runs/demo/train runs/demo/eval
	$(PY) -m agents.train --config ppo --n-timesteps $(DEMO_TIMESTEPS) --run-dir runs/demo/train
	@echo "== demo 2/3: evaluation of the short run, the shipped policy and the baselines -> runs/demo/eval"
	$(PY) -m shimmy_env evaluate --controllers $(DEMO_CONTROLLERS) --out runs/demo/eval
	@echo "== demo 3/3: paper validation -> runs/demo/validation"
	$(PY) -m shimmy_env validate --out runs/demo/validation
	@echo "== demo done: runs/demo/eval/report.md (figures in runs/demo/eval/), runs/demo/train/learning_curve.png, runs/demo/validation/"

clean:
	rm -rf $(VENV) runs/demo .pytest_cache .mypy_cache .ruff_cache site
