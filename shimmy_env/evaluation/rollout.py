"""The rollout: every policy's episodes, and the representative time histories, run in ONE
native vector env through one code path.

Policies whose ``predict`` takes batches (every law of :mod:`shimmy_env.control` and
SB3 models) get a slice of the vector env's observations; a policy with
``supports_batch = False`` is wrapped by :class:`RowByRow`, which calls it once per env with
a batch of one (``obs.shape[0] == 1``) and keeps one recurrent state per env, so it sees
exactly what it would see episode by episode in a single env.  The env runs for exactly
``t_end / control_period`` steps with the time limit set to that length, so no autoreset
interferes; an episode that terminates early is cut at its failure step (the accumulators
ignore the steps after it).  A policy with ``attach_env(core, rows)`` (the privileged planner
``mpc_oracle``) is given the vector env's core and its rows after the reset.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..common import ENV_ID
from ..control import ControllerConfig, PolicyLike
from .grid import EvalGrid
from .metrics import COST_COLUMNS, EpisodeAccumulator
from .results import Trace

__all__ = ["TRACE_CHANNELS", "RowByRow", "make_vec_env", "probe", "rollout", "trace_of"]

#: Per-step time-history channels a traced rollout records: theta at the end of the step
#: [rad], max abs(theta) [rad], max abs(hub lateral acceleration) [g], applied C_Sh [N m s/rad].
TRACE_CHANNELS: tuple[str, ...] = ("theta", "theta_absmax", "hub_accel_g", "c_sh")


def make_vec_env(num_envs: int, n_steps: int, env_kwargs: Mapping[str, Any]) -> Any:
    """``NLGShimmy-v0`` as a native vector env of ``num_envs`` envs, time limit ``n_steps``."""
    import gymnasium as gym

    return gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        max_episode_steps=n_steps, **dict(env_kwargs))


def probe(env_kwargs: Mapping[str, Any]) -> tuple[ControllerConfig, float, tuple[int, ...]]:
    """Controller config, control period [s] and observation shape of the env with these kwargs."""
    from ..envs.core import NLGShimmyCore

    core = NLGShimmyCore(1, **dict(env_kwargs))
    return ControllerConfig.from_env(core), float(core.control_period_s), tuple(core.observation_space.shape)


class RowByRow:
    """A policy that cannot take batches, applied to a batch one row at a time.

    ``predict(obs (B, n_obs), state, episode_start (B,))`` calls the wrapped policy B times
    with ``obs[i:i + 1]``, ``episode_start[i:i + 1]`` and env i's own recurrent state; the
    returned state is the list of those states.
    """

    supports_batch = True

    def __init__(self, policy: PolicyLike) -> None:
        self.policy = policy

    def predict(self, obs: NDArray[np.float32], state: Any = None, episode_start: NDArray[np.bool_] | None = None,
                deterministic: bool = True) -> tuple[NDArray[np.float64], list[Any]]:
        """Actions (B, 1) and the per-env states."""
        B = obs.shape[0]
        states: list[Any] = [None] * B if state is None else list(state)
        start = np.zeros(B, dtype=bool) if episode_start is None else np.asarray(episode_start, dtype=bool)
        out = np.zeros((B, 1))
        for i in range(B):
            a, states[i] = _predict(self.policy, obs[i:i + 1], states[i], start[i:i + 1], deterministic)
            out[i] = a[0]
        return out, states


def _predict(policy: PolicyLike, obs: NDArray[np.float32], state: Any, start: NDArray[np.bool_],
             deterministic: bool = True) -> tuple[NDArray[np.float64], Any]:
    a, state = policy.predict(obs, state=state, episode_start=start, deterministic=deterministic)
    return np.asarray(a, dtype=np.float64).reshape(obs.shape[0], -1)[:, :1], state


def _batched(policy: PolicyLike) -> PolicyLike:
    return policy if getattr(policy, "supports_batch", True) else RowByRow(policy)


def rollout(policies: Sequence[PolicyLike], V: NDArray[np.float64], F: NDArray[np.float64],
            S: NDArray[np.float64], seeds: NDArray[np.int64], grid: EvalGrid, T: float,
            tick: Callable[[int], None] | None = None,
            trace: bool = False) -> tuple[EpisodeAccumulator, dict[str, NDArray[np.float64]]]:
    """Run len(policies) x n episodes in one vector env (policy p gets envs p*n ... (p+1)*n - 1).

    Parameters
    ----------
    policies : sequence of policies
        ``predict(obs, state, episode_start, deterministic)``; non-batch ones are wrapped in
        :class:`RowByRow`.
    V, F, S : ndarray (n,)
        Speed [km/h], free play [rad] and IC scale of every grid point.
    seeds : ndarray (n,)
        Env seeds.
    grid : EvalGrid
    T : float
        Control period [s].
    tick : callable, optional
        Called with 1 after every step (progress).
    trace : bool
        Also record the :data:`TRACE_CHANNELS`, each (n_steps, P * n).

    Returns
    -------
    EpisodeAccumulator, dict
        Accumulators of the P * n envs and the traces (empty unless ``trace``).
    """
    n = V.size
    pols = [_batched(p) for p in policies]
    P = len(pols)
    B = P * n
    n_steps, n_last, block = grid.step_counts(T)
    env = make_vec_env(B, n_steps, grid.env_kwargs)
    tr: dict[str, NDArray[np.float64]] = {}
    try:
        Vt, Ft, St = np.tile(V, P), np.tile(F, P), np.tile(S, P)
        obs, _ = env.reset(seed=[int(s) for s in np.tile(seeds, P)],
                           options={"speed_kmh": Vt, "free_play_rad": Ft, "ic_scale": St})
        for p, pol in enumerate(pols):  # a privileged planner (mpc_oracle) reads its envs' own state
            attach = getattr(pol, "attach_env", None)
            if callable(attach):
                attach(env.unwrapped.core, np.arange(p * n, (p + 1) * n))
        acc = EpisodeAccumulator(B, n_steps, n_last, block, grid.suppression_ratio * Ft)
        codec = env.unwrapped.codec if hasattr(env, "unwrapped") else env.codec
        mode = getattr(env, "observation_mode", "state")
        if trace:
            tr = {k: np.zeros((n_steps, B)) for k in TRACE_CHANNELS}
        states: list[Any] = [None] * P
        start = np.ones(n, dtype=bool)
        actions = np.zeros((B, 1), dtype=np.float32)
        for k in range(n_steps):
            for p, pol in enumerate(pols):
                sl = slice(p * n, (p + 1) * n)
                a, states[p] = _predict(pol, obs[sl], states[p], start)
                actions[sl] = a
            start = np.zeros(n, dtype=bool)
            obs, _, term, _, info = env.step(actions)
            c = np.asarray(info["C_Sh"], dtype=float)
            th = np.asarray(info["theta_absmax_rad"], dtype=float)
            hub = np.asarray(info["hub_accel_absmax_g"], dtype=float)
            costs = np.stack([np.asarray(info[name], dtype=float) for name in COST_COLUMNS])
            acc.add(k, c, np.asarray(info["damper_power"], dtype=float), th, hub, np.asarray(term, dtype=bool), T,
                    costs)
            if trace:
                tr["theta"][k] = codec.decode(obs, mode)["theta"]
                tr["theta_absmax"][k] = th
                tr["hub_accel_g"][k] = hub
                tr["c_sh"][k] = c
            if tick is not None:
                tick(1)
    finally:
        env.close()
    return acc, tr


def trace_of(name: str, tr: Mapping[str, NDArray[np.float64]], col: int, v: float, fp: float, s: float,
             t: NDArray[np.float64]) -> Trace:
    """The :class:`Trace` of env ``col`` of a traced rollout (grid point ``v`` [km/h], ``fp``
    [rad], IC scale ``s``; ``t`` the step end times [s])."""
    return Trace(controller=name, speed_kmh=float(v), free_play_rad=float(fp), ic_scale=float(s), t=t,
                 theta=tr["theta"][:, col].copy(), theta_absmax=tr["theta_absmax"][:, col].copy(),
                 hub_accel_g=tr["hub_accel_g"][:, col].copy(), c_sh=tr["c_sh"][:, col].copy())
