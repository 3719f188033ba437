"""The frozen state of envs of the batched core: :class:`CoreState` (taken by
:meth:`NLGShimmyCore.snapshot <shimmy_env.envs.core.NLGShimmyCore.snapshot>`, written back by
:meth:`~shimmy_env.envs.core.NLGShimmyCore.restore`).

What planning controllers, tree search and MPPI ask of an environment (MuJoCo's and Brax's
state get / set): copy a state, try actions from it in many copies, go back.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..physics import NLGParams
from . import layout as lo

__all__ = ["CoreState", "generator_of"]


def generator_of(state: Mapping[str, Any]) -> np.random.Generator:
    """A new generator whose bit generator has ``state`` (a ``bit_generator.state`` dict)."""
    bg = getattr(np.random, str(state["bit_generator"]))()
    bg.state = dict(state)
    return np.random.Generator(bg)


@dataclass(frozen=True, eq=False)
class CoreState:
    """A frozen copy of everything a step or a reset of k envs of the batched core
    (:class:`~shimmy_env.envs.core.NLGShimmyCore`) reads or writes: its ``snapshot(rows)``
    takes it, its ``restore(rows, state)`` writes it back into k envs, or broadcasts a state of
    one env into any number of envs (one state seeds B copies).

    Restored envs continue bit for bit as the envs the state was taken from: the same actions
    give the same observations, rewards, flags and infos, and their next resets draw the same
    episodes (the reset generators' states are in the state).  Every array is a read-only copy,
    so one state can be restored any number of times.  k is the number of envs in the state.

    Attributes
    ----------
    x : ndarray (k, 5)
        Physical state [y m, theta rad, y' m/s, theta' rad/s, Delta m].
    coef : ndarray (k, N_COEF)
        Packed gear coefficients of each episode (its parameters, free play theta_fp [rad]).
    V, c_sh : ndarray (k,)
        Forward speed [m/s] and applied damper coefficient [N m s/rad] of the physics' window.
    E : ndarray (N_E, k)
        The per-env rows ``layout.E_NAMES``: the actuator state (commanded and applied C_Sh,
        the MR coil current), theta_ref, V, the speed-profile flag, L, the episode's noise key
        (the counter-based generator of the sensor noise, the runway disturbances and the
        runway track: its draws are functions of the key and the step), the step counter
        (episode time = steps * T) and the runway track's lateral position [m].
    profile : ndarray (k, P)
        Each episode's speed profile [m/s per step] (P = 1 while no episode has one).
    acc : ndarray (k, 2)
        y'' [m/s^2], theta'' [rad/s^2] at the end of the last step or reset.
    stats : ndarray (k, 1, N_STATS)
        The last step's window statistics (``physics.STAT_NAMES``).
    fail : ndarray (k,) int64
        Substep of the last step's physical failure (-1: none).
    obs : ndarray (k, n_obs) float32
        The last reset's observations (the core's ``reset_observations()``).
    held : ndarray (d, k, n_delayed) float32
        The measurement-delay history, oldest reading first (d = ``measurement_delay_steps``,
        the columns ``layout.DELAYED_COLS``; d = 0 without a delay).
    ic_scale : ndarray (k,)
        Signed initial-condition scale of the last reset (reset info).
    rng_states : tuple of dict
        ``bit_generator.state`` of each env's reset-sampling generator (the core's ``rngs``).
    episode_params : tuple of NLGParams or None
        Per-episode gear parameters from the reset options (None: the base parameters).

    Not in the state: the configuration (the state restores into a core of the same
    observation mode, delay and profile length; the restored envs run under that core's
    constants), the time limit, and what the adapters keep around the core: the vector env's
    pending autoresets (it recomputes them from ``fail`` and the step counter), the render
    history, SB3's pending seeds and reset options, Gymnasium wrappers' counters.
    """

    x: NDArray[np.float64]
    coef: NDArray[np.float64]
    V: NDArray[np.float64]
    c_sh: NDArray[np.float64]
    E: NDArray[np.float64]
    profile: NDArray[np.float64]
    acc: NDArray[np.float64]
    stats: NDArray[np.float64]
    fail: NDArray[np.int64]
    obs: NDArray[np.float32]
    held: NDArray[np.float32]
    ic_scale: NDArray[np.float64]
    rng_states: tuple[dict[str, Any], ...]
    episode_params: tuple[NLGParams | None, ...]

    def __post_init__(self) -> None:
        k = self.x.shape[0]
        per_row = {"x": self.x, "coef": self.coef, "V": self.V, "c_sh": self.c_sh, "profile": self.profile,
                   "acc": self.acc, "stats": self.stats, "fail": self.fail, "obs": self.obs,
                   "ic_scale": self.ic_scale}
        for name, a in per_row.items():
            if not isinstance(a, np.ndarray) or a.ndim < 1 or a.shape[0] != k:
                raise ValueError(f"CoreState.{name} must be an array of {k} rows")
        if self.E.shape != (lo.N_E, k) or self.held.ndim != 3 or self.held.shape[1] != k:
            raise ValueError(f"CoreState.E must be ({lo.N_E}, {k}) and held (d, {k}, n): got {self.E.shape}, "
                             f"{self.held.shape}")
        if len(self.rng_states) != k or len(self.episode_params) != k:
            raise ValueError(f"CoreState.rng_states and episode_params must hold {k} entries")
        for f in fields(self):
            a = getattr(self, f.name)
            if isinstance(a, np.ndarray):
                a.flags.writeable = False

    @property
    def num_envs(self) -> int:
        """k, the number of envs in the state."""
        return int(self.x.shape[0])

    def repeat(self, n: int) -> CoreState:
        """The state with every env repeated ``n`` times in a row (k * n envs: env 0 n times,
        then env 1, ...): one restore seeds n copies of each env (e.g. a planner's samples)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n = {n!r} must be an integer >= 1")
        per_env = {f.name: np.repeat(getattr(self, f.name), n, axis=0) for f in fields(self)
                   if isinstance(getattr(self, f.name), np.ndarray) and f.name not in ("E", "held")}
        return CoreState(**per_env, E=np.repeat(self.E, n, axis=1), held=np.repeat(self.held, n, axis=1),
                         rng_states=tuple(r for r in self.rng_states for _ in range(n)),
                         episode_params=tuple(p for p in self.episode_params for _ in range(n)))

    @property
    def steps(self) -> NDArray[np.float64]:
        """Steps taken in each env's episode (time = steps * control period)."""
        return self.E[lo.E_STEP]
