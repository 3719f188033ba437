"""Shimmy-damper controllers for ``NLGShimmy-v0``: passive, gain-scheduled and semi-active laws.

Every controller maps an observation of the environment to an action in [-1, 1] (the
damper command ``C_Sh = c_min + (a + 1) / 2 (c_max - c_min)``) through the same call as a
Stable-Baselines3 model::

    action, state = controller.predict(obs, state=None, episode_start=None, deterministic=True)

so the evaluation (:mod:`shimmy_env.evaluation`) runs baselines and learned agents through one
code path.  ``predict`` accepts one observation (shape ``(n_obs,)``, returns shape ``(1,)``) or
a batch (``(N, n_obs)``, returns ``(N, 1)``), and is vectorised over the batch.

The classical laws read physical quantities from the observation by inverting the env's
documented scaling (:class:`shimmy_env.envs.observation.ObservationCodec`); what each law
needs to measure is listed in its ``measures`` attribute:

==============  =========================================  =====================================
kind            law                                        measures
==============  =========================================  =====================================
``passive``     constant C_Sh                              nothing
``scheduled``   C_Sh(V) = least C with steering-free       forward speed V
                V_cr(C) >= (1 + margin) V
``onoff``       C_Sh = high if abs(theta') > threshold     swivel rate theta' (the damper's
                else low                                   relative velocity), in state or
                                                           sensor mode
``clipped``     LQR moment at the current V, C_Sh =        full state [y, theta, y', theta',
                clip(c_min + u / theta', c_min, c_max)     Delta] and V (state mode only)
==============  =========================================  =====================================

None of them measures the free play theta_fp (not observed on an aircraft).  Build one from
a spec string with :func:`make_controller` (``"passive:50"``, ``"scheduled:margin=0.1"``,
``"onoff:threshold=2e-3,low=0,high=200"``, ``"clipped:q=0.1"`` or a path to a saved SB3
``model.zip``).

Units: C_Sh [N m s/rad], V [m/s] (specs and tables also in km/h where named), swivel rate
[rad/s], damper moment [N m].
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import pickle
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_continuous_are

from .envs.observation import SENSOR_OBS_NAMES, STATE_OBS_NAMES, ObservationCodec
from .physics.model import state_matrix
from .physics.params import KMH, NLGParams

__all__ = [
    "PolicyLike",
    "ControllerConfig",
    "Controller",
    "PassiveController",
    "ScheduledPassiveController",
    "OnOffController",
    "ClippedOptimalController",
    "SB3Controller",
    "CONTROLLER_KINDS",
    "make_controller",
    "parse_spec",
    "steering_free_critical_speed_table",
]

#: Names of the state channels as the codec decodes them.
_STATE = ("y", "theta", "y_dot", "theta_dot", "Delta")


@runtime_checkable
class PolicyLike(Protocol):
    """Anything the evaluation can run: an SB3 model or a :class:`Controller`."""

    def predict(
        self,
        observation: NDArray[Any],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[Any], Any]:  # pragma: no cover - protocol
        ...


@dataclass(frozen=True)
class ControllerConfig:
    """What a controller knows about the environment it drives.

    Parameters
    ----------
    params : NLGParams
        Model parameters used for design (scheduling table, LQR); ``theta_fp`` is ignored
        (the designs use the linear models, steering free or locked).
    c_min, c_max : float
        Damper range of the env's action mapping [N m s/rad].
    codec : ObservationCodec, optional
        The env's observation scaling; default the env's default for these ``params`` and
        ``c_max`` (``ObservationCodec(L=params.L, c_max=c_max)``).
    observation_mode : {"state", "sensor"}
        The env's observation mode.
    max_speed_kmh : float
        Highest speed the design tables cover [km/h] (the env's ``max_speed_kmh``).
    control_period_s : float
        Control period [s] (informational).
    """

    params: NLGParams = field(default_factory=NLGParams)
    c_min: float = 0.0
    c_max: float = 200.0
    codec: ObservationCodec | None = None
    observation_mode: str = "state"
    max_speed_kmh: float = 400.0
    control_period_s: float = 2e-3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.c_min) and math.isfinite(self.c_max) and 0.0 <= self.c_min < self.c_max):
            raise ValueError(f"damper range [c_min, c_max] = [{self.c_min}, {self.c_max}] N m s/rad must satisfy "
                             "0 <= c_min < c_max")
        if self.observation_mode not in ("state", "sensor"):
            raise ValueError(f"observation_mode = {self.observation_mode!r} must be 'state' or 'sensor'")
        if not (math.isfinite(self.max_speed_kmh) and self.max_speed_kmh > 0):
            raise ValueError(f"max_speed_kmh = {self.max_speed_kmh!r} must be > 0")
        if self.codec is None:
            object.__setattr__(self, "codec", ObservationCodec(L=self.params.L, c_max=self.c_max))

    @property
    def obs_codec(self) -> ObservationCodec:
        """The observation codec (never None)."""
        assert self.codec is not None
        return self.codec

    @classmethod
    def from_env(cls, env: Any) -> ControllerConfig:
        """Read the configuration of a single env, a vector env or the batched core.

        Works on anything exposing the documented views ``codec``, ``c_min``, ``c_max``
        (``env.unwrapped`` is used when present), with the base parameters taken from the
        batched core when there is one.
        """
        if isinstance(env, ControllerConfig):
            return env
        u = getattr(env, "unwrapped", env)
        core = getattr(u, "core", u)
        try:
            codec = u.codec
            c_min = float(u.c_min)
            c_max = float(u.c_max)
        except AttributeError:
            raise TypeError(f"cannot read codec / c_min / c_max from {env!r}: pass an NLGShimmy env, its vector "
                            "env or a ControllerConfig") from None
        params = getattr(core, "base_params", None)
        if not isinstance(params, NLGParams):
            params = getattr(u, "params", None)
        if not isinstance(params, NLGParams):
            params = NLGParams()
        return cls(
            params=params,
            c_min=c_min,
            c_max=c_max,
            codec=codec,
            observation_mode=str(getattr(u, "observation_mode", "state")),
            max_speed_kmh=float(getattr(core, "max_speed_kmh", 400.0)),
            control_period_s=float(getattr(u, "control_period_s", 2e-3)),
        )


class Controller:
    """Base class of the damper laws: decode the observation, compute C_Sh, encode the action.

    Subclasses implement :meth:`damping` (physical values in, C_Sh [N m s/rad] out) and set
    ``kind`` and ``measures``.  ``predict`` has the signature of an SB3 model's.

    Attributes
    ----------
    config : ControllerConfig
    kind : str
        Spec keyword of the law.
    measures : tuple of str
        Observation channels the law reads (names of the codec's decoded values).
    supports_batch : bool
        ``predict`` is vectorised over a batch of observations (True for every law here).
    """

    kind: ClassVar[str] = "base"
    measures: ClassVar[tuple[str, ...]] = ()
    supports_batch: ClassVar[bool] = True

    def __init__(self, config: ControllerConfig | None = None) -> None:
        self.config = ControllerConfig() if config is None else config
        missing = set(self.measures) - set(self._available())
        if missing:
            raise ValueError(f"controller {self.kind!r} needs {sorted(missing)}, which observation mode "
                             f"{self.config.observation_mode!r} does not provide")

    def _available(self) -> tuple[str, ...]:
        if self.config.observation_mode == "state":
            return (*_STATE, "V", "C_Sh")
        return ("hub_accel", "theta", "theta_dot", "V", "C_Sh")

    # ------------------------------------------------------------------ law
    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        """Commanded C_Sh [N m s/rad] for decoded observations ``phys`` (arrays of shape (N,))."""
        raise NotImplementedError

    @property
    def spec(self) -> str:
        """Canonical spec string (all parameters), accepted by :func:`make_controller`."""
        return self.kind

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.spec!r})"

    # ------------------------------------------------------------------ SB3-style interface
    def decode(self, obs: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """The physical values this law measures (SI), decoded from observations (N, n_obs).

        Only the channels in ``measures`` are decoded (the env's documented scaling,
        :class:`~shimmy_env.envs.observation.ObservationCodec`); ``V`` is always included.
        """
        names = STATE_OBS_NAMES if self.config.observation_mode == "state" else SENSOR_OBS_NAMES
        if obs.shape[-1] != len(names):
            raise ValueError(f"observation has {obs.shape[-1]} entries; observation mode "
                             f"{self.config.observation_mode!r} has {len(names)} ({', '.join(names)})")
        codec = self.config.obs_codec
        n_log = len(names) - 2
        out: dict[str, NDArray[np.float64]] = {"V": obs[:, n_log] * codec.V_ref}
        logs = tuple(n for n in names[:n_log] if n in self.measures)
        if logs:
            idx = [names.index(n) for n in logs]
            phys = codec.decode_log(obs[:, idx], logs)
            for i, n in enumerate(logs):
                out[n] = phys[:, i]
        if "C_Sh" in self.measures:
            out["C_Sh"] = obs[:, n_log + 1] * codec.c_max
        return out

    def c_sh(self, obs: ArrayLike) -> NDArray[np.float64]:
        """Commanded C_Sh [N m s/rad] for a batch of observations (N, n_obs), clipped to the range."""
        o = np.asarray(obs, dtype=np.float64)
        if o.ndim == 1:
            o = o[None]
        c = np.asarray(self.damping(self.decode(o)), dtype=np.float64)
        c = np.broadcast_to(c, (o.shape[0],))
        c = np.where(np.isnan(c), self.config.c_max, c)
        return np.clip(c, self.config.c_min, self.config.c_max)

    def action_from_c_sh(self, c_sh: ArrayLike) -> NDArray[np.float32]:
        """Action in [-1, 1] commanding ``c_sh`` [N m s/rad] (inverse of the env's affine map)."""
        lo, hi = self.config.c_min, self.config.c_max
        c = np.clip(np.asarray(c_sh, dtype=np.float64), lo, hi)
        return np.clip(2.0 * (c - lo) / (hi - lo) - 1.0, -1.0, 1.0).astype(np.float32)

    def predict(
        self,
        observation: ArrayLike,
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], Any]:
        """Action(s) for one observation (n_obs,) -> (1,), or a batch (N, n_obs) -> (N, 1).

        ``state``, ``episode_start`` and ``deterministic`` exist for SB3 compatibility; every
        law here is memoryless and deterministic, and ``state`` is returned unchanged.
        """
        o = np.asarray(observation, dtype=np.float64)
        if o.ndim not in (1, 2):
            raise ValueError(f"observation must have shape (n_obs,) or (N, n_obs), got {o.shape}")
        a = self.action_from_c_sh(self.c_sh(o))[:, None]
        return (a[0] if o.ndim == 1 else a), state


def _fmt(x: float) -> str:
    return f"{x:g}"


# ---------------------------------------------------------------------------- passive
class PassiveController(Controller):
    """Constant damper C_Sh (the paper's reference set is 50, 100, 150, 200 N m s/rad).

    Parameters
    ----------
    c_sh : float
        Damper coefficient [N m s/rad], within [c_min, c_max].
    config : ControllerConfig, optional
    """

    kind = "passive"
    measures = ()

    def __init__(self, c_sh: float, config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        c = float(c_sh)
        if not (math.isfinite(c) and self.config.c_min <= c <= self.config.c_max):
            raise ValueError(f"passive C_Sh = {c_sh!r} N m s/rad is outside the damper range "
                             f"[{self.config.c_min:g}, {self.config.c_max:g}]")
        self.c_sh_value = c

    @property
    def spec(self) -> str:
        return f"passive:{_fmt(self.c_sh_value)}"

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        n = np.asarray(phys["V"]).shape[0]
        return np.full(n, self.c_sh_value)


# ---------------------------------------------------------------------------- design tables
def _affine_state_matrices(params: NLGParams, steering_free: bool) -> tuple[NDArray[np.float64], ...]:
    """A(V, C) = A0 + V AV + C AC exactly (the state matrix is affine in V [m/s] and C_Sh)."""
    A0 = state_matrix(params, 0.0, C_Sh=0.0, steering_free=steering_free)
    AV = state_matrix(params, 1.0, C_Sh=0.0, steering_free=steering_free) - A0
    AC = state_matrix(params, 0.0, C_Sh=1.0, steering_free=steering_free) - A0
    return A0, AV, AC


@functools.lru_cache(maxsize=32)
def _growth_table(params: NLGParams, c_lo: float, c_hi: float, n_c: int, v_hi_kmh: float, dv_kmh: float,
                  steering_free: bool) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Largest eigenvalue real part [1/s] on a (V, C) grid: (speeds_kmh, c_grid, rate[nV, nC])."""
    A0, AV, AC = _affine_state_matrices(params, steering_free)
    v = np.arange(0.0, v_hi_kmh + 0.5 * dv_kmh, dv_kmh)
    v[0] = 1e-3  # at V = 0 the steering-free swivel angle is a pure integrator (a zero eigenvalue)
    c = np.linspace(c_lo, c_hi, n_c)
    A = A0 + (v * KMH)[:, None, None, None] * AV + c[None, :, None, None] * AC
    rate = np.linalg.eigvals(A).real.max(axis=-1)
    for arr in (v, c, rate):
        arr.flags.writeable = False
    return v, c, rate


def steering_free_critical_speed_table(
    params: NLGParams, c_grid: ArrayLike, *, v_max_kmh: float = 800.0, dv_kmh: float = 2.0
) -> NDArray[np.float64]:
    """Steering-free (K_theta = 0) critical speed [km/h] for every C_Sh in ``c_grid``.

    The lowest speed at which the largest eigenvalue real part of the steering-free linear
    model crosses zero, from a scan on ``dv_kmh`` steps refined by linear interpolation of
    the growth rate (error well below 0.05 km/h; :func:`shimmy_env.physics.critical_speed`
    gives the same to 1e-3 km/h, one value at a time).  ``inf`` if stable up to ``v_max_kmh``.

    Parameters
    ----------
    params : NLGParams
    c_grid : array_like
        Damper coefficients [N m s/rad], evenly spaced and increasing.
    v_max_kmh, dv_kmh : float
        Scan limit and step [km/h].
    """
    c = np.asarray(c_grid, dtype=float)
    if c.ndim != 1 or c.size < 2 or not np.allclose(np.diff(c), c[1] - c[0]) or c[1] <= c[0]:
        raise ValueError("c_grid must be evenly spaced, increasing, with at least 2 values")
    v, _, rate = _growth_table(params, float(c[0]), float(c[-1]), int(c.size), float(v_max_kmh), float(dv_kmh), True)
    out = np.full(c.size, np.inf)
    unstable = rate >= 0.0
    for j in range(c.size):
        idx = np.flatnonzero(unstable[:, j])
        if idx.size == 0:
            continue
        i = int(idx[0])
        if i == 0:
            out[j] = 0.0
            continue
        r0, r1 = rate[i - 1, j], rate[i, j]
        out[j] = v[i - 1] + (v[i] - v[i - 1]) * (-r0) / (r1 - r0)
    return out


# ---------------------------------------------------------------------------- scheduled passive
class ScheduledPassiveController(Controller):
    """Speed-scheduled passive damper: the least constant C_Sh that keeps the wheel in the gap.

    Inside the free-play gap the gear is steering free (K_theta = 0); its linear critical
    speed V_cr,free(C) rises with C_Sh (63 km/h at 50, 135 at 100, 225 at 150, 337 at 200
    N m s/rad), and above it the free-play limit cycle exists.  The schedule is::

        C_Sh(V) = min { C in [c_min, c_max] : V_cr,free(C) >= (1 + margin) V
                        and growth_rate_free(V, C) <= -min_decay }

    (where no C qualifies: ``c_max`` for the speed condition, the C with the fastest
    steering-free decay for the decay condition), from the physics tables of
    :func:`steering_free_critical_speed_table` on a 1 N m s/rad grid (for the default range)
    and linear interpolation between grid values; the speed condition is evaluated 0.2 km/h
    above (1 + margin) V so that the interpolation never lands on the unstable side.

    Parameters
    ----------
    margin : float
        Relative speed margin [-], >= 0 (default 0.1: the damper is sized for a speed 10 %
        above the current one).
    min_decay : float
        Smallest decay rate required of the steering-free linearisation at V [1/s], >= 0
        (default 0: only the speed margin).
    config : ControllerConfig, optional

    Notes
    -----
    Measures only the forward speed V.  It is the gain-scheduling baseline an engineer
    would try before any learning: passive at every instant, retuned with speed.
    """

    kind = "scheduled"
    measures = ("V",)

    def __init__(self, margin: float = 0.1, min_decay: float = 0.0, config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        for name, val in (("margin", margin), ("min_decay", min_decay)):
            if not (math.isfinite(float(val)) and float(val) >= 0.0):
                raise ValueError(f"scheduled {name} = {val!r} must be a finite number >= 0")
        self.margin = float(margin)
        self.min_decay = float(min_decay)
        self._v_tab, self._c_tab = _schedule_table(self.config.params, self.config.c_min, self.config.c_max,
                                                   self.config.max_speed_kmh, self.margin, self.min_decay)

    @property
    def spec(self) -> str:
        return f"scheduled:margin={_fmt(self.margin)},min_decay={_fmt(self.min_decay)}"

    def schedule(self, speed_kmh: ArrayLike) -> NDArray[np.float64]:
        """C_Sh(V) [N m s/rad] at speeds ``speed_kmh`` [km/h]."""
        return np.interp(np.asarray(speed_kmh, dtype=float), self._v_tab, self._c_tab)

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        return self.schedule(np.asarray(phys["V"]) / KMH)


_PAD_KMH = 0.2


@functools.lru_cache(maxsize=32)
def _schedule_table(params: NLGParams, c_min: float, c_max: float, max_speed_kmh: float, margin: float,
                    min_decay: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(speeds_kmh, C_Sh) of the scheduled damper on a 1 km/h grid."""
    n_c = int(min(2001, max(201, math.ceil(c_max - c_min) + 1)))
    c_grid = np.linspace(c_min, c_max, n_c)
    v_scan = 1.05 * (1.0 + margin) * max_speed_kmh + 10.0
    vcr = np.maximum.accumulate(steering_free_critical_speed_table(params, c_grid, v_max_kmh=v_scan))
    v_tab = np.arange(0.0, max_speed_kmh + 1.0, 1.0)
    # 0.2 km/h of padding covers the interpolation error of the tables (< 0.05 km/h), so the
    # schedule always meets the stated margin rather than sitting just on the stability edge
    target = (1.0 + margin) * v_tab + _PAD_KMH
    # least C with V_cr,free(C) >= target: invert the (non-decreasing) V_cr curve
    finite = np.isfinite(vcr)
    c_a = np.empty_like(v_tab)
    for i, vt in enumerate(target):
        if vt <= vcr[0]:
            c_a[i] = c_min
        elif not np.any(vcr >= vt):
            c_a[i] = c_max
        else:
            j = int(np.argmax(vcr >= vt))  # first grid C that qualifies; interpolate from the one before
            v0, v1 = vcr[j - 1], vcr[j]
            frac = 1.0 if not (finite[j] and v1 > v0) else (vt - v0) / (v1 - v0)
            c_a[i] = c_grid[j - 1] + frac * (c_grid[j] - c_grid[j - 1])
    c_tab = c_a
    if min_decay > 0.0:
        v, c, rate = _growth_table(params, c_min, c_max, n_c, float(max_speed_kmh), 2.0, True)
        ok = rate <= -min_decay
        # least qualifying C; where none qualifies, the C with the fastest decay
        c_b = np.where(ok.any(axis=1), c[np.argmax(ok, axis=1)], c[np.argmin(rate, axis=1)])
        c_tab = np.maximum(c_a, np.interp(v_tab, v, c_b))
    c_tab = np.clip(c_tab, c_min, c_max)
    c_tab.flags.writeable = False
    v_tab.flags.writeable = False
    return v_tab, c_tab


# ---------------------------------------------------------------------------- on-off
class OnOffController(Controller):
    """On-off semi-active damper: ``high`` when abs(theta') exceeds ``threshold``, else ``low``.

    The swivel rate theta' is the relative velocity of a torsional shimmy damper.  While the
    wheel rests inside the gap the rate is small and the damper is soft; as soon as the
    rate grows beyond the threshold the damper switches hard.

    Parameters
    ----------
    threshold : float
        Switching rate [rad/s], >= 0 (default 2e-3 rad/s; it must stay well below the rate of
        a "suppressed" oscillation, 0.25 theta_fp * 2 pi * 10.7 Hz = 8.4e-3 rad/s at theta_fp
        = 5e-4 rad, or the law settles into a small cycle that is not suppressed).
    low, high : float, optional
        Damper levels [N m s/rad]; default c_min and c_max.
    config : ControllerConfig, optional

    Notes
    -----
    Measures only the swivel rate theta' (available in both observation modes).
    """

    kind = "onoff"
    measures = ("theta_dot",)

    def __init__(self, threshold: float = 2e-3, low: float | None = None, high: float | None = None,
                 config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        cfg = self.config
        self.threshold = float(threshold)
        self.low = cfg.c_min if low is None else float(low)
        self.high = cfg.c_max if high is None else float(high)
        if not (math.isfinite(self.threshold) and self.threshold >= 0.0):
            raise ValueError(f"onoff threshold = {threshold!r} rad/s must be a finite number >= 0")
        for name, val in (("low", self.low), ("high", self.high)):
            if not (math.isfinite(val) and cfg.c_min <= val <= cfg.c_max):
                raise ValueError(f"onoff {name} = {val!r} N m s/rad is outside the damper range "
                                 f"[{cfg.c_min:g}, {cfg.c_max:g}]")
        if self.low > self.high:
            raise ValueError(f"onoff low = {self.low:g} must not exceed high = {self.high:g}")

    @property
    def spec(self) -> str:
        return f"onoff:threshold={_fmt(self.threshold)},low={_fmt(self.low)},high={_fmt(self.high)}"

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        return np.where(np.abs(np.asarray(phys["theta_dot"])) > self.threshold, self.high, self.low)


# ---------------------------------------------------------------------------- clipped optimal
class ClippedOptimalController(Controller):
    """Clipped-optimal semi-active damper (Dyke et al. style) on the in-gap linear model.

    At the current speed V an LQR designed on the steering-free linearisation (K_theta = 0,
    the dynamics inside the free-play gap, with the damper at ``c_min``) gives the desired
    extra damper moment ``u = -K(V) x`` [N m]; the damper realises as much of it as a
    passive device can::

        C_Sh = clip(c_min + u / theta', c_min, c_max)

    (``c_min`` when u and theta' have opposite signs: that moment would need energy input).

    LQR weights (Bryson-style normalisation by a common swivel amplitude theta_s, which
    cancels): ``Q = q diag(1/(L th)^2, 1/th^2, 1/(L w th)^2, 1/(w th)^2, 1/(L th)^2)``,
    ``R = 1 / (c_max w th)^2`` with w the steering-free torsional frequency
    (2 pi 10.68 Hz), i.e. unit cost for a full-range damper moment at unit state.
    Gains are tabulated every 5 km/h (1 ... max_speed) and interpolated linearly in V.

    Parameters
    ----------
    q : float
        State weight relative to the control weight [-], > 0 (default 0.1).
    config : ControllerConfig, optional

    Notes
    -----
    Measures the full state [y, theta, y', theta', Delta] and V, so it needs
    ``observation_mode="state"``.  The law is homogeneous of degree 0 in the state, so it
    behaves identically at every free play (it never needs theta_fp).
    """

    kind = "clipped"
    measures = (*_STATE, "V")

    def __init__(self, q: float = 0.1, config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        if not (math.isfinite(float(q)) and float(q) > 0.0):
            raise ValueError(f"clipped q = {q!r} must be a finite number > 0")
        self.q = float(q)
        self._v_tab, self._k_tab = _lqr_table(self.config.params, self.config.c_min, self.config.c_max,
                                              self.config.max_speed_kmh, self.q)

    @property
    def spec(self) -> str:
        return f"clipped:q={_fmt(self.q)}"

    def gains(self, speed_kmh: ArrayLike) -> NDArray[np.float64]:
        """LQR gains K(V), shape (..., 5), at speeds [km/h]: desired moment u = -K x [N m]."""
        v = np.asarray(speed_kmh, dtype=float)
        return np.stack([np.interp(v, self._v_tab, self._k_tab[:, j]) for j in range(5)], axis=-1)

    def desired_moment(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        """Desired extra damper moment u = -K(V) x [N m] (positive opposes positive theta')."""
        K = self.gains(np.asarray(phys["V"]) / KMH)
        x = np.stack([np.asarray(phys[n]) for n in _STATE], axis=-1)
        return -np.einsum("...j,...j->...", K, x)

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        u = self.desired_moment(phys)
        td = np.asarray(phys["theta_dot"], dtype=float)
        cfg = self.config
        same = (u * td > 0.0) & (np.abs(td) > 1e-300)
        c_extra = np.divide(u, td, out=np.zeros_like(u), where=same)
        return np.clip(cfg.c_min + c_extra, cfg.c_min, cfg.c_max)


@functools.lru_cache(maxsize=32)
def _lqr_table(params: NLGParams, c_min: float, c_max: float, max_speed_kmh: float,
               q: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(speeds_kmh, K[nV, 5]) of the clipped-optimal LQR."""
    A0, AV, AC = _affine_state_matrices(params, True)
    B = AC[:, 3:4]  # the damper moment u = C theta' enters exactly like C_Sh's column
    w = 2.0 * math.pi * params.f_steering_free_hz
    L = params.L
    xs = np.array([L, 1.0, L * w, w, L])
    Q = q * np.diag(1.0 / xs**2)
    R = np.array([[1.0 / (c_max * w) ** 2]])
    v_tab = np.r_[1.0, np.arange(5.0, max_speed_kmh + 5.0, 5.0)]
    K = np.full((v_tab.size, 5), np.nan)
    for i, v in enumerate(v_tab):
        A = A0 + v * KMH * AV + c_min * AC
        try:
            P = solve_continuous_are(A, B, Q, R)
        except (np.linalg.LinAlgError, ValueError):
            continue
        K[i] = np.linalg.solve(R, B.T @ P)[0]
    good = np.all(np.isfinite(K), axis=1)
    if not good.any():
        raise RuntimeError("clipped-optimal LQR design failed at every speed")
    for j in range(5):  # fill any failed node from its neighbours
        K[~good, j] = np.interp(v_tab[~good], v_tab[good], K[good, j])
    K.flags.writeable = False
    v_tab.flags.writeable = False
    return v_tab, K


# ---------------------------------------------------------------------------- SB3 models
_SB3_ALGOS = ("PPO", "SAC", "TD3", "A2C", "DDPG")


class SB3Controller:
    """A saved Stable-Baselines3 model (``model.zip``), with ``vecnormalize.pkl`` if present.

    The observation is normalised with the saved VecNormalize statistics (no update) before
    ``model.predict``.  Batches work as for any SB3 model.  A model trained on stacked frames
    (rl-zoo3's ``frame_stack``, SB3's ``VecFrameStack`` over VecNormalize) keeps its frame
    buffer in the recurrent ``state`` that ``predict`` returns: pass it back on the next call,
    with ``episode_start`` true where an episode begins (the buffer is zeroed there, as
    ``VecFrameStack`` does on reset).

    If a ``config.yaml`` written by the training script (``agents/train.py``) sits next to
    the zip, its ``env_kwargs`` are kept in ``train_env_kwargs`` so that the evaluation can
    refuse to run the model in an env that observes or actuates differently.

    Parameters
    ----------
    path : str or Path
        The ``.zip`` file.
    algo : str, optional
        ``PPO``, ``SAC``, ``TD3``, ``A2C`` or ``DDPG``; default read from the zip.
    vecnormalize : str or Path or None or False, optional
        Stats file; default ``vecnormalize.pkl`` next to the zip if it exists; False: none.
    device : str
        Torch device (default "cpu").
    """

    kind = "sb3"
    supports_batch = True
    measures: tuple[str, ...] = ("observation",)

    def __init__(self, path: str | Path, algo: str | None = None, vecnormalize: str | Path | None | bool = None,
                 device: str = "cpu") -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"SB3 model {str(self.path)!r} does not exist")
        import stable_baselines3 as sb3

        algo_name = (algo or _detect_algo(self.path)).upper()
        cls = getattr(sb3, algo_name, None) if algo_name in _SB3_ALGOS else None
        if cls is None:
            raise ValueError(f"unknown SB3 algorithm {algo_name!r} for {self.path}: expected one of {_SB3_ALGOS}")
        self.algo = algo_name
        self.model = cls.load(str(self.path), device=device)
        if vecnormalize is None:
            cand = self.path.with_name("vecnormalize.pkl")
            vecnormalize = cand if cand.is_file() else False
        self.vecnormalize_path = None if vecnormalize is False else Path(str(vecnormalize))
        self.obs_normalizer: Any = None
        if self.vecnormalize_path is not None:
            with open(self.vecnormalize_path, "rb") as f:
                vn = pickle.load(f)  # a VecNormalize without its venv: only the statistics are used
            vn.training = False
            self.obs_normalizer = vn
        train = _train_hyperparams(self.path.with_name("config.yaml"))
        env_kw = train.get("env_kwargs") if train is not None else None
        self.train_env_kwargs: dict[str, Any] | None = dict(env_kw) if isinstance(env_kw, Mapping) else None
        model_shape = tuple(self.model.observation_space.shape or ())
        fs: int | None = None
        if train is not None:
            f = train.get("frame_stack", 1)
            fs = int(f) if isinstance(f, (int, float)) and not isinstance(f, bool) and f >= 1 else 1
        if fs is None and self.obs_normalizer is not None and model_shape:  # no config: from the shapes
            d = int(np.prod(np.shape(self.obs_normalizer.obs_rms.mean)))
            fs = model_shape[-1] // d if d and model_shape[-1] % d == 0 else 1
        self.frame_stack = int(fs or 1)
        if model_shape and model_shape[-1] % self.frame_stack != 0:
            raise ValueError(f"{self.path}: observation size {model_shape[-1]} is not a multiple of "
                             f"frame_stack = {self.frame_stack}")
        self._frame_shape = model_shape[:-1] + (model_shape[-1] // self.frame_stack,) if model_shape else ()

    @property
    def spec(self) -> str:
        """The model path (what :func:`make_controller` takes)."""
        return str(self.path)

    @property
    def fingerprint(self) -> str:
        """Path plus a hash of the model and normalisation files: changes when the model is retrained
        (the evaluation's resume key)."""
        h = hashlib.sha1(self.path.read_bytes())
        if self.vecnormalize_path is not None and self.vecnormalize_path.is_file():
            h.update(self.vecnormalize_path.read_bytes())
        return f"{self.path}#sha1:{h.hexdigest()[:12]}"

    @property
    def observation_shape(self) -> tuple[int, ...]:
        """Shape of one env observation the model was trained on (one frame when stacked)."""
        return self._frame_shape

    def predict(self, observation: ArrayLike, state: Any = None, episode_start: NDArray[np.bool_] | None = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        """``model.predict`` on the (VecNormalize-normalised, frame-stacked) observation.

        With ``frame_stack > 1`` the returned ``state`` is the frame buffer (n, frame_stack *
        obs_dim); a ``state`` of None (or of another batch size) starts a new buffer.
        """
        obs = np.asarray(observation, dtype=np.float32)
        if self.obs_normalizer is not None and getattr(self.obs_normalizer, "norm_obs", True):
            obs = np.asarray(self.obs_normalizer.normalize_obs(obs), dtype=np.float32)
        if self.frame_stack > 1:
            single = obs.ndim == 1
            o = obs[None] if single else obs
            d = o.shape[-1]
            buf = state
            if not (isinstance(buf, np.ndarray) and buf.shape == o.shape[:-1] + (d * self.frame_stack,)):
                buf = np.zeros(o.shape[:-1] + (d * self.frame_stack,), dtype=np.float32)
            else:
                buf = buf.copy()
                if episode_start is not None:
                    buf[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
            # VecFrameStack: shift left by one frame, the newest frame last
            buf[..., :-d] = buf[..., d:]
            buf[..., -d:] = o
            action, _ = self.model.predict(buf[0] if single else buf, deterministic=deterministic)
            return np.asarray(action, dtype=np.float32), buf
        action, state = self.model.predict(obs, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        return np.asarray(action, dtype=np.float32), state

    def __repr__(self) -> str:
        return f"SB3Controller({str(self.path)!r}, algo={self.algo!r})"


def _train_hyperparams(path: Path) -> dict[str, Any] | None:
    """The hyperparameter section (rl-zoo3 layout: ``n_timesteps``, ``env_kwargs``,
    ``frame_stack``, ...) of a training ``config.yaml``, or None without a readable one."""
    if not path.is_file():
        return None
    try:
        import yaml

        data = yaml.safe_load(path.read_text())
    except Exception:  # noqa: BLE001 - an unreadable config only disables what it informs
        return None
    if isinstance(data, Mapping):
        for sec in data.values():
            if isinstance(sec, Mapping) and ("n_timesteps" in sec or "env_kwargs" in sec):
                return dict(sec)
    return None


def _detect_algo(path: Path) -> str:
    """Algorithm of a saved SB3 zip, from its policy class and saved hyperparameters.

    SAC and TD3 have their own policy modules (DDPG saves a TD3 policy and loads as TD3);
    PPO and A2C share ``ActorCriticPolicy`` and are told apart by PPO's ``clip_range``.
    """
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data").decode("utf-8"))
    except (zipfile.BadZipFile, KeyError, ValueError) as e:
        raise ValueError(f"{path} is not a Stable-Baselines3 model zip ({e})") from None
    module = str(data.get("policy_class", {}).get("__module__", "")).lower()
    for name in ("SAC", "TD3", "DDPG", "PPO", "A2C"):
        if f"stable_baselines3.{name.lower()}." in module:
            return "TD3" if name == "DDPG" else name
    if "clip_range" in data:
        return "PPO"
    if "n_steps" in data:
        return "A2C"
    raise ValueError(f"cannot tell the algorithm of {path} from its policy class; pass algo= explicitly "
                     f"(one of {_SB3_ALGOS})")


# ---------------------------------------------------------------------------- specs
#: Spec keyword -> (controller class, parameter names, parameter docs).
CONTROLLER_KINDS: dict[str, tuple[type[Controller], tuple[str, ...], str]] = {
    "passive": (PassiveController, ("c_sh",), "passive:C  (constant C_Sh [N m s/rad], e.g. passive:50)"),
    "scheduled": (ScheduledPassiveController, ("margin", "min_decay"),
                  "scheduled[:margin=0.1,min_decay=0]  (least C_Sh(V) with steering-free V_cr >= (1+margin) V)"),
    "onoff": (OnOffController, ("threshold", "low", "high"),
              "onoff[:threshold=2e-3,low=C_MIN,high=C_MAX]  (high when |theta'| > threshold [rad/s])"),
    "clipped": (ClippedOptimalController, ("q",),
                "clipped[:q=0.1]  (clip(LQR moment / theta') on the in-gap model at the current speed)"),
}


def _valid_specs() -> str:
    lines = [doc for _, _, doc in CONTROLLER_KINDS.values()]
    lines.append("PATH/model.zip  (a saved SB3 PPO/SAC/TD3 model; vecnormalize.pkl beside it is applied)")
    return "\n  ".join(["valid controller specs:"] + lines)


def parse_spec(spec: str) -> tuple[str, dict[str, float]]:
    """Split a spec ``kind[:a=1,b=2]`` (or ``passive:50``) into (kind, parameters).

    A ``.zip`` path gives ``("sb3", {})``.

    Raises
    ------
    ValueError
        Unknown kind, unknown parameter, or a non-numeric value (the message lists the valid specs).
    """
    s = str(spec).strip()
    if s.lower().endswith(".zip"):
        return "sb3", {}
    kind, _, rest = s.partition(":")
    kind = kind.strip().lower()
    if kind not in CONTROLLER_KINDS:
        raise ValueError(f"unknown controller spec {spec!r}\n  " + _valid_specs())
    names = CONTROLLER_KINDS[kind][1]
    params: dict[str, float] = {}
    if rest.strip():
        for i, item in enumerate(rest.split(",")):
            item = item.strip()
            if not item:
                continue
            key, eq, val = item.partition("=")
            if not eq:  # positional (passive:50)
                if i >= len(names):
                    raise ValueError(f"controller spec {spec!r}: too many positional values\n  " + _valid_specs())
                key, val = names[i], key
            key = key.strip().lower()
            if key not in names:
                raise ValueError(f"controller spec {spec!r}: {kind!r} has no parameter {key!r} "
                                 f"(parameters: {', '.join(names)})\n  " + _valid_specs())
            try:
                params[key] = float(val)
            except ValueError:
                raise ValueError(f"controller spec {spec!r}: {key} = {val!r} is not a number") from None
    if kind == "passive" and "c_sh" not in params:
        raise ValueError(f"controller spec {spec!r}: passive needs a value, e.g. passive:50\n  " + _valid_specs())
    return kind, params


def make_controller(spec: str, env_or_config: Any = None) -> Controller | SB3Controller:
    """Build a controller from a spec string.

    Parameters
    ----------
    spec : str
        ``passive:50`` (or ``passive:c_sh=50``), ``scheduled`` / ``scheduled:margin=0.1``,
        ``onoff:threshold=2e-3,low=0,high=200``, ``clipped`` / ``clipped:q=0.1``, or a path
        ending in ``.zip`` (a saved SB3 model).
    env_or_config : env, vector env, ControllerConfig or None
        Where the controller reads the damper range, observation codec and model
        parameters (:meth:`ControllerConfig.from_env`); None: the env defaults.

    Raises
    ------
    ValueError
        On an unknown spec (the message lists the valid kinds) or invalid parameters.
    """
    kind, params = parse_spec(spec)
    if kind == "sb3":
        return SB3Controller(spec)
    config = ControllerConfig() if env_or_config is None else ControllerConfig.from_env(env_or_config)
    cls = CONTROLLER_KINDS[kind][0]
    return cls(**params, config=config)  # type: ignore[call-arg]
