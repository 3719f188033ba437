"""Numba compilation up front: ``python -m shimmy_env.warmup``.

The physics and the environment run numba kernels compiled on first use and cached on disk
(``cache=True``: ``__pycache__`` beside the sources).  The first simulation in a fresh install
(or after an upgrade, which invalidates the cache) therefore spends about 20 s compiling.
:func:`ensure_compiled` says so on stderr when the cache is cold and compiles through the
public API (a short physics simulation, the single and the vector env), so that a progress
bar started after it shows the run's own rate and ETA; the evaluation and training call it
before their progress output.

A cold cache is told from the cache index files numba keeps per kernel: a kernel package
(``shimmy_env.physics``, ``shimmy_env.envs``) none of whose cached kernels has a valid index
on disk will be compiled.  (Kernels only ever inlined into others have no index of their own,
so the test is per package, not per kernel.)
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Sequence
from typing import Any, TextIO

__all__ = ["KERNEL_PACKAGES", "MESSAGE", "cold_packages", "ensure_compiled", "main", "warm_up"]

#: Packages whose modules hold cached numba kernels, and the modules to import to see them all.
KERNEL_PACKAGES = {"shimmy_env.physics": ("shimmy_env.physics",),
                   "shimmy_env.envs": ("shimmy_env.envs.nlg_env", "shimmy_env.envs.vector")}
#: What :func:`ensure_compiled` prints before compiling.
MESSAGE = "shimmy_env: compiling kernels (first run only, about 20 s) ..."


def _cached_kernels() -> dict[str, list[Any]]:
    """Cached numba dispatchers of each kernel package, by package."""
    from numba.core.dispatcher import Dispatcher

    for mods in KERNEL_PACKAGES.values():
        for m in mods:
            importlib.import_module(m)
    out: dict[str, list[Any]] = {pkg: [] for pkg in KERNEL_PACKAGES}
    for name, mod in list(sys.modules.items()):
        pkg = next((p for p in KERNEL_PACKAGES if name == p or name.startswith(p + ".")), None)
        if pkg is None or mod is None:
            continue
        for obj in vars(mod).values():
            if isinstance(obj, Dispatcher) and hasattr(getattr(obj, "_cache", None), "_cache_file"):
                if all(obj is not k for k in out[pkg]):
                    out[pkg].append(obj)
    return out


def _has_index(kernel: Any) -> bool:
    try:
        return bool(kernel._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba internals changed: treat as unknown (warm)
        return True


def cold_packages() -> list[str]:
    """Kernel packages that will compile on first use (none of their kernels is cached)."""
    return [pkg for pkg, kernels in _cached_kernels().items() if kernels and not any(map(_has_index, kernels))]


def warm_up() -> float:
    """Compile (or load from the cache) the kernels of a simulation, the single env and the
    vector env by running each briefly; returns the wall time [s]."""
    import gymnasium as gym
    import numpy as np

    import shimmy_env  # noqa: F401 - registers the env
    from shimmy_env.envs.vector import NLGShimmyVectorEnv
    from shimmy_env.physics import KMH, NLGParams, simulate

    t0 = time.perf_counter()
    simulate(NLGParams(theta_fp=5e-4), V=150 * KMH, t_end=0.05)
    env = gym.make("NLGShimmy-v0")
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(1, dtype=np.float32))
    env.close()
    venv = NLGShimmyVectorEnv(num_envs=2)
    venv.reset(seed=0)
    for _ in range(3):
        venv.step(np.zeros((2, 1), dtype=np.float32))
    venv.close()
    return time.perf_counter() - t0


def ensure_compiled(stream: TextIO | None = None, *, force: bool = False) -> bool:
    """Compile now, with a line on ``stream`` (default stderr), if the kernel cache is cold.

    Returns
    -------
    bool
        True if it compiled (the cache was cold, or ``force``).
    """
    if not force and not cold_packages():
        return False
    out = sys.stderr if stream is None else stream
    print(MESSAGE, file=out, flush=True)
    dt = warm_up()
    print(f"shimmy_env: kernels ready ({dt:.1f} s)", file=out, flush=True)
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m shimmy_env.warmup [--force]``: compile the kernels if the cache is cold."""
    parser = argparse.ArgumentParser(prog="python -m shimmy_env.warmup",
                                     description="Compile shimmy_env's numba kernels into the on-disk cache.")
    parser.add_argument("--force", action="store_true", help="run the warm-up even if the cache looks warm")
    args = parser.parse_args(argv)
    cold = cold_packages()
    if not ensure_compiled(force=args.force):
        print("shimmy_env: kernel cache is warm (nothing to compile)")
    elif not cold:
        print("shimmy_env: kernel cache was warm")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
