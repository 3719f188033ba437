"""Sharded physics sweeps on Ray (``shimmy-env sweep --executor ray``): the speeds of a
:func:`shimmy_env.physics.sweep` cut into shards, one Ray task each (1 CPU, one numba
thread), and the shards' results joined along the speed axis.  Every run of the grid is
independent and the shards keep each run's own speed, free play, C_Sh and initial state, so
the result is the local one.

Resume per shard: with ``out_dir`` every finished shard is saved to
``out_dir/shards/sweep-<key>.npz`` (plain arrays, no pickle; ``key`` a hash of the
parameters, the shard's speeds, the free plays, the dampers and the options) and reused by a
re-run; the files are deleted once the whole sweep is merged.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .cluster import NODE_RETRIES, cluster_cpus, require_ray, single_thread, task_options
from .shards import SHARD_DIR, remove_empty, shard_bounds

__all__ = ["sharded_sweep"]


def _arrays(res: Any) -> dict[str, Any]:
    """The per-run metric arrays of a sweep result (shape (n_speeds, n_free_play, n_c_sh))."""
    return {f.name: getattr(res, f.name) for f in dataclasses.fields(res)
            if isinstance(getattr(res, f.name), np.ndarray) and getattr(res, f.name).ndim == 3}


def _shard_task(params: Any, speeds_mps: Any, fps: Sequence[float], cs: Sequence[float], kw: dict[str, Any]) -> Any:
    single_thread()
    from ..physics import sweep

    return sweep(params, speeds_mps, fps, cs, **kw)


def _key(params: Any, speeds: Any, fps: Sequence[float], cs: Sequence[float], kw: dict[str, Any]) -> str:
    text = json.dumps({"params": repr(params), "speeds": [float(v) for v in speeds], "fps": [float(f) for f in fps],
                       "cs": [float(c) for c in cs], "kw": {k: repr(v) for k, v in sorted(kw.items())}})
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _load(path: Path, params: Any, fps: Sequence[float], cs: Sequence[float]) -> Any:
    """A shard saved by :func:`sharded_sweep` (None if unreadable)."""
    from ..physics import SweepResult

    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k not in ("speeds_mps", "t_end")}
            return SweepResult(speeds_mps=z["speeds_mps"], free_plays_rad=np.asarray(fps, dtype=float),
                               c_sh=np.asarray(cs, dtype=float), t_end=float(z["t_end"]), params=params, **arrays)
    except (OSError, ValueError, KeyError, TypeError):
        return None


def sharded_sweep(params: Any, speeds_mps: Any, free_plays_rad: Sequence[float], c_sh: Sequence[float], *,
                  n_shards: int | None = None, out_dir: str | Path | None = None, resume: bool = True,
                  **kwargs: Any) -> Any:
    """:func:`shimmy_env.physics.sweep` cut by speeds into Ray tasks (inside a Ray session).

    Parameters
    ----------
    params : NLGParams
    speeds_mps : array_like
        Forward speeds [m/s].
    free_plays_rad, c_sh : sequences of float
        Free plays [rad] and dampers [N m s/rad].
    n_shards : int, optional
        Shards (default the cluster's CPU count, at most the number of speeds).
    out_dir : str or Path, optional
        Where finished shards are kept for a resumed run (``out_dir/shards/``).
    resume : bool
        Reuse finished shard files.
    **kwargs
        The other arguments of :func:`shimmy_env.physics.sweep` (``t_end``, ``dtau``, ...;
        no ``progress``).

    Returns
    -------
    SweepResult
        The same as ``sweep(params, speeds_mps, free_plays_rad, c_sh, **kwargs)``.
    """
    ray = require_ray()
    V = np.atleast_1d(np.asarray(speeds_mps, dtype=float))
    fps, cs = list(free_plays_rad), list(c_sh)
    bounds = shard_bounds(V.size, n_shards or cluster_cpus())
    folder = Path(out_dir) / SHARD_DIR if out_dir is not None else None
    paths = [folder / f"sweep-{_key(params, V[lo:hi], fps, cs, kwargs)}.npz" if folder else None
             for lo, hi in bounds]
    # a shard is a pure function of its speeds and writes nothing itself: safe to re-run on a lost node
    task = ray.remote(_shard_task).options(**task_options(max_retries=NODE_RETRIES))
    refs = {}
    parts: list[Any] = [None] * len(bounds)
    for i, ((lo, hi), path) in enumerate(zip(bounds, paths)):
        if resume and path is not None and path.is_file():
            parts[i] = _load(path, params, fps, cs)
        if parts[i] is None:
            refs[task.remote(params, V[lo:hi], fps, cs, dict(kwargs))] = i
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
    try:
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                i = refs.pop(ref)
                parts[i] = ray.get(ref)
                path = paths[i]
                if path is not None:
                    tmp = path.with_name(path.stem + f".tmp{os.getpid()}.npz")
                    np.savez(tmp, speeds_mps=parts[i].speeds_mps, t_end=parts[i].t_end, **_arrays(parts[i]))
                    os.replace(tmp, path)
    finally:
        for ref in refs:
            ray.cancel(ref)
    first = parts[0]
    merged = {k: np.concatenate([_arrays(p)[k] for p in parts], axis=0) for k in _arrays(first)}
    out = dataclasses.replace(first, speeds_mps=np.concatenate([p.speeds_mps for p in parts]),
                              free_plays_rad=np.asarray(fps, dtype=float), c_sh=np.asarray(cs, dtype=float),
                              **merged)
    for path in paths:
        if path is not None:
            path.unlink(missing_ok=True)
    remove_empty(folder)
    return out
