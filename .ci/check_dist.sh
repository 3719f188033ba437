#!/usr/bin/env bash
# Release check: build the sdist and the wheel (the wheel from the sdist), check the sdist's
# file list (no tests; LICENSE, README, pyproject and the package data), install the wheel
# with --no-deps into a temporary target and run it from outside the checkout (the
# dependencies come from the running venv). Fails on a setuptools deprecation warning.
# Usage: bash .ci/check_dist.sh [PYTHON]   (default .venv/bin/python)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${1:-${PY:-.venv/bin/python}}
PY=$(cd "$(dirname "$PY")" && pwd)/$(basename "$PY")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# a clean copy of the source (tracked + untracked-not-ignored files): no egg-info, no caches
mkdir "$tmp/src"
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  git ls-files -z -co --exclude-standard | while IFS= read -r -d '' f; do
    [ -e "$f" ] && printf '%s\0' "$f"
  done | tar --null -T - -cf - | tar -xf - -C "$tmp/src"
else
  tar --exclude=.venv --exclude=runs --exclude='*.egg-info' -cf - . | tar -xf - -C "$tmp/src"
fi

echo "== check_dist: build sdist + wheel"
"$PY" -m build --no-isolation --outdir "$tmp/dist" "$tmp/src" >"$tmp/build.log" 2>&1 || { tail -40 "$tmp/build.log"; exit 1; }
if grep -iE "deprecat|license classifier" "$tmp/build.log"; then
  echo "check_dist: the build printed deprecation warnings (above)" >&2; exit 1
fi
sdist=$(ls "$tmp"/dist/*.tar.gz); wheel=$(ls "$tmp"/dist/*.whl)

echo "== check_dist: sdist file list ($(basename "$sdist"))"
tar -tzf "$sdist" | sed 's|^[^/]*/||' | grep -v '/$' | sort >"$tmp/sdist.txt"
for need in LICENSE README.md docs/pypi.md CHANGELOG.md CITATION.cff pyproject.toml PKG-INFO shimmy_env/__init__.py \
            shimmy_env/py.typed shimmy_env/configs/ppo.yaml shimmy_env/configs/sac.yaml shimmy_env/configs/td3.yaml \
            shimmy_env/policies/ppo_default/model.zip shimmy_env/policies/ppo_default/model_card.json \
            shimmy_env/policies/ppo_default/vecnormalize.npz shimmy_env/policies/ppo_default/meta.json; do
  grep -qxF "$need" "$tmp/sdist.txt" || { echo "check_dist: sdist lacks $need" >&2; exit 1; }
done
if grep -E '^(tests|benchmarks|agents|studies|configs|docs|runs)/|\.pkl$|__pycache__' "$tmp/sdist.txt" | grep -vxF docs/pypi.md; then
  echo "check_dist: the sdist ships files it must not (above)" >&2; exit 1
fi
# (to a file first: `tar | grep -q` fails under pipefail when grep exits before tar is done)
tar -xzOf "$sdist" --wildcards '*/PKG-INFO' >"$tmp/PKG-INFO"
grep -q '^License-Expression: MIT$' "$tmp/PKG-INFO" \
  || { echo "check_dist: PKG-INFO has no License-Expression: MIT" >&2; exit 1; }

echo "== check_dist: install the wheel ($(basename "$wheel")) and run it from outside the checkout"
"$PY" -m pip install --quiet --no-deps --no-compile --target "$tmp/site" "$wheel"
cd "$tmp"
export PYTHONPATH="$tmp/site"
want=$(sed -n 's/^__version__ = "\(.*\)"$/\1/p' "$tmp/src/shimmy_env/__init__.py")
"$PY" - "$tmp/site" "$want" "$tmp/src" <<'PYEOF'
import importlib.metadata as md
import sys
from pathlib import Path

site, want, src = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3])
import shimmy_env
from shimmy_env.control import make_controller
from shimmy_env.resources import CONFIG_NAMES, POLICY_NAMES

assert Path(shimmy_env.__file__).resolve().is_relative_to(site.resolve()), shimmy_env.__file__
assert shimmy_env.__version__ == want, (shimmy_env.__version__, want)
dist = md.distribution("shimmy-damper-env")
assert dist.version == want and dist.metadata["License-Expression"] == "MIT", dict(dist.metadata)
desc = dist.metadata.get_payload() or ""  # the PyPI page: no repository-relative image
assert "Lateral Response of Nonlinear Nose-Wheel" in desc and "](docs/" not in desc and "![" not in desc
# every config and policy of the source tree is in the installed wheel, addressable by name
configs = tuple(sorted(p.stem for p in (src / "shimmy_env" / "configs").glob("*.yaml")))
policies = tuple(sorted(p.parent.name for p in (src / "shimmy_env" / "policies").glob("*/model.zip")))
assert {"ppo", "sac", "td3"} <= set(configs) and "ppo_default" in policies, (configs, policies)
assert CONFIG_NAMES == configs and POLICY_NAMES == policies, (CONFIG_NAMES, configs, POLICY_NAMES, policies)
for name in policies:
    ctrl = make_controller(name)
print("check_dist: installed", dist.version, "from", site, "->", type(ctrl).__name__)
PYEOF
# --- rl-zoo3 enjoy on a converted run (the [zoo] extra; Makefile's EXTRAS install it) ---------------
# A tiny rl_zoo3.train run of NLGShimmy-v0 from the packaged ppo config, converted by
# shimmy_env.train.zoo (model card + vecnormalize.npz), then rl_zoo3.enjoy headless for 50 steps,
# all with the installed wheel. Self-contained: its own folder under $tmp, no other step reads it.
echo "== check_dist: rl_zoo3.enjoy on a run converted by shimmy_env.train.zoo"
zoo="$tmp/zoo"
mkdir "$zoo"
"$PY" - "$zoo/tiny.yaml" <<'PYEOF'
import sys

import yaml

from shimmy_env.resources import config_path

raw = yaml.safe_load(config_path("ppo").read_text())
raw["NLGShimmy-v0"].update(n_timesteps=64, n_envs=1, n_steps=64, batch_size=64, n_epochs=1,
                           policy_kwargs="dict(net_arch=dict(pi=[8], vf=[8]), log_std_init=-1.0)")
with open(sys.argv[1], "w") as f:
    yaml.safe_dump(raw, f)
PYEOF
(cd "$zoo" && OMP_NUM_THREADS=1 MPLBACKEND=Agg "$PY" -m rl_zoo3.train --algo ppo --env NLGShimmy-v0 \
   --gym-packages shimmy_env --conf-file tiny.yaml -f logs --eval-freq -1 --seed 1 >train.log 2>&1) \
  || { tail -30 "$zoo/train.log"; echo "check_dist: rl_zoo3.train failed" >&2; exit 1; }
"$PY" -m shimmy_env.train.zoo "$zoo/logs/ppo/NLGShimmy-v0_1" --trust-pickle >/dev/null \
  || { echo "check_dist: shimmy_env.train.zoo could not convert the run" >&2; exit 1; }
[ -f "$zoo/logs/ppo/NLGShimmy-v0_1/model_card.json" ] && [ -f "$zoo/logs/ppo/NLGShimmy-v0_1/vecnormalize.npz" ] \
  || { echo "check_dist: the converted run has no model card / vecnormalize.npz" >&2; exit 1; }
(cd "$zoo" && OMP_NUM_THREADS=1 MPLBACKEND=Agg "$PY" -m rl_zoo3.enjoy --algo ppo --env NLGShimmy-v0 \
   --gym-packages shimmy_env -f logs --exp-id 1 -n 50 --no-render --deterministic >enjoy.log 2>&1) \
  || { tail -30 "$zoo/enjoy.log"; echo "check_dist: rl_zoo3.enjoy failed" >&2; exit 1; }
echo "check_dist: rl_zoo3.enjoy ran 50 steps of the converted run"
# --- end of the rl-zoo3 enjoy check ------------------------------------------------------------

out=$("$tmp/site/bin/shimmy-env" --version)
[ "$out" = "shimmy-env $want" ] || { echo "check_dist: shimmy-env --version printed '$out'" >&2; exit 1; }
echo "check_dist: OK ($out)"
