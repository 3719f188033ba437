"""The wheel installs one top-level package, ``shimmy_env``, with the packaged configs and
policies inside it (and no pickle)."""

from __future__ import annotations

import importlib.metadata as md
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: What a build reads: the project file, the readme, the package.
BUILD_INPUTS = ("pyproject.toml", "README.md", "LICENSE", "MANIFEST.in", "setup.cfg")
#: Files of a packaged policy folder that the wheel ships when present.
POLICY_FILES = ("model.zip", "model_card.json", "vecnormalize.npz", "meta.json")


def _have_build_backend() -> bool:
    """pyproject.toml's build requirement (setuptools >= 77, for the SPDX ``license``) is installed here."""
    try:
        major = int(md.version("setuptools").split(".")[0])
    except (md.PackageNotFoundError, ValueError):
        return False
    return major >= 77


def test_wheel_holds_only_shimmy_env_with_its_data(tmp_path: Path) -> None:
    if not (ROOT / "pyproject.toml").is_file():
        pytest.skip("not a source checkout")
    # build from a clean copy: no stale build/ or egg-info, no caches
    src = tmp_path / "src"
    src.mkdir()
    for name in BUILD_INPUTS:
        if (ROOT / name).is_file():
            shutil.copy2(ROOT / name, src / name)
    shutil.copytree(ROOT / "shimmy_env", src / "shimmy_env",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", str(src), "-w", str(tmp_path / "whl")]
    if _have_build_backend():
        cmd.append("--no-build-isolation")  # the build back-end is here: no package index needed
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (whl,) = (tmp_path / "whl").glob("*.whl")
    names = set(zipfile.ZipFile(whl).namelist())
    tops = {n.split("/")[0] for n in names}
    assert {t for t in tops if not t.endswith(".dist-info")} == {"shimmy_env"}
    (top_level,) = [n for n in names if n.endswith(".dist-info/top_level.txt")]
    assert zipfile.ZipFile(whl).read(top_level).decode().split() == ["shimmy_env"]
    for name in ("ppo", "sac", "td3"):
        assert f"shimmy_env/configs/{name}.yaml" in names
    policies = [p for p in (ROOT / "shimmy_env" / "policies").iterdir() if (p / "model.zip").is_file()]
    assert policies, "no packaged policy"
    for pol in policies:
        for f in POLICY_FILES:
            if (pol / f).is_file():
                assert f"shimmy_env/policies/{pol.name}/{f}" in names
    assert {"shimmy_env/py.typed", "shimmy_env/train/__init__.py", "shimmy_env/train/__main__.py"} <= names
    assert not [n for n in names if n.endswith(".pkl")]
