"""Sharded evaluation on Ray: the grid of an :func:`~shimmy_env.evaluation.evaluate` run cut
into shards of consecutive episodes, one Ray task per (chunk of controllers, shard).

Why the merged result equals the local one, bit for bit: episodes are independent; a shard
runs :func:`~shimmy_env.evaluation.api.run_chunk` - the local path's own function - on the
grid points ``lo ... hi - 1`` with their own seeds (``grid.seed + i``, i the grid-point
index) and ``episode`` numbers, and the shards are concatenated in episode order, so every
controller's table is the local table.  The physics of an env does not depend on the batch
it is in; a policy's forward pass may (a matrix product rounds by batch size), so batch
policies see the local batch (:class:`PaddedPolicy`).  What remains assumed: a policy's
action for a row depends only on that row, the batch size and the row's position (true of
the :mod:`shimmy_env.control` laws and SB3 MLP policies; tested).  :func:`~shimmy_env.evaluation.evaluate` then writes
``episodes.csv`` chunk by chunk in the local order and summarises as usual.

Resume per shard: each finished shard is written (by the driver) to
``OUT/shards/<key>.csv`` in the ``episodes.csv`` format, ``key`` a hash of the grid, the
chunk's names and specs, the shard's bounds and the code identity
(:func:`~shimmy_env.provenance.code_identity`; a task on a node with other code refuses);
a re-run reuses those files, and deletes them once their chunk is in ``episodes.csv``
(whose resume then covers it).

A lost node: a shard whose node (or worker process) dies is run again on a node that is
alive (:data:`~shimmy_env.scale.cluster.NODE_RETRIES` times at most).  That is safe because
a shard is a pure function of its inputs (the episodes are seeded by grid-point index) and
writes nothing itself (the driver writes the shard files): the re-run returns the same rows.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..evaluation.api import ChunkRunner, run_chunk
from ..evaluation.grid import EvalGrid
from ..evaluation.results import EpisodeTable
from ..evaluation.store import CODE_FILE, read_episodes_csv, write_csv
from ..provenance import code_identity
from .cluster import NODE_RETRIES, cluster_cpus, require_ray, single_thread, task_options

__all__ = ["SHARD_DIR", "PaddedPolicy", "ray_runner", "remove_empty", "shard_bounds"]

#: Folder of the per-shard results under the output directory.
SHARD_DIR = "shards"


def shard_bounds(n: int, n_shards: int) -> list[tuple[int, int]]:
    """``n_shards`` (at most ``n``) contiguous ranges ``[lo, hi)`` covering ``0 ... n - 1``,
    sizes differing by at most one."""
    k = max(1, min(int(n_shards), int(n)))
    edges = [(i * n) // k for i in range(k + 1)]
    return [(edges[i], edges[i + 1]) for i in range(k)]


def remove_empty(folder: Path | None) -> None:
    """Remove ``folder`` if it exists and holds nothing but the store's code-identity file."""
    if folder is None or not folder.is_dir():
        return
    if [p.name for p in folder.iterdir()] == [CODE_FILE]:
        (folder / CODE_FILE).unlink(missing_ok=True)
    try:
        folder.rmdir()
    except OSError:
        pass


def _shard_key(grid: EvalGrid, names: Sequence[str], specs: Sequence[str], lo: int, hi: int) -> str:
    text = json.dumps({"grid": grid.grid_id, "names": list(names), "specs": list(specs), "lo": lo, "hi": hi,
                       "code": code_identity()})
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _split(table: EpisodeTable, names: Sequence[str], lo: int, hi: int) -> list[EpisodeTable] | None:
    """The rows of ``table`` as one table per name (episodes lo..hi-1 each), or None if incomplete."""
    out = []
    for nm in names:
        sub = table.select(nm)
        if list(sub["episode"]) != list(range(lo, hi)):
            return None
        out.append(sub)
    return out


def _read_shard(path: Path, names: Sequence[str], lo: int, hi: int) -> list[EpisodeTable] | None:
    try:
        return _split(read_episodes_csv(path), names, lo, hi) if path.is_file() else None
    except ValueError:
        return None


def _write_shard(path: Path, tables: Sequence[EpisodeTable]) -> None:
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.unlink(missing_ok=True)
    write_csv(tmp, EpisodeTable.concat(list(tables)))
    os.replace(tmp, path)


class PaddedPolicy:
    """A batch policy that sees the local run's batch: the shard's observations (rows lo ...
    lo + m - 1) are placed at their own rows of a batch of ``n`` (the grid's points; the
    other rows zero) and the actions of those rows returned.

    Why: a neural policy's forward pass (a matrix product) can round differently for a
    different batch size or row position (measured: the packaged PPO policy in shards of 5
    or 6 of 24 episodes), while every row of the product depends only on its own input row.
    Padded, each episode's actions are those of the local run, bit for bit.  Costs one
    full-batch policy call per step and shard (the physics stays sharded).

    Parameters
    ----------
    policy : policy
        ``predict(obs, state, episode_start, deterministic)`` taking batches.
    n : int
        Rows of the local batch (the grid's points).
    lo : int
        Row of the shard's first episode.
    """

    supports_batch = True

    def __init__(self, policy: Any, n: int, lo: int) -> None:
        self.policy, self.n, self.lo = policy, int(n), int(lo)

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        """The actions of the shard's rows (and the padded batch's recurrent state)."""
        m = obs.shape[0]
        sl = slice(self.lo, self.lo + m)
        full = np.zeros((self.n, *obs.shape[1:]), dtype=obs.dtype)
        full[sl] = obs
        start = None
        if episode_start is not None:
            start = np.zeros(self.n, dtype=bool)
            start[sl] = np.asarray(episode_start, dtype=bool)
        a, state = self.policy.predict(full, state=state, episode_start=start, deterministic=deterministic)
        return np.asarray(a)[sl], state


def _padded(policy: Any, n: int, lo: int, m: int) -> Any:
    """:class:`PaddedPolicy` for a batch policy on a proper shard (row-by-row ones and a
    whole-grid shard as they are)."""
    return PaddedPolicy(policy, n, lo) if getattr(policy, "supports_batch", True) and m < n else policy


def _shard_task(policies: Sequence[Any], names: Sequence[str], specs: Sequence[str], grid: EvalGrid, lo: int,
                hi: int, T: float, c_max: float, code: Mapping[str, str] | None = None) -> list[EpisodeTable]:
    """One shard in a Ray task: the chunk's policies on grid points lo..hi-1 (one thread).
    ``code``: the driver's :func:`~shimmy_env.provenance.code_identity`; a node running other
    code refuses (its rows would not be the local run's)."""
    single_thread()
    if code is not None and dict(code) != code_identity():
        import socket

        raise RuntimeError(f"node {socket.gethostname()} runs shimmy_env {code_identity()}, the driver "
                           f"{dict(code)}: install the same package on every node")
    V, F, S = grid.points()
    n = grid.n_points
    seeds = grid.seed + np.arange(n, dtype=np.int64)
    sl = slice(lo, hi)
    pols = [_padded(p, n, lo, hi - lo) for p in policies]
    return run_chunk(pols, names, specs, grid, V[sl], F[sl], S[sl], seeds[sl], T, c_max, None, lo)


def ray_runner(out_dir: str | Path | None = None, *, n_shards: int | None = None,
               resume: bool = True) -> ChunkRunner:
    """A :data:`~shimmy_env.evaluation.api.ChunkRunner` that shards every chunk over Ray.

    Call it inside a Ray session (:func:`~shimmy_env.scale.cluster.ray_session`).

    Parameters
    ----------
    out_dir : str or Path, optional
        The evaluation's output directory: finished shards go to ``out_dir/shards/`` (resume
        per shard).  None: nothing written.
    n_shards : int, optional
        Shards per chunk of controllers (default the cluster's CPU count).
    resume : bool
        Reuse finished shard files (else they are recomputed and overwritten).

    Returns
    -------
    ChunkRunner
    """
    ray = require_ray()
    shard_dir = Path(out_dir) / SHARD_DIR if out_dir is not None else None

    def runner(chunks: Sequence[Sequence[str]], policies: Mapping[str, Any], specs: Mapping[str, str],
               grid: EvalGrid, T: float, c_max: float) -> Iterator[Sequence[EpisodeTable]]:
        bounds = shard_bounds(grid.n_points, n_shards or cluster_cpus())
        task = ray.remote(_shard_task).options(**task_options(max_retries=NODE_RETRIES))
        parts: list[list[list[EpisodeTable] | None]] = []
        paths: list[list[Path | None]] = []
        refs: dict[Any, tuple[int, int]] = {}
        if shard_dir is not None:
            shard_dir.mkdir(parents=True, exist_ok=True)
        for c, chunk in enumerate(chunks):
            sp = [specs[nm] for nm in chunk]
            pols = None
            parts.append([])
            paths.append([])
            for s, (lo, hi) in enumerate(bounds):
                path = shard_dir / f"{_shard_key(grid, chunk, sp, lo, hi)}.csv" if shard_dir is not None else None
                done = _read_shard(path, chunk, lo, hi) if path is not None and resume else None
                parts[c].append(done)
                paths[c].append(path)
                if done is None:
                    pols = ray.put([policies[nm] for nm in chunk]) if pols is None else pols
                    refs[task.remote(pols, list(chunk), sp, grid, lo, hi, T, c_max, code_identity())] = (c, s)
        try:
            for c, chunk in enumerate(chunks):
                while any(p is None for p in parts[c]):
                    ready, _ = ray.wait(list(refs), num_returns=1)
                    for ref in ready:
                        ci, si = refs.pop(ref)
                        tabs = ray.get(ref)
                        parts[ci][si] = tabs
                        path = paths[ci][si]
                        if path is not None:
                            _write_shard(path, tabs)
                got = [p for p in parts[c] if p is not None]
                yield [EpisodeTable.concat([shard[i] for shard in got]) for i in range(len(chunk))]
                # the caller has written the chunk to episodes.csv: its resume covers it now
                for path in paths[c]:
                    if path is not None:
                        path.unlink(missing_ok=True)
                parts[c] = []
            remove_empty(shard_dir)
        finally:
            for ref in refs:
                ray.cancel(ref)

    return runner
