"""The batched core of ``NLGShimmy-v0``: all per-step environment logic, written once.

:class:`NLGShimmyCore` holds ``B`` independent episodes of the free-play NLG model and
implements everything an environment step does *around* the physics: the action ->
damper mapping, the actuator lag and rate limit, the speed profile, runway disturbances,
the physics window (:func:`shimmy_env.physics.bind_windows`, ``n_sub`` substeps per
control step; the physics picks its driver by batch size), the observation, reward and
termination, and the episode sampling at reset (:mod:`shimmy_env.envs.episodes`).

* the single environment :class:`~shimmy_env.envs.nlg_env.NLGShimmyEnv` is this core with B = 1,
* the Gymnasium vector environment :class:`~shimmy_env.envs.vector.NLGShimmyVectorEnv` is
  this core with B = ``num_envs`` (next-step autoreset),
* the SB3 adapter :class:`~shimmy_env.envs.sb3_vec.NLGShimmySB3VecEnv` is this core with
  same-step autoreset.

There are no model equations here.  A step is three compiled calls whatever B is
(:func:`~shimmy_env.envs.kernels.pre_step`, the physics, :func:`~shimmy_env.envs.kernels.post_step`),
and no Python loop runs over the batch except in resets.  The arrays the kernels share
are private; their rows and columns are named in :mod:`shimmy_env.envs.layout`, and the
envs read them through the accessors (:meth:`NLGShimmyCore.states`, ...).

Performance notes (the single env must step faster than CartPole through ``gym.make``):
the compiled entry points of the kernels are bound once (skipping numba's per-call type
dispatch; the physics through ``bind_windows``), the output rows and the per-env
quantities (``E``, one row per quantity, contiguous over envs) are padded apart (4 KiB
aliasing) and handed to the kernels as C-contiguous arrays.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any, NoReturn

import numpy as np
from gymnasium import spaces
from numba import types as nbtypes
from numpy.typing import NDArray

from ..physics import (
    KMH,
    KMH_PER_MPS,
    NLGParams,
    bind_windows,
    entry_point,
    equilibrium_accel,
    pack_coefficients,
    paper_initial_state,
)
from . import kernels as kn
from . import layout as lo
from .config import SPEED_PROFILES, THETA_REF_FLOOR, EnvConfig, RewardWeights, SensorNoise, resolve_params
from .episodes import OPTION_KEYS, draw_episodes
from .layout import INFO_KEYS, REWARD_TERM_KEYS
from .observation import ObservationCodec
from .state import CoreState, generator_of

__all__ = [
    "NLGShimmyCore", "CoreViews", "CoreState",
    # the former public names of this module, re-exported from their homes (config, layout,
    # episodes) so that ``from shimmy_env.envs.core import ...`` keeps working
    "RewardWeights", "SensorNoise", "INFO_KEYS", "REWARD_TERM_KEYS", "OPTION_KEYS", "SPEED_PROFILES",
    "THETA_REF_FLOOR", "resolve_params",
]

_CONFIG_FIELDS = frozenset(EnvConfig.field_names())
_F32 = np.dtype(np.float32)
_F64 = np.dtype(np.float64)


def _padded(B: int) -> int:
    """Row length of the (rows, B) arrays the kernels stream through: B + 8, so that their
    rows are not exactly 4 KiB apart (which aliases in the L1 cache) when B is a multiple of 512."""
    return B + 8


def _read_only(a: NDArray[Any]) -> NDArray[Any]:
    v = a.view()
    v.flags.writeable = False
    return v


class CoreViews:
    """Read-only views shared by the single env, the vector env and the SB3 adapter
    (each holds its :class:`NLGShimmyCore` as ``self.core``)."""

    core: NLGShimmyCore

    @property
    def codec(self) -> ObservationCodec:
        """The observation codec (``codec.decode(obs, mode)`` gives SI values)."""
        return self.core.codec

    @property
    def c_min(self) -> float:
        """Lower damper bound [N m s/rad]."""
        return self.core.c_min

    @property
    def c_max(self) -> float:
        """Upper damper bound [N m s/rad]."""
        return self.core.c_max

    @property
    def observation_mode(self) -> str:
        """``"state"`` or ``"sensor"``."""
        return self.core.observation_mode

    @property
    def config(self) -> EnvConfig:
        """The validated configuration."""
        return self.core.config

    def action_for(self, c_sh: float) -> NDArray[np.float32]:
        """The action that commands damper coefficient ``c_sh`` [N m s/rad] (clipped to the
        range; with ``mr_saturation`` > 0 the current that gives it on the damper's curve); the
        same for every env of a batch (SB3: ``venv.env_method("action_for", 50.0)``)."""
        if not math.isfinite(float(c_sh)):
            raise ValueError(f"c_sh = {c_sh!r} must be finite")
        a = kn.action_of_coefficient(float(c_sh), self.c_min, self.c_max, self.config.mr_saturation)
        return np.array([float(a)], dtype=np.float32)


class NLGShimmyCore:
    """B episodes of ``NLGShimmy-v0`` advanced together (see the module docstring).

    Parameters
    ----------
    num_envs : int
        B, >= 1.
    config : EnvConfig, optional
        The configuration; keyword arguments (the fields of :class:`EnvConfig`, the
        constructor arguments of :class:`~shimmy_env.envs.nlg_env.NLGShimmyEnv`) override
        its values (or the defaults).

    Attributes
    ----------
    num_envs, n_obs : int
    config : EnvConfig
    codec : ObservationCodec
    c_min, c_max : float
        Damper range [N m s/rad].
    control_period_s, substep_s : float
        Control period and integrator substep [s]; ``n_sub`` substeps per step.
    observation_space, action_space : gymnasium.spaces.Box
        Spaces of one env.
    rngs : list of numpy.random.Generator
        Per-env generators (set by :meth:`seed_rows` / :meth:`set_rng`).
    """

    def __init__(self, num_envs: int = 1, config: EnvConfig | None = None, **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r} must be an integer >= 1")
        B = self.num_envs = int(num_envs)
        cfg = self.config = EnvConfig.from_kwargs(config, **kwargs)
        p = self.base_params = cfg.base_params
        # the configuration's values most users read
        self.c_min: float = cfg.c_min
        self.c_max: float = cfg.c_max
        self.control_period_s: float = cfg.control_period_s
        self.dtau: float = cfg.dtau
        self.n_sub = cfg.n_sub
        self.substep_s = cfg.substep_s
        self.observation_mode: str = cfg.observation_mode
        self.sensor_noise: SensorNoise = cfg.sensor_noise
        self.reward_weights: RewardWeights = cfg.reward
        self.max_speed_kmh: float = cfg.max_speed_kmh
        self.theta_limit_rad: float = cfg.theta_limit_rad
        self.y_limit_m = cfg.y_limit
        self.codec = cfg.codec()
        self.n_obs = n_obs = lo.N_OBS[cfg.observation_mode]
        low, high = lo.observation_bounds(cfg.observation_mode, cfg.v_obs_max)
        self.observation_space = spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32),
                                            dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

        self._cfg = cfg.config_vector()
        self._base_coef = pack_coefficients(p)[0]
        self._base_ic = paper_initial_state(p)
        # state of the batch (the kernels' and the physics' arrays, never rebound)
        self._x = np.zeros((B, 5))
        self._coef = np.repeat(self._base_coef[None], B, axis=0)
        self._V = np.zeros((B, 1))
        self._csh = np.full((B, 1), self.c_min)
        # one row per quantity, contiguous over envs; the kernels get the padded base (rows
        # 8 floats longer than B: rows exactly 4 KiB apart would alias in the L1 cache, and a
        # C-contiguous array lets the compiler vectorise over envs)
        self._E_full = np.zeros((lo.N_E, _padded(B)))
        self._E = self._E_full[:, :B]
        self._E[lo.E_THREF] = 1.0
        self._E[lo.E_L] = p.L
        self._E[lo.E_CAPP] = self.c_min
        self._E[lo.E_CUR] = self.c_min
        self._stats = np.zeros((B, 1, 5))
        self._acc = np.zeros((B, 2))
        self._fail = np.full(B, -1, dtype=np.int64)
        self._prof = np.zeros((B, 1))
        self._obs = np.zeros((B, n_obs), dtype=np.float32)
        self._episode_params: list[NLGParams | None] = [None] * B  # None: base_params
        self._params_cache: dict[int, NLGParams] = {}
        self.rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(B)]
        self._ic_scale = np.zeros(B)
        self.started = False
        self._obs_size = B * n_obs
        self._flags_shape = (2, B)
        self._out_shape = (lo.N_OUT, _padded(B))
        self._last_out: Any = None
        self._last_base: Any = None
        # read-only views handed out by the accessors (made once)
        self._views = {name: _read_only(a) for name, a in (
            ("x", self._x), ("obs", self._obs), ("acc", self._acc), ("V", self._V[:, lo.W0]),
            ("fp", self._coef[:, lo.COEF_THETA_FP]), ("steps", self._E[lo.E_STEP]), ("c", self._csh[:, lo.W0]))}
        # compiled entry points, bound once
        post = kn.post_step
        self._post = entry_point(post, (self._cfg, self._E_full, self._x, self._stats, self._acc, self._fail,
                                        np.empty(B * n_obs, dtype=np.float32), self._new_out_full(),
                                        self.new_flags()))
        self._post_args = (self._cfg, self._E_full, self._x, self._stats, self._acc, self._fail)
        # the physics call as a zero-argument callable (it picks its driver for B)
        self._adv = bind_windows(self._x, self._coef, self._V, self._csh, self.substep_s, self.n_sub,
                                 stats=self._stats, acc_out=self._acc, fail_step=self._fail,
                                 theta_limit=self.theta_limit_rad, y_limit=self.y_limit_m)
        self._set_pre_args()
        # the runway track input (a separate kernel: the no-input path is the v0 code)
        self._track_args = (self._cfg, self._E_full, self._coef, self._x) if cfg.track_rms_m > 0.0 else None
        # measurement delay: a ring of the last d readings of the delayed columns (slot
        # _held_i is the oldest); None without a delay, so the default path is unchanged
        d = cfg.measurement_delay_steps
        self._delay_cols = np.array(lo.DELAYED_COLS[cfg.observation_mode], dtype=np.intp)
        self._held = np.zeros((d, B, self._delay_cols.size), dtype=np.float32) if d > 0 else None
        self._held_fresh = np.zeros((B, self._delay_cols.size), dtype=np.float32)  # scratch of _delay
        self._held_i = 0

    def __getattr__(self, name: str) -> Any:
        """The other configuration values (``core.speed_range_kmh``, ...) read from :attr:`config`."""
        if name in _CONFIG_FIELDS:
            return getattr(self.config, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # ------------------------------------------------------------------ seeding / reset
    def seed_rows(self, rows: Sequence[int], seeds: Sequence[int | None]) -> None:
        """Give env ``rows[j]`` a fresh generator seeded ``seeds[j]`` (None: OS entropy),
        exactly as :meth:`gymnasium.Env.reset` seeds ``np_random``."""
        from gymnasium.utils import seeding

        for i, s in zip(rows, seeds):
            self.rngs[i] = seeding.np_random(s)[0]

    def set_rng(self, i: int, rng: np.random.Generator) -> None:
        """Use ``rng`` for env i's episode draws (the single env passes its ``np_random``)."""
        self.rngs[i] = rng

    def reset_rows(self, rows: NDArray[np.intp] | Sequence[int], options: Mapping[str, Any] | None = None
                   ) -> NDArray[np.float32]:
        """Start new episodes in envs ``rows``; returns their observations (n, n_obs).

        Draws ``rng.random(5)`` from each env's generator (speed, free play, IC scale, IC
        sign, noise key; a sixth number, which picks the box, with a reset ``focus``), then
        applies ``options`` (see the env docstring).
        """
        rows = np.asarray(rows, dtype=np.intp)
        ep = draw_episodes(self.config, self._base_coef, self._base_ic, self.rngs, rows, options)
        # everything is validated: write the new episodes
        self._x[rows] = ep.x0
        self._coef[rows] = ep.coef
        self._coef[rows, lo.COEF_THETA_FP] = ep.free_play
        self._E[lo.E_THREF, rows] = np.maximum(ep.free_play, THETA_REF_FLOOR)
        self._E[lo.E_L, rows] = ep.coef[0, lo.COEF_L]
        self._E[lo.E_CCMD, rows] = ep.c0
        self._E[lo.E_CAPP, rows] = ep.c0
        self._E[lo.E_CUR, rows] = self.config.current_of_coefficient(ep.c0)
        self._csh[rows, lo.W0] = ep.c0
        self._E[lo.E_PROF, rows] = 0.0
        if ep.profiles is not None:
            if self._prof.shape[1] != self.config.profile_steps:
                self._prof = np.zeros((self.num_envs, self.config.profile_steps))
                self._set_pre_args()
            for j, i in enumerate(rows.tolist()):
                self._prof[i] = ep.profiles[j]
            self._E[lo.E_PROF, rows] = 1.0
        self._V[rows, lo.W0] = ep.V0
        self._E[lo.E_V, rows] = ep.V0
        self._E[lo.E_KEY, rows] = ep.key
        self._E[lo.E_STEP, rows] = 0.0
        self._fail[rows] = -1
        self._stats[rows] = 0.0
        self._ic_scale[rows] = ep.ic_scale
        for i in rows.tolist():
            self._episode_params[i] = ep.params
            self._params_cache.pop(i, None)
        self._acc[rows] = equilibrium_accel(self._x[rows], self._coef[rows], self._V[rows, lo.W0],
                                            self._csh[rows, lo.W0])
        kn.encode_obs(self._cfg, self._E_full, self._x, self._acc, self._obs, rows, 0, 0,
                      np.empty(kn.obs_work_len(rows.size)))
        if self._held is not None:  # a delayed reading repeats the reset reading at first
            self._held[:, rows] = self._obs[np.ix_(rows, self._delay_cols)]
        self.started = True
        return self._obs[rows]

    def reset_info(self, rows: NDArray[np.intp] | Sequence[int]) -> dict[str, NDArray[np.float64]]:
        """What was drawn for envs ``rows`` at their last reset (arrays)."""
        rows = np.asarray(rows, dtype=np.intp)
        return {
            "speed_kmh": self._V[rows, lo.W0] / KMH,
            "free_play_rad": self._coef[rows, lo.COEF_THETA_FP].copy(),
            "ic_scale": self._ic_scale[rows].copy(),
            "C_Sh": self._csh[rows, lo.W0].copy(),
        }

    def fill_reset_out(self, rows: NDArray[np.intp], out: NDArray[np.float64]) -> None:
        """Output rows for envs just (auto)reset: zero reward and terms, current C_Sh, speed."""
        out[:, rows] = 0.0
        c = self._E[lo.E_CAPP, rows]
        out[lo.O_C_SH, rows] = c
        out[lo.O_C_CMD, rows] = self._E[lo.E_CCMD, rows]
        out[lo.O_MOMENT, rows] = c * self._x[rows, lo.X_THETA_DOT]
        out[lo.O_SPEED, rows] = self._E[lo.E_V, rows] * KMH_PER_MPS

    # ------------------------------------------------------------------ state
    def _rows(self, rows: Sequence[int] | NDArray[np.integer] | None) -> NDArray[np.intp]:
        if rows is None:
            return np.arange(self.num_envs)
        r = np.asarray(rows)
        if r.size == 0:
            return np.zeros(0, dtype=np.intp)
        if r.ndim != 1 or r.dtype.kind not in "iu" or np.any(r < 0) or np.any(r >= self.num_envs) \
                or np.unique(r).size != r.size:
            raise ValueError(f"rows = {rows!r} must be distinct env indices in [0, {self.num_envs})")
        return r.astype(np.intp)

    def snapshot(self, rows: Sequence[int] | NDArray[np.integer] | None = None) -> CoreState:
        """A frozen copy of envs ``rows`` (default all, in order): see :class:`CoreState`."""
        r = self._rows(rows)
        d = self.config.measurement_delay_steps
        if self._held is None:
            held = np.zeros((0, r.size, self._delay_cols.size), dtype=np.float32)
        else:
            held = np.stack([self._held[(self._held_i + j) % d][r] for j in range(d)])
        return CoreState(
            x=self._x[r], coef=self._coef[r], V=self._V[r, lo.W0], c_sh=self._csh[r, lo.W0], E=self._E[:, r],
            profile=self._prof[r], acc=self._acc[r], stats=self._stats[r], fail=self._fail[r], obs=self._obs[r],
            held=held, ic_scale=self._ic_scale[r],
            rng_states=tuple(self.rngs[i].bit_generator.state for i in r.tolist()),
            episode_params=tuple(self._episode_params[i] for i in r.tolist()))

    def restore(self, rows: Sequence[int] | NDArray[np.integer] | None, state: CoreState) -> None:
        """Write ``state`` into envs ``rows`` (None: all): a state of k envs into k rows (in
        order), or a state of one env into every row (each gets its own copy of the reset
        generator).  Envs not in ``rows`` are untouched.

        Raises ValueError (changing nothing) for a state of another observation mode,
        measurement delay or profile length, or a row count that does not broadcast.
        """
        if not isinstance(state, CoreState):
            raise ValueError(f"state must be a CoreState (from snapshot()), got {type(state).__name__}")
        r = self._rows(rows)
        k = state.num_envs
        if k not in (1, r.size):
            raise ValueError(f"a state of {k} envs cannot be restored into {r.size} rows (1 or {r.size} needed)")
        d = self.config.measurement_delay_steps
        if state.obs.shape[1] != self.n_obs or state.held.shape != (d, k, self._delay_cols.size) \
                or state.coef.shape[1] != self._coef.shape[1]:
            raise ValueError("the state comes from a core of another observation mode or measurement delay "
                             f"(obs {state.obs.shape[1]}, delay {state.held.shape[0]}; this core: {self.n_obs}, {d})")
        P, P_now = state.profile.shape[1], self._prof.shape[1]
        if P != P_now and P != 1:
            if P_now != 1:
                raise ValueError(f"the state's speed profiles have {P} steps, this core's {P_now}")
            self._prof = np.zeros((self.num_envs, P))
            self._set_pre_args()
        self._x[r] = state.x
        self._coef[r] = state.coef
        self._V[r, lo.W0] = state.V
        self._csh[r, lo.W0] = state.c_sh
        self._E[:, r] = state.E
        self._prof[r] = state.profile if P == self._prof.shape[1] else 0.0  # P = 1: no profile in use
        self._acc[r] = state.acc
        self._stats[r] = state.stats
        self._fail[r] = state.fail
        self._obs[r] = state.obs
        self._ic_scale[r] = state.ic_scale
        if self._held is not None:
            for j in range(d):
                self._held[(self._held_i + j) % d, r] = state.held[j]
        for n, i in enumerate(r.tolist()):
            j = n if k > 1 else 0
            self.rngs[i] = generator_of(state.rng_states[j])
            self._episode_params[i] = state.episode_params[j]
            self._params_cache.pop(i, None)
        self.started = True

    def __getstate__(self) -> dict[str, Any]:
        """Pickle support: the configuration, the batch size, the time limit and a
        :meth:`snapshot` of every env (the compiled kernels are rebuilt on unpickling)."""
        return {"num_envs": self.num_envs, "config": self.config, "time_limit": self.time_limit,
                "started": self.started, "state": self.snapshot()}

    def __setstate__(self, d: Mapping[str, Any]) -> None:
        self.__init__(d["num_envs"], d["config"])  # type: ignore[misc]
        self.time_limit = d["time_limit"]
        self.restore(None, d["state"])
        self.started = d["started"]

    # ------------------------------------------------------------------ step
    def step(self, action: Any, out: NDArray[np.float64] | None = None,
             flags: NDArray[np.bool_] | None = None
             ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], int]:
        """Advance every env by one control period.

        Parameters
        ----------
        action : array_like, B values in [-1, 1] (shape (B,) or (B, 1))
            Out-of-range values are clipped; NaN or inf raises ValueError.
        out, flags : ndarray, optional
            Arrays from :meth:`new_out` / :meth:`new_flags` to fill instead of fresh ones.

        Returns
        -------
        obs : ndarray (B * n_obs,) float32
            A fresh flat array: ``obs.reshape(B, n_obs)`` are the observations.
        out : ndarray (N_OUT, B) float64
            Rows ``layout.OUT_ROWS``: reward, terminated (1.0 / 0.0), then
            :data:`~shimmy_env.envs.layout.INFO_KEYS` and the reward terms.
        flags : ndarray (2, B) bool
            Row 0 terminated, row 1 truncated (steps >= :attr:`time_limit`, if set).
        n_done : int
            Number of envs whose episode ended in this step.
        """
        pre = self._pre_by_dtype.get(action.dtype) if type(action) is np.ndarray else None
        if pre is None or action.ndim != 1:
            action = self._as_action(action)
            pre = self._pre_by_dtype.get(action.dtype, kn.pre_step)
        if action.shape[0] != self.num_envs:
            raise ValueError(f"action has {action.shape[0]} values; expected {self.num_envs} (shape "
                             f"({self.num_envs}, 1))")
        if pre(action, *self._pre_args) >= 0:
            self._non_finite(action, int(np.flatnonzero(~np.isfinite(action))[0]))
        if self._track_args is not None:
            kn.track_step(*self._track_args)
        self._adv()
        if out is None:
            full = self._new_out_full()
            out = full[:, : self.num_envs]
        else:
            full = self._out_base(out)
        if flags is None:
            flags = np.empty(self._flags_shape, np.bool_)
        obs = np.empty(self._obs_size, _F32)
        n_done = self._post(*self._post_args, obs, full, flags)
        if self._held is not None:
            self._delay(obs.reshape(self.num_envs, self.n_obs))
        return obs, out, flags, n_done

    def _delay(self, obs: NDArray[np.float32]) -> None:
        """Swap this step's readings of the delayed columns for the oldest held ones."""
        assert self._held is not None
        cols, slot, fresh = self._delay_cols, self._held[self._held_i], self._held_fresh
        np.take(obs, cols, axis=1, out=fresh)  # no per-step allocation
        obs[:, cols] = slot
        slot[...] = fresh
        self._held_i = (self._held_i + 1) % self._held.shape[0]

    @staticmethod
    def _non_finite(action: NDArray[np.floating], bad: int) -> NoReturn:
        raise ValueError(f"action[{bad}] = {action[bad]!r} is not finite: actions must be real numbers "
                         "in [-1, 1] (finite out-of-range values are clipped)")

    def new_flags(self) -> NDArray[np.bool_]:
        """An uninitialised (2, B) bool array for :meth:`step`."""
        return np.empty(self._flags_shape, dtype=np.bool_)

    @property
    def time_limit(self) -> int:
        """Steps after which :meth:`step` flags truncation (0: never; the single env
        leaves truncation to Gymnasium's TimeLimit wrapper)."""
        return int(self._cfg[lo.C_TLIM])

    @time_limit.setter
    def time_limit(self, steps: int) -> None:
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise ValueError(f"time_limit = {steps!r} must be an integer >= 0")
        self._cfg[lo.C_TLIM] = float(steps)

    def _as_action(self, action: Any) -> NDArray[np.floating]:
        try:
            a = np.asarray(action)
            if a.dtype.kind not in "fiu":
                raise TypeError
            if a.dtype not in (_F32, _F64):  # ints, float16, longdouble, non-native byte order
                a = a.astype(np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action ({_describe(action)}) must be {self.num_envs} real number(s)") from None
        return a.reshape(-1)

    def _set_pre_args(self) -> None:
        self._pre_args = (self._cfg, self._E_full, self._prof, self._x, self._V, self._csh)
        # compiled entry points for 1-D float32 / float64 actions of any layout ('A')
        rest = tuple(kn.nb.typeof(a) for a in self._pre_args)
        self._pre_by_dtype: dict[np.dtype[Any], Any] = {}
        for dt, nbt in ((_F32, nbtypes.float32), (_F64, nbtypes.float64)):
            sig = (nbtypes.Array(nbt, 1, "A"),) + rest
            try:
                kn.pre_step.compile(sig)
                self._pre_by_dtype[dt] = kn.pre_step.overloads[sig].entry_point
            except Exception:  # pragma: no cover - numba internals changed
                self._pre_by_dtype[dt] = kn.pre_step

    def new_out(self) -> NDArray[np.float64]:
        """An uninitialised (N_OUT, B) output array for :meth:`step`.

        Its rows are contiguous but padded apart: with B a multiple of 512, rows exactly
        4 KiB apart alias in the L1 cache and make the kernel's row streams ~10x slower.
        It is a view of a C-contiguous (N_OUT, B + 8) array, which is what the kernels fill.
        """
        return self._new_out_full()[:, : self.num_envs]

    def _new_out_full(self) -> NDArray[np.float64]:
        return np.empty(self._out_shape)

    def _out_base(self, out: NDArray[np.float64]) -> NDArray[np.float64]:
        """The padded C-contiguous array behind an ``out`` from :meth:`new_out`."""
        if out is self._last_out:  # the single env passes the same buffer every step
            return self._last_base  # type: ignore[no-any-return]
        base = out.base
        if (type(base) is not np.ndarray or base.shape != self._out_shape or base.dtype != np.float64
                or not base.flags.c_contiguous or out.shape != (lo.N_OUT, self.num_envs)
                or out.ctypes.data != base.ctypes.data):
            raise ValueError("out must be an array from new_out() (a view of a padded buffer)")
        self._last_out, self._last_base = out, base
        return base

    # ------------------------------------------------------------------ accessors (read-only)
    def states(self) -> NDArray[np.float64]:
        """Physical states (B, 5) [y m, theta rad, y' m/s, theta' rad/s, Delta m]: a live
        read-only view (copy it to keep a snapshot)."""
        return self._views["x"]

    def reset_observations(self) -> NDArray[np.float32]:
        """Observations (B, n_obs) written by the last reset of each env (live, read-only;
        :meth:`step` returns its observations in a fresh array instead)."""
        return self._views["obs"]

    def accelerations(self) -> NDArray[np.float64]:
        """Accelerations (B, 2) (y'' [m/s^2], theta'' [rad/s^2]) at the end of the last
        step or reset (live, read-only)."""
        return self._views["acc"]

    def speeds(self) -> NDArray[np.float64]:
        """Forward speed of every env over the last / next step [m/s] (live, read-only)."""
        return self._views["V"]

    def free_plays(self) -> NDArray[np.float64]:
        """Free play theta_fp of every env's episode [rad] (live, read-only)."""
        return self._views["fp"]

    @property
    def steps(self) -> NDArray[np.float64]:
        """Steps taken in each env's current episode (a live read-only float view; exact integers)."""
        return self._views["steps"]

    def c_applied(self) -> NDArray[np.float64]:
        """Applied damper coefficients [N m s/rad] (copy)."""
        return self._views["c"].copy()

    def params_of(self, i: int) -> NLGParams:
        """NLGParams of env i's current episode (theta_fp = its free play); cached per episode."""
        cached = self._params_cache.get(i)
        if cached is None:
            base = self._episode_params[i] or self.base_params
            cached = self._params_cache[i] = base.replace(theta_fp=float(self._coef[i, lo.COEF_THETA_FP]))
        return cached


# The constructor takes **kwargs (the EnvConfig fields); advertise them (inspect.signature
# is how configuration checkers list the env's keyword arguments and their defaults).
_P = inspect.Parameter
NLGShimmyCore.__init__.__signature__ = EnvConfig.signature(  # type: ignore[attr-defined]
    _P("self", _P.POSITIONAL_OR_KEYWORD), _P("num_envs", _P.POSITIONAL_OR_KEYWORD, default=1),
    _P("config", _P.POSITIONAL_OR_KEYWORD, default=None))


def _describe(action: Any) -> str:
    """A short description of a bad action for a one-line message (no full array repr)."""
    shape = getattr(action, "shape", None)
    if shape is not None:
        return f"{type(action).__name__} of shape {tuple(shape)}, dtype {getattr(action, 'dtype', '?')}"
    text = repr(action)
    return text if len(text) <= 80 else text[:77] + "..."
