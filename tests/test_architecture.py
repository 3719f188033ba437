"""Architecture rules of the package (ARCHITECTURE.md): the layering (a package imports only the
packages below it), no import circles among shimmy_env modules (function-level and TYPE_CHECKING
imports included), no oversized modules, one real-number validator and one literal of the
m/s -> km/h conversion."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "shimmy_env"
MAX_LINES = 650


def _modules(pkg: Path = PKG) -> dict[str, Path]:
    """Dotted module name -> file, for every .py under ``pkg`` (a package is its __init__)."""
    out = {}
    for path in sorted(pkg.rglob("*.py")):
        parts = list(path.relative_to(pkg.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(module: str, is_package: bool, level: int, name: str | None) -> str:
    """Absolute name of ``from <level dots><name> import ...`` inside ``module``."""
    if level == 0:
        return name or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _known(name: str, modules: dict[str, Path]) -> str | None:
    """The longest prefix of ``name`` that is a shimmy_env module."""
    parts = name.split(".")
    while parts:
        cand = ".".join(parts)
        if cand in modules:
            return cand
        parts = parts[:-1]
    return None


def import_graph(pkg: Path = PKG) -> dict[str, set[str]]:
    """Module -> the shimmy_env modules it imports (anywhere in the file), for the package at ``pkg``."""
    modules = _modules(pkg)
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for mod, path in modules.items():
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(mod, is_pkg, node.level, node.module)
                # ``from pkg import sub`` imports the submodule sub when there is one
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            for t in targets:
                k = _known(t, modules)
                if k is not None and k != mod:
                    graph[mod].add(k)
                    # importing a.b.c runs the __init__ of a and a.b first
                    parts = k.split(".")
                    for i in range(1, len(parts)):
                        parent = ".".join(parts[:i])
                        if parent in modules and parent != mod and not mod.startswith(parent + "."):
                            graph[mod].add(parent)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle (as a closed path) or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(u: str) -> list[str] | None:
        state[u] = 1
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                return stack[stack.index(v):] + [v]
            if v not in state:
                found = visit(v)
                if found:
                    return found
        state[u] = 2
        stack.pop()
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def test_the_graph_sees_relative_and_function_level_imports() -> None:
    g = import_graph()
    assert "shimmy_env.evaluation.grid" in g["shimmy_env.evaluation.api"]
    assert "shimmy_env.evaluation.plots" in g["shimmy_env.evaluation.report"]  # imported inside a function
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_no_import_cycles() -> None:
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_no_module_over_the_line_limit() -> None:
    big = {str(p.relative_to(PKG.parent)): n for p in sorted(PKG.rglob("*.py"))
           if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not big, f"modules over {MAX_LINES} lines: {big}"


# ---------------------------------------------------------------------------- layering
#: The stack, bottom first (ARCHITECTURE.md, "Layers"): a package imports only packages before it.
STACK = ("physics", "envs", "control", "evaluation", "train", "scale", "cli")
#: Packages beside the stack (the diagram's validation/ and plotting/ columns) and what they import.
#: validation's figures are drawn by plotting (a function-level import in validation.checks).
#: policies/ (the shipped policies and load_sb3) sits beside control/: it builds envs and reads model
#: cards, and nothing below it imports it.
SIDE = {"plotting": frozenset({"physics"}), "validation": frozenset({"physics", "plotting"}),
        "policies": frozenset({"physics", "envs", "control"})}
#: Shared helper modules, usable by every package above physics; they import only physics, envs
#: (warmup compiles the env kernels) and each other.  A package that imports a helper is checked
#: against everything the helper imports in turn.
HELPERS = frozenset({"common", "plotstyle", "resources", "limits", "provenance", "warmup", "progress",
                     "outlock"})
HELPER_MAY_IMPORT = frozenset({"physics", "envs"})
#: ``python -m shimmy_env`` runs the command line.
TOP = {"__main__": frozenset({"cli"})}
#: Deliberate exceptions (importer module, imported package) -> reason.  Keep this empty; each
#: entry is a debt to pay.
EXCEPTIONS: dict[tuple[str, str], str] = {}


def package_of(module: str) -> str:
    """``shimmy_env.envs.core`` -> ``envs``; ``shimmy_env.common`` -> ``common``; ``shimmy_env`` -> ``""``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def may_import(src: str, dst: str) -> bool:
    """The layering rule between two packages of shimmy_env (``""``: the top-level ``__init__``)."""
    if src == dst:
        return True
    if src == "physics":  # numpy, scipy, numba, the standard library and shimmy_env.physics only
        return False
    if dst == "":  # ENV_ID, __version__; the top-level __init__ imports nothing of the package
        return True
    if dst in HELPERS:
        return True  # checked through what the helper imports (layering_violations)
    if src in HELPERS:
        return dst in HELPER_MAY_IMPORT
    if src in TOP:
        return dst in TOP[src]
    if src in SIDE:
        return dst in SIDE[src]
    if src in STACK:
        if src == STACK[-1]:
            return True  # the command line may use everything
        return dst in STACK and STACK.index(dst) < STACK.index(src)
    return False  # a new package: give it a place in the rules above


def layering_violations(graph: dict[str, set[str]],
                        exceptions: dict[tuple[str, str], str] | None = None) -> list[str]:
    """Every import of ``graph`` (module -> imported modules) the layering forbids, one line per
    (module, forbidden package): direct imports, and what a package reaches through the shared
    helpers it imports.  ``exceptions``: (module, package) pairs let through (default EXCEPTIONS)."""
    exc = EXCEPTIONS if exceptions is None else exceptions
    out = []
    for mod in sorted(graph):
        src = package_of(mod)
        bad: dict[str, tuple[str, str]] = {}  # forbidden package -> (module, import path) reaching it
        seen: set[str] = set()
        todo = [(t, f"{mod} -> {t}") for t in sorted(graph[mod], reverse=True)]
        while todo:
            dst_mod, path = todo.pop()
            if dst_mod in seen:
                continue
            seen.add(dst_mod)
            dst = package_of(dst_mod)
            if not may_import(src, dst) and (mod, dst) not in exc:
                if dst not in bad or dst_mod.startswith(bad[dst][0] + "."):  # name the submodule, not its package
                    bad[dst] = (dst_mod, path)
            if dst in HELPERS and src not in HELPERS:  # what the helper imports, the importer imports
                todo.extend((t, f"{path} -> {t}") for t in sorted(graph.get(dst_mod, ()), reverse=True))
        out += [f"{path} ({src or 'shimmy_env'} may not import {dst or 'shimmy_env'})"
                for dst, (_, path) in sorted(bad.items())]
    return out


def test_the_package_follows_the_layering() -> None:
    bad = layering_violations(import_graph())
    assert not bad, "imports against the layering of ARCHITECTURE.md:\n  " + "\n  ".join(bad)


def test_the_layering_exceptions_are_still_needed() -> None:
    g = import_graph()
    for (mod, pkg), reason in EXCEPTIONS.items():
        assert any(package_of(t) == pkg for t in g.get(mod, set())), \
            f"exception {mod} -> {pkg} is no longer needed ({reason}): remove it"


def test_the_top_level_init_imports_nothing_of_the_package() -> None:
    # importing shimmy_env.physics runs shimmy_env/__init__.py: it must not pull in the upper layers
    assert import_graph()["shimmy_env"] == set()


def test_the_layering_check_finds_planted_violations(tmp_path: Path) -> None:
    """A tmp package with forbidden imports (function-level, relative, through a helper): each is reported."""
    pkg = tmp_path / "shimmy_env"
    files = {
        "__init__.py": "",
        "common.py": "",
        "warmup.py": "from .envs import core\n",
        "physics/__init__.py": "",
        "physics/model.py": "def f():\n    from ..envs import core\n    return core\n",
        "physics/lco/__init__.py": "from ... import common\n",
        "envs/__init__.py": "",
        "envs/core.py": "from ..physics import model\nfrom ..common import x\n",
        "control/__init__.py": "",
        "control/base.py": "import shimmy_env.evaluation.api\n",
        "evaluation/__init__.py": "",
        "evaluation/api.py": "from ..control import base\nfrom .. import warmup\n",
        "plotting/__init__.py": "from .. import warmup\n",
    }
    for name, text in files.items():
        (pkg / name).parent.mkdir(parents=True, exist_ok=True)
        (pkg / name).write_text(text)
    bad = layering_violations(import_graph(pkg), exceptions={})
    assert any(b.startswith("shimmy_env.physics.model -> shimmy_env.envs.core ") for b in bad), bad
    assert any(b.startswith("shimmy_env.physics.lco -> shimmy_env.common ") for b in bad), bad
    assert any(b.startswith("shimmy_env.control.base -> shimmy_env.evaluation.api ") for b in bad), bad
    # plotting may use a helper, but not the env layer the helper imports
    assert any(b.startswith("shimmy_env.plotting -> shimmy_env.warmup -> shimmy_env.envs.core ") for b in bad), bad
    assert len(bad) == 4, bad  # envs -> physics / common and evaluation -> control / warmup are allowed
    exc = {("shimmy_env.control.base", "evaluation"): "planted"}
    assert len(layering_violations(import_graph(pkg), exceptions=exc)) == 3


@pytest.mark.parametrize(("src", "dst", "ok"), [
    ("envs", "physics", True), ("physics", "envs", False), ("control", "evaluation", False),
    ("evaluation", "control", True), ("train", "evaluation", True), ("scale", "train", True),
    ("scale", "cli", False), ("cli", "scale", True), ("cli", "validation", True), ("evaluation", "plotting", False),
    ("validation", "plotting", True), ("plotting", "validation", False), ("validation", "envs", False),
    ("physics", "common", False), ("envs", "common", True), ("warmup", "envs", True),
    ("warmup", "control", False), ("common", "", True), ("physics", "", False), ("__main__", "cli", True),
    ("newpkg", "physics", False),
])
def test_layering_rule(src: str, dst: str, ok: bool) -> None:
    assert may_import(src, dst) is ok


# ---------------------------------------------------------------------------- one of each
def _trees() -> dict[Path, ast.Module]:
    return {p: ast.parse(p.read_text(encoding="utf-8"), filename=str(p)) for p in sorted(PKG.rglob("*.py"))}


def test_one_real_number_validator() -> None:
    """``check_real`` is defined once (shimmy_env/common.py); everything else imports it."""
    defs = [str(p.relative_to(PKG.parent)) for p, tree in _trees().items() for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == "check_real"]
    assert defs == ["shimmy_env/common.py"], defs


#: 3.6 literals that are not the unit conversion: file -> reason.
NOT_A_SPEED = {"shimmy_env/evaluation/plots.py": "a figure height per row [in]"}


def test_one_literal_of_the_speed_conversion() -> None:
    """m/s -> km/h is ``* KMH_PER_MPS`` and km/h -> m/s ``* KMH`` (shimmy_env/physics/params.py): no other
    module writes 3.6."""
    found = sorted({str(p.relative_to(PKG.parent)) for p, tree in _trees().items() for node in ast.walk(tree)
                    if isinstance(node, ast.Constant) and isinstance(node.value, float) and node.value == 3.6})
    assert "shimmy_env/physics/params.py" in found  # the check sees the one it allows
    assert [f for f in found if f != "shimmy_env/physics/params.py" and f not in NOT_A_SPEED] == []
    from shimmy_env.physics import KMH, KMH_PER_MPS

    assert KMH_PER_MPS == 3.6 and KMH == 1.0 / 3.6 and KMH * KMH_PER_MPS == 1.0
