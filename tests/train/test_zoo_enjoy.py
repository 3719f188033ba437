"""``python -m rl_zoo3.enjoy`` on an rl-zoo3 run of NLGShimmy-v0 converted by
``shimmy_env.train.zoo`` runs headless, and every distribution it imports is declared by the
package's ``[zoo]`` extra (or its dependencies): with only ``pip install
shimmy-damper-env[zoo]``, enjoy once failed on ``import requests`` (rl_zoo3.load_from_hub)."""

from __future__ import annotations

import importlib.metadata as md
import importlib.util
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
# rl_zoo3 is run in subprocesses only (importing it patches Gymnasium's TimeLimit for later tests)
if importlib.util.find_spec("rl_zoo3") is None:
    pytest.skip("the [zoo] extra (rl_zoo3) is not installed", allow_module_level=True)

from packaging.requirements import Requirement  # noqa: E402

from shimmy_env.train.zoo import main as zoo_main  # noqa: E402
from tests.train.tiny_config import tiny_zoo_run, zoo_env  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
POLICY_KWARGS = "dict(net_arch=dict(pi=[8], vf=[8]), log_std_init=-1.0)"
#: Run in the subprocess: block the modules of every undeclared distribution (argv[1], JSON), as
#: if only the declared ones were installed; run enjoy's main; print the top-level modules it
#: imported, as JSON on the last line.
ENJOY = """
import json, runpy, sys

blocked = frozenset(json.loads(sys.argv[1]))


class Undeclared:
    # a meta-path finder that does not see the blocked modules (as if not installed)

    def __init__(self, finder):
        self.finder = finder

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in blocked:
            return None
        find = getattr(self.finder, "find_spec", None)
        return None if find is None else find(name, path, target)

    def __getattr__(self, attr):
        return getattr(self.finder, attr)


sys.meta_path[:] = [Undeclared(f) for f in sys.meta_path]
sys.argv = ["enjoy", *sys.argv[2:]]
try:
    runpy.run_module("rl_zoo3.enjoy", run_name="__main__")
finally:
    print(json.dumps(sorted({m.split(".")[0] for m in list(sys.modules)})))
"""


@pytest.fixture(scope="module")
def converted_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = tiny_zoo_run(tmp_path_factory.mktemp("zoo_enjoy"), seed=1, n_envs=1, n_timesteps=64,
                       policy_kwargs=POLICY_KWARGS)
    assert zoo_main([str(run), "--trust-pickle"]) == 0
    assert (run / "model_card.json").is_file() and (run / "vecnormalize.npz").is_file()
    return run


def _declared_distributions() -> set[str]:
    """Normalised names of every distribution that ``shimmy-damper-env[train,zoo]`` pulls in
    (the base dependencies and both extras, then their requirements, recursively)."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"]
    todo = [(Requirement(r), "") for r in [*project["dependencies"], *extras["train"], *extras["zoo"]]]
    seen: set[str] = set()
    while todo:
        req, extra = todo.pop()
        if req.marker is not None and not req.marker.evaluate({"extra": extra}):
            continue
        name = req.name.lower().replace("_", "-")
        key = f"{name}[{','.join(sorted(req.extras))}]"
        if key in seen:
            continue
        seen.add(key)
        try:
            dist = md.distribution(req.name)
        except md.PackageNotFoundError:
            continue
        for sub in dist.requires or []:
            for ex in ("", *sorted(req.extras)):
                todo.append((Requirement(sub), ex))
    return {k.split("[")[0] for k in seen}


def _undeclared_modules() -> list[str]:
    """Top-level modules installed here whose distributions ``[train,zoo]`` does not pull in."""
    declared = _declared_distributions()
    return sorted(m for m, dists in md.packages_distributions().items()
                  if m not in sys.stdlib_module_names and m != "shimmy_env"
                  and not any(d.lower().replace("_", "-") in declared for d in dists))


def test_declared_distributions_follow_the_extras() -> None:
    declared = _declared_distributions()
    assert {"rl-zoo3", "stable-baselines3", "gymnasium", "requests", "sb3-contrib", "huggingface-hub"} <= declared
    assert "ray" not in declared and "mkdocs" not in declared  # other extras stay out
    assert "ray" in _undeclared_modules() or importlib.util.find_spec("ray") is None


def test_enjoy_runs_headless_with_only_the_declared_distributions(converted_run: Path) -> None:
    logs = converted_run.parent.parent
    exp_id = converted_run.name.rsplit("_", 1)[1]
    proc = subprocess.run([sys.executable, "-c", ENJOY, json.dumps(_undeclared_modules()), "--algo", "ppo", "--env",
                           "NLGShimmy-v0", "--gym-packages", "shimmy_env", "-f", str(logs), "--exp-id", exp_id,
                           "-n", "50", "--no-render", "--deterministic"], cwd=converted_run.parent, env=zoo_env(),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"Loading {logs}" in proc.stdout or "Loading" in proc.stdout, proc.stdout[-2000:]
    modules = json.loads(proc.stdout.strip().splitlines()[-1])
    assert "rl_zoo3" in modules and "requests" in modules  # enjoy's hub import is what needed requests
