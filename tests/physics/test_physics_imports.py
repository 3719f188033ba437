"""shimmy_env.physics knows nothing about reinforcement learning.

* It imports and simulates in a fresh interpreter in which gymnasium, torch and
  stable_baselines3 cannot be imported, and importing it loads neither torch nor SB3.
* Every module of the package imports (at module level and inside functions) only numpy,
  scipy, numba, the standard library and the package itself.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PHYSICS = REPO / "shimmy_env" / "physics"
FORBIDDEN = ("gymnasium", "gym", "torch", "stable_baselines3")
ALLOWED_THIRD_PARTY = {"numpy", "scipy", "numba"}

PUBLIC_API = ["NLGParams", "KMH", "simulate", "simulate_batch", "sweep", "critical_speed",
              "eigen_analysis", "state_matrix", "derivative", "paper_initial_state",
              "pack_coefficients", "run_windows", "dead_zone", "bind_windows", "equilibrium_accel", "entry_point",
              "hub_acceleration", "hub_accel", "COEF_INDEX", "STATE_INDEX", "STAT_INDEX", "REC_INDEX",
              "set_num_threads", "get_num_threads"]


def _fresh(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                         timeout=120, env={"PATH": "/usr/bin:/bin", "OMP_NUM_THREADS": "1",
                                           "PYTHONPATH": str(REPO), "HOME": str(Path.home())})
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_fresh_interpreter_starts_clean() -> None:
    """Control: the probe itself does not see the modules before the import."""
    res = _fresh("import sys, json; print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
                 f"{FORBIDDEN!r})))")
    assert res == []


_BLOCKER = (
    "import sys, importlib.abc\n"
    "class _Block(importlib.abc.MetaPathFinder):\n"
    "    def find_spec(self, name, path=None, target=None):\n"
    f"        if name.split('.')[0] in {FORBIDDEN!r}:\n"
    "            raise ImportError('blocked for the test: ' + name)\n"
    "        return None\n"
    "sys.meta_path.insert(0, _Block())\n"
)


def test_physics_works_with_the_rl_stack_unimportable() -> None:
    """With gymnasium, torch and SB3 made unimportable, the physics imports and simulates.

    (``import shimmy_env`` registers the environment with gymnasium when gymnasium is
    there; the physics must not need it.)
    """
    code = _BLOCKER + (
        "import json\n"
        "import shimmy_env.physics as ph\n"
        f"api = {PUBLIC_API!r}\n"
        "missing = [n for n in api if not hasattr(ph, n)]\n"
        "r = ph.simulate(ph.NLGParams(theta_fp=5e-4), 150 * ph.KMH, 0.2)\n"
        "print(json.dumps({'missing': missing, 'n': len(r.t), 'failed': r.failed}))\n"
    )
    res = _fresh(code)
    assert res["missing"] == []
    assert res["n"] > 1000 and res["failed"] is False


def test_import_physics_loads_no_torch_or_sb3() -> None:
    code = (
        "import sys, json\n"
        "import shimmy_env.physics\n"
        "bad = sorted({m.split('.')[0] for m in sys.modules} & {'torch', 'stable_baselines3'})\n"
        "print(json.dumps({'bad': bad}))\n"
    )
    assert _fresh(code)["bad"] == []


def _imports(path: Path, max_level: int | None = None) -> list[tuple[str, int, bool]]:
    """(top-level module name, line, at module level?) of every import; '.' for an import
    inside shimmy_env.physics (relative ones that do not climb out of it included: at most
    ``max_level`` dots, by default 1 + the depth of ``path`` below physics/)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    if max_level is None:
        try:  # a module of physics/<sub>/ may go up len(<sub>) + 1 levels and stay in physics
            max_level = len(path.relative_to(PHYSICS).parent.parts) + 1
        except ValueError:
            max_level = 1
    top_level = {id(n) for n in tree.body}
    # imports directly under `if TYPE_CHECKING:` / try blocks at module level count as module level
    for n in tree.body:
        if isinstance(n, (ast.If, ast.Try)):
            top_level |= {id(m) for m in ast.walk(n)}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(a.name.split(".")[0], node.lineno, id(node) in top_level) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            name = "." if 0 < node.level <= max_level else (node.module or "").split(".")[0]
            if node.level > max_level:
                name = "." * node.level + (node.module or "")  # out of the physics: never allowed
            if not node.level and node.module and node.module.startswith("shimmy_env.physics"):
                name = "."
            found.append((name, node.lineno, id(node) in top_level))
    return found


MODULES = sorted(PHYSICS.rglob("*.py"))


def test_physics_modules_exist() -> None:
    names = {p.relative_to(PHYSICS).as_posix() for p in MODULES}
    assert {"__init__.py", "params.py", "model.py", "layout.py", "newmark.py", "drivers.py", "windows.py",
            "jit.py", "threads.py", "analysis.py", "simulation.py", "results.py", "lco/__init__.py",
            "lco/shooting.py", "lco/continuation.py", "lco/folds.py", "lco/describing_function.py"} <= names


def test_physics_modules_are_at_most_600_lines() -> None:
    long = {p.relative_to(PHYSICS).as_posix(): n for p in MODULES if (n := len(p.read_text().splitlines())) > 600}
    assert long == {}


def _violations(module_level: bool) -> list[str]:
    allowed = ALLOWED_THIRD_PARTY | set(sys.stdlib_module_names) | {"."}
    bad = []
    for path in MODULES:
        for name, line, top in _imports(path):
            if top == module_level and name not in allowed:
                bad.append(f"{path.relative_to(REPO)}:{line} imports {name}")
    return bad


def test_module_level_imports_are_numpy_scipy_numba_stdlib_only() -> None:
    assert _violations(module_level=True) == []


def test_function_level_imports_are_numpy_scipy_numba_stdlib_only() -> None:
    """Lazy imports inside functions count too: the package must not need other packages."""
    assert _violations(module_level=False) == []


def test_the_static_check_detects_a_violation(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("import numpy as np\nfrom . import x\nimport gymnasium\n\ndef g():\n    import torch\n")
    assert _imports(f) == [("numpy", 1, True), (".", 2, True), ("gymnasium", 3, True), ("torch", 6, False)]



def test_the_static_check_detects_a_relative_import_out_of_the_physics(tmp_path: Path) -> None:
    """In physics/lco/, ``from ..model`` stays in the physics, ``from ...common`` leaves it."""
    f = tmp_path / "m.py"
    f.write_text("from ..model import state_matrix\nfrom . import shooting\nfrom ...common import check_real\n")
    assert _imports(f, max_level=2) == [(".", 1, True), (".", 2, True), ("...common", 3, True)]
    assert _imports(PHYSICS / "lco" / "shooting.py") == _imports(PHYSICS / "lco" / "shooting.py", max_level=2)


@pytest.mark.parametrize("name", FORBIDDEN)
def test_forbidden_names_are_not_stdlib(name: str) -> None:
    assert name not in sys.stdlib_module_names
