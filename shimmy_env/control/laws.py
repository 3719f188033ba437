"""The classical shimmy-damper laws for ``NLGShimmy-v0``: passive, speed-scheduled, on-off,
rate ramp and clipped-optimal.

Each law is a :class:`~shimmy_env.control.base.Controller`: it decodes the physical values it
measures from the observation, computes the damper coefficient C_Sh and encodes the action.

==============  =========================================  =====================================
kind            law                                        measures
==============  =========================================  =====================================
``passive``     constant C_Sh                              nothing
``scheduled``   C_Sh(V) = least C with steering-free       forward speed V
                V_cr(C) >= (1 + margin) V
``onoff``       C_Sh = high if abs(theta') > threshold     swivel rate theta' (the damper's
                else low                                   relative velocity), in state or
                                                           sensor mode
``ramp``        C_Sh rises linearly from low to high as    swivel rate theta', in state or
                abs(theta') goes from deadband to          sensor mode
                saturation
``clipped``     LQR moment at the current V, C_Sh =        full state [y, theta, y', theta',
                clip(c_min + u / theta', c_min, c_max)     Delta] and V (state mode only)
==============  =========================================  =====================================

None of them measures the free play theta_fp (not observed on an aircraft).  The design
tables (schedule, LQR gains) are in :mod:`shimmy_env.control.design`; build a law from a spec
string with :func:`shimmy_env.control.make_controller`.

Units: C_Sh [N m s/rad], V [m/s] (tables in km/h where named), swivel rate [rad/s], damper
moment [N m].
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..physics import KMH, STATE_NAMES
from .base import Controller, ControllerConfig
from .design import lqr_gain_table, speed_schedule_table

__all__ = ["PassiveController", "ScheduledPassiveController", "OnOffController", "RampController",
           "ClippedOptimalController"]


def _fmt(x: float) -> str:
    return f"{x:g}"


def _damper_levels(kind: str, low: float | None, high: float | None,
                   cfg: ControllerConfig) -> tuple[float, float]:
    """A switching law's (low, high) damper levels [N m s/rad]: default c_min and c_max,
    within the damper range and ordered (ValueError naming the law and the level)."""
    lo_ = cfg.c_min if low is None else float(low)
    hi = cfg.c_max if high is None else float(high)
    for name, val in (("low", lo_), ("high", hi)):
        if not (math.isfinite(val) and cfg.c_min <= val <= cfg.c_max):
            raise ValueError(f"{kind} {name} = {val!r} N m s/rad is outside the damper range "
                             f"[{cfg.c_min:g}, {cfg.c_max:g}]")
    if lo_ > hi:
        raise ValueError(f"{kind} low = {lo_:g} must not exceed high = {hi:g}")
    return lo_, hi


def _speed_schedule(kind: str, speed_exponent: float, ref_speed_kmh: float) -> tuple[float, float]:
    """A law's validated speed schedule (exponent [-] in [0, 4], reference speed [km/h] > 0)."""
    p, ref = float(speed_exponent), float(ref_speed_kmh)
    if not (math.isfinite(p) and 0.0 <= p <= 4.0):
        raise ValueError(f"{kind} speed_exponent = {speed_exponent!r} must be in [0, 4]")
    if not (math.isfinite(ref) and ref > 0.0):
        raise ValueError(f"{kind} ref_speed_kmh = {ref_speed_kmh!r} km/h must be > 0")
    return p, ref


def _schedule_spec(speed_exponent: float, ref_speed_kmh: float) -> str:
    """The spec suffix of a speed schedule ("" without one)."""
    if speed_exponent == 0.0:
        return ""
    return f",speed_exponent={_fmt(speed_exponent)},ref_speed_kmh={_fmt(ref_speed_kmh)}"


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
    :func:`~shimmy_env.control.design.steering_free_critical_speed_table` on a 1 N m s/rad grid (for the default range)
    and linear interpolation between grid values; the speed condition is evaluated 0.2 km/h
    above (1 + margin) V so that the interpolation never lands on the unstable side.

    Parameters
    ----------
    margin : float
        Relative speed margin [-], in [0, 10] (default 0.1: the damper is sized for a speed 10 %
        above the current one).
    min_decay : float
        Smallest decay rate required of the steering-free linearisation at V [1/s], in [0, 1000]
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
        for name, val, hi in (("margin", margin, 10.0), ("min_decay", min_decay, 1e3)):
            if not (math.isfinite(float(val)) and 0.0 <= float(val) <= hi):
                raise ValueError(f"scheduled {name} = {val!r} must be a finite number in [0, {hi:g}]")
        self.margin = float(margin)
        self.min_decay = float(min_decay)
        self._v_tab, self._c_tab = speed_schedule_table(self.config.params, self.config.c_min, self.config.c_max,
                                                        self.config.max_speed_kmh, self.margin, self.min_decay)

    @property
    def spec(self) -> str:
        return f"scheduled:margin={_fmt(self.margin)},min_decay={_fmt(self.min_decay)}"

    def schedule(self, speed_kmh: ArrayLike) -> NDArray[np.float64]:
        """C_Sh(V) [N m s/rad] at speeds ``speed_kmh`` [km/h]."""
        return np.interp(np.asarray(speed_kmh, dtype=float), self._v_tab, self._c_tab)

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        return self.schedule(np.asarray(phys["V"]) / KMH)


# ---------------------------------------------------------------------------- on-off
class OnOffController(Controller):
    """On-off semi-active damper: ``high`` when abs(theta') exceeds the threshold, else ``low``.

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
    speed_exponent : float
        Speed schedule of the threshold [-], in [0, 4]: the threshold is ``threshold *
        (ref_speed_kmh / V) ** speed_exponent`` (V floored at 1 m/s), so with an exponent > 0
        the damper switches on at smaller rates at high speed, where free-play limit cycles
        grow fastest, and at larger rates at low speed.  Default 0: a constant threshold.
    ref_speed_kmh : float
        Speed at which the threshold is ``threshold`` [km/h], > 0 (default 150).
    max_threshold : float
        Upper bound of the scheduled threshold [rad/s], > 0 (default inf: none).  With
        ``max_threshold = threshold`` the schedule only lowers the threshold above
        ``ref_speed_kmh`` and keeps it constant below, where a larger threshold lets small
        free plays (5e-4 rad at 40-100 km/h) settle into limit cycles.
    config : ControllerConfig, optional

    Notes
    -----
    Measures the swivel rate theta' (available in both observation modes), and the speed V
    when ``speed_exponent`` > 0.
    """

    kind = "onoff"
    # per instance: V joins when the threshold is speed-scheduled (base: a ClassVar)
    measures: tuple[str, ...] = ("theta_dot",)  # type: ignore[misc]

    def __init__(self, threshold: float = 2e-3, low: float | None = None, high: float | None = None,
                 speed_exponent: float = 0.0, ref_speed_kmh: float = 150.0,
                 max_threshold: float = math.inf, config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        self.threshold = float(threshold)
        self.speed_exponent, self.ref_speed_kmh = _speed_schedule(self.kind, speed_exponent, ref_speed_kmh)
        self.max_threshold = float(max_threshold)
        if not (math.isfinite(self.threshold) and self.threshold >= 0.0):
            raise ValueError(f"onoff threshold = {threshold!r} rad/s must be a finite number >= 0")
        if not (self.max_threshold > 0.0):  # inf allowed (no bound); nan and <= 0 refused
            raise ValueError(f"onoff max_threshold = {max_threshold!r} rad/s must be > 0")
        if self.max_threshold < math.inf and self.speed_exponent == 0.0:
            raise ValueError("onoff max_threshold bounds the speed schedule: it needs speed_exponent > 0")
        if self.speed_exponent > 0.0:
            self.measures = ("theta_dot", "V")
        self.low, self.high = _damper_levels(self.kind, low, high, self.config)

    @property
    def spec(self) -> str:
        out = f"onoff:threshold={_fmt(self.threshold)},low={_fmt(self.low)},high={_fmt(self.high)}"
        out += _schedule_spec(self.speed_exponent, self.ref_speed_kmh)
        if self.max_threshold < math.inf:
            out += f",max_threshold={_fmt(self.max_threshold)}"
        return out

    def thresholds(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        """Switching rate [rad/s] at speeds ``speed_mps`` [m/s]."""
        V = np.maximum(np.asarray(speed_mps, dtype=np.float64), 1.0)
        return np.minimum(self.threshold * (self.ref_speed_kmh * KMH / V) ** self.speed_exponent,
                          self.max_threshold)

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        rate = np.abs(np.asarray(phys["theta_dot"]))
        thr = self.threshold if self.speed_exponent == 0.0 else self.thresholds(phys["V"])  # plain law: no array
        return np.where(rate > thr, self.high, self.low)


class RampController(Controller):
    """Rate-ramp semi-active damper: C_Sh rises linearly with abs(theta') between two rates.

    ``C_Sh = low + (high - low) * clip((abs(theta') - deadband) / (saturation - deadband), 0, 1)``

    The continuous counterpart of :class:`OnOffController` (which is the limit
    ``saturation -> deadband``).  The on-off law applies ``high`` as soon as the rate crosses
    its threshold, so a small forced swivel response (the runway track of
    ``NLGShimmyRealistic-v0``) triggers the full damping; the ramp damps that response in
    proportion to its rate, and a growing free-play oscillation, whose rate passes
    ``saturation``, still meets ``high``.

    Parameters
    ----------
    deadband : float
        Rate [rad/s], >= 0, below which the damper stays at ``low`` (default 0.01).
    saturation : float
        Rate [rad/s], > ``deadband``, from which the damper is at ``high`` (default 0.04).
    low, high : float, optional
        Damper levels [N m s/rad]; default c_min and c_max.
    speed_exponent : float
        Speed schedule [-], in [0, 4]: above ``ref_speed_kmh`` both rates are multiplied by
        ``(ref_speed_kmh / V) ** speed_exponent``, so the damper stiffens at smaller rates at
        high speed, where free-play limit cycles grow fastest and the forced response peaks;
        below ``ref_speed_kmh`` the rates stay as given (raising them there lets small free
        plays settle into limit cycles, as with :class:`OnOffController`).  Default 0: no
        schedule.
    ref_speed_kmh : float
        Speed above which the schedule lowers the rates [km/h], > 0 (default 150).
    config : ControllerConfig, optional

    Notes
    -----
    Measures the swivel rate theta' (available in both observation modes), and the speed V
    when ``speed_exponent`` > 0.
    """

    kind = "ramp"
    # per instance: V joins when the rates are speed-scheduled (base: a ClassVar)
    measures: tuple[str, ...] = ("theta_dot",)  # type: ignore[misc]

    def __init__(self, deadband: float = 0.01, saturation: float = 0.04, low: float | None = None,
                 high: float | None = None, speed_exponent: float = 0.0, ref_speed_kmh: float = 150.0,
                 config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        self.deadband = float(deadband)
        self.saturation = float(saturation)
        self.speed_exponent, self.ref_speed_kmh = _speed_schedule(self.kind, speed_exponent, ref_speed_kmh)
        if self.speed_exponent > 0.0:
            self.measures = ("theta_dot", "V")
        if not (math.isfinite(self.deadband) and self.deadband >= 0.0):
            raise ValueError(f"ramp deadband = {deadband!r} rad/s must be a finite number >= 0")
        if not (math.isfinite(self.saturation) and self.saturation > self.deadband):
            raise ValueError(f"ramp saturation = {saturation!r} rad/s must be a finite number > deadband "
                             f"= {self.deadband:g}")
        self.low, self.high = _damper_levels(self.kind, low, high, self.config)

    @property
    def spec(self) -> str:
        return (f"ramp:deadband={_fmt(self.deadband)},saturation={_fmt(self.saturation)},"
                f"low={_fmt(self.low)},high={_fmt(self.high)}"
                + _schedule_spec(self.speed_exponent, self.ref_speed_kmh))

    def rate_scale(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        """Factor [-] on both rates at speeds ``speed_mps`` [m/s]: min((ref / V)^p, 1)."""
        V = np.maximum(np.asarray(speed_mps, dtype=np.float64), 1.0)
        return np.minimum((self.ref_speed_kmh * KMH / V) ** self.speed_exponent, 1.0)

    def fraction(self, rate: ArrayLike) -> NDArray[np.float64]:
        """The ramp's fraction [-] in [0, 1] of the way from ``low`` to ``high`` at the absolute
        rate ``rate`` [rad/s] (already divided by :meth:`rate_scale` when scheduled)."""
        r = np.asarray(rate, dtype=np.float64)
        return np.clip((r - self.deadband) / (self.saturation - self.deadband), 0.0, 1.0)

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        rate = np.abs(np.asarray(phys["theta_dot"]))
        if self.speed_exponent > 0.0:
            rate = rate / self.rate_scale(phys["V"])  # same as scaling both rates by the factor
        return self.low + (self.high - self.low) * self.fraction(rate)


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
    measures = (*STATE_NAMES, "V")

    def __init__(self, q: float = 0.1, config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        if not (math.isfinite(float(q)) and float(q) > 0.0):
            raise ValueError(f"clipped q = {q!r} must be a finite number > 0")
        self.q = float(q)
        self._v_tab, self._k_tab = lqr_gain_table(self.config.params, self.config.c_min, self.config.c_max,
                                                  self.config.max_speed_kmh, self.q)

    @property
    def spec(self) -> str:
        return f"clipped:q={_fmt(self.q)}"

    def gains(self, speed_kmh: ArrayLike) -> NDArray[np.float64]:
        """LQR gains K(V), shape (..., 5), at speeds [km/h]: desired moment u = -K x [N m]."""
        v = np.asarray(speed_kmh, dtype=float)
        return np.stack([np.interp(v, self._v_tab, self._k_tab[:, j]) for j in range(len(STATE_NAMES))], axis=-1)

    def desired_moment(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        """Desired extra damper moment u = -K(V) x [N m] (positive opposes positive theta')."""
        K = self.gains(np.asarray(phys["V"]) / KMH)
        x = np.stack([np.asarray(phys[n]) for n in STATE_NAMES], axis=-1)
        return -np.einsum("...j,...j->...", K, x)

    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        u = self.desired_moment(phys)
        td = np.asarray(phys["theta_dot"], dtype=float)
        cfg = self.config
        same = (u * td > 0.0) & (np.abs(td) > 1e-300)
        c_extra = np.divide(u, td, out=np.zeros_like(u), where=same)
        return np.clip(cfg.c_min + c_extra, cfg.c_min, cfg.c_max)
