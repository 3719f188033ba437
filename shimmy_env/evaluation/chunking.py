"""``max_envs`` for grids bigger than it: the grid's episodes are split into chunks of at most
``max_envs`` envs, rolled out one after the other, and their accumulators joined in order.

Every env is seeded and reset on its own, and the physics gives an env the same float64 state
whatever the batch it runs in (its drivers are bit-identical, :mod:`shimmy_env.physics.drivers`),
so a split rollout gives the same episodes as one vector env over the whole grid, bit for bit
(``tests/evaluation/test_one_answer.py``); a grid within the limit is rolled out exactly as before.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .grid import EvalGrid
from .metrics import _PER_ENV, EpisodeAccumulator
from .rollout import rollout

__all__ = ["concat_accumulators", "n_pieces", "rollout_in_pieces"]


def n_pieces(n_points: int, n_policies: int, max_envs: int) -> int:
    """Rollouts needed for ``n_policies`` x ``n_points`` envs at most ``max_envs`` at once
    (1 when they fit; the policies then share one vector env, as before)."""
    if n_policies * n_points <= max_envs:
        return 1
    per = max(1, int(max_envs) // max(1, n_policies))
    return -(-n_points // per)


def concat_accumulators(parts: Sequence[EpisodeAccumulator]) -> EpisodeAccumulator:
    """The accumulators of ``parts`` (same steps and blocks) as one, envs in order."""
    first = parts[0]
    out = EpisodeAccumulator(sum(p.B for p in parts), first.n_steps, first.n_last, first.block,
                             np.concatenate([p.thr for p in parts]))
    for name in _PER_ENV:
        setattr(out, name, np.concatenate([getattr(p, name) for p in parts]))
    out.env_blocks = np.concatenate([p.env_blocks for p in parts], axis=1)
    out.costs = np.concatenate([p.costs for p in parts], axis=1)
    return out


def rollout_in_pieces(policies: Sequence[Any], V: NDArray[np.float64], F: NDArray[np.float64],
                      S: NDArray[np.float64], seeds: NDArray[np.int64], grid: EvalGrid, T: float,
                      tick: Callable[[int], None] | None, max_envs: int) -> EpisodeAccumulator:
    """:func:`~shimmy_env.evaluation.rollout.rollout` of ``policies`` over the points with at
    most ``max_envs`` envs per vector env; the accumulators in rollout's order (policy-major)."""
    n, P = V.size, len(policies)
    if n_pieces(n, P, max_envs) == 1:
        return rollout(policies, V, F, S, seeds, grid, T, tick)[0]
    per = max(1, int(max_envs) // max(1, P))
    cols: list[list[EpisodeAccumulator]] = [[] for _ in range(P)]
    for i in range(0, n, per):
        sl = slice(i, min(n, i + per))
        acc, _ = rollout(policies, V[sl], F[sl], S[sl], seeds[sl], grid, T, tick)
        m = sl.stop - sl.start
        for p in range(P):
            cols[p].append(acc.select(slice(p * m, (p + 1) * m)))
    return concat_accumulators([a for col in cols for a in col])
