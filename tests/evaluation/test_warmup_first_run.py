"""First run (issue #15): a cold numba cache is detected and announced before compiling, so
the evaluation's progress bar starts after it; a warm cache prints nothing."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from shimmy_env import warmup

ROOT = Path(__file__).resolve().parents[2]


def _fresh_copy(tmp_path: Path) -> Path:
    dst = tmp_path / "pkg"
    shutil.copytree(ROOT / "shimmy_env", dst / "shimmy_env", ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def _env(path: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(path), OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")
    return env


def test_fresh_install_is_cold(tmp_path: Path) -> None:
    pkg = _fresh_copy(tmp_path)
    code = "from shimmy_env.warmup import cold_packages; print(','.join(cold_packages()))"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(pkg), capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert set(out.stdout.strip().split(",")) == set(warmup.KERNEL_PACKAGES)


def test_warm_cache_prints_nothing() -> None:
    warmup.warm_up()  # this checkout's cache: compiled (or loaded) now
    assert warmup.cold_packages() == []
    buf = io.StringIO()
    assert warmup.ensure_compiled(buf) is False and buf.getvalue() == ""
    assert warmup.main([]) == 0


@pytest.mark.slow
def test_cold_cache_is_announced_then_compiled(tmp_path: Path) -> None:
    pkg = _fresh_copy(tmp_path)
    first = subprocess.run([sys.executable, "-m", "shimmy_env.warmup"], cwd=tmp_path, env=_env(pkg),
                           capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stderr[-2000:]
    assert warmup.MESSAGE in first.stderr and "kernels ready" in first.stderr
    second = subprocess.run([sys.executable, "-m", "shimmy_env.warmup"], cwd=tmp_path, env=_env(pkg),
                            capture_output=True, text=True, timeout=300)
    assert warmup.MESSAGE not in second.stderr and "warm" in second.stdout
