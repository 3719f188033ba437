"""Design tables of the classical damper laws: steering-free critical speeds, the speed
schedule of the scheduled passive damper, and the LQR gains of the clipped-optimal law.

All tables are built on the linear model of :mod:`shimmy_env.physics`
(:func:`~shimmy_env.physics.state_matrix`, steering free: K_theta = 0, the dynamics inside
the free-play gap), using that the state matrix is affine in the forward speed V [m/s] and
the damper coefficient C_Sh [N m s/rad]: ``A(V, C) = A0 + V AV + C AC``.  That lets one
``numpy.linalg.eigvals`` call evaluate the largest eigenvalue real part on a whole (V, C)
grid (:func:`growth_rate_table`).

Why not :func:`shimmy_env.physics.critical_speed` per damper value: it gives the same
critical speeds to within the table's interpolation error (< 0.05 km/h; the tests check
both against each other and against the values of docs/physics.md, section "Critical speeds"),
but not the same floating-point
numbers (Brent refinement of ``max_growth_rate(state_matrix(V, C))`` vs. linear
interpolation of the grid's growth rate), and the speed schedule (hence the shipped
evaluation of ``scheduled``) is defined by this grid scan.  The grid scan is kept so that
the schedule and the LQR gains are bit-identical to the ones the published evaluation used.

Tables are cached per (frozen) parameter set and returned read-only.

Units: speeds in tables [km/h], V [m/s], C_Sh [N m s/rad], growth rates [1/s].
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_continuous_are

from ..physics import KMH, STATE_NAMES, NLGParams, state_matrix

__all__ = ["steering_free_critical_speed_table", "growth_rate_table", "speed_schedule_table", "lqr_gain_table"]

#: Column of the state matrix (and of the LQR gain) of the swivel rate theta', where the damper acts.
_THETA_DOT = STATE_NAMES.index("theta_dot")
#: Steering-free critical speed is evaluated this far above (1 + margin) V [km/h] (covers the
#: table's interpolation error, < 0.05 km/h, so the schedule never sits on the stability edge).
_PAD_KMH = 0.2

def _affine_state_matrices(params: NLGParams, steering_free: bool) -> tuple[NDArray[np.float64], ...]:
    """A(V, C) = A0 + V AV + C AC exactly (the state matrix is affine in V [m/s] and C_Sh)."""
    A0 = state_matrix(params, 0.0, C_Sh=0.0, steering_free=steering_free)
    AV = state_matrix(params, 1.0, C_Sh=0.0, steering_free=steering_free) - A0
    AC = state_matrix(params, 0.0, C_Sh=1.0, steering_free=steering_free) - A0
    return A0, AV, AC


@functools.lru_cache(maxsize=32)
def growth_rate_table(params: NLGParams, c_lo: float, c_hi: float, n_c: int, v_hi_kmh: float, dv_kmh: float,
                      steering_free: bool) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Largest eigenvalue real part of the linear model on a (V, C_Sh) grid.

    Parameters
    ----------
    params : NLGParams
    c_lo, c_hi : float
        Damper range of the grid [N m s/rad].
    n_c : int
        Number of damper values (``linspace(c_lo, c_hi, n_c)``).
    v_hi_kmh, dv_kmh : float
        Speed grid ``0, dv, ..., v_hi`` [km/h] (the first node is 1e-3 km/h).
    steering_free : bool
        K_theta = 0 (the in-gap model).

    Returns
    -------
    speeds_kmh : ndarray, shape (nV,)
    c_grid : ndarray, shape (nC,)
    rate : ndarray, shape (nV, nC)
        Largest eigenvalue real part [1/s] (read-only arrays, cached).
    """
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
    v, _, rate = growth_rate_table(params, float(c[0]), float(c[-1]), int(c.size), float(v_max_kmh), float(dv_kmh),
                                   True)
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




@functools.lru_cache(maxsize=32)
def speed_schedule_table(params: NLGParams, c_min: float, c_max: float, max_speed_kmh: float, margin: float,
                         min_decay: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Schedule C_Sh(V) of the scheduled passive damper on a 1 km/h grid.

    ``C_Sh(V) = min { C : V_cr,free(C) >= (1 + margin) V + 0.2 km/h and growth_rate_free(V, C)
    <= -min_decay }`` (see :class:`shimmy_env.control.ScheduledPassiveController`).

    Parameters
    ----------
    params : NLGParams
    c_min, c_max : float
        Damper range [N m s/rad].
    max_speed_kmh : float
        Highest tabulated speed [km/h].
    margin : float
        Relative speed margin [-].
    min_decay : float
        Required steering-free decay rate [1/s] (0: none).

    Returns
    -------
    speeds_kmh, c_sh : ndarray
        Speeds 0, 1, ..., max_speed_kmh [km/h] and the schedule [N m s/rad] (read-only, cached).
    """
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
        v, c, rate = growth_rate_table(params, c_min, c_max, n_c, float(max_speed_kmh), 2.0, True)
        ok = rate <= -min_decay
        # least qualifying C; where none qualifies, the C with the fastest decay
        c_b = np.where(ok.any(axis=1), c[np.argmax(ok, axis=1)], c[np.argmin(rate, axis=1)])
        c_tab = np.maximum(c_a, np.interp(v_tab, v, c_b))
    c_tab = np.clip(c_tab, c_min, c_max)
    c_tab.flags.writeable = False
    v_tab.flags.writeable = False
    return v_tab, c_tab


@functools.lru_cache(maxsize=32)
def lqr_gain_table(params: NLGParams, c_min: float, c_max: float, max_speed_kmh: float,
                   q: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """LQR gains of the clipped-optimal law on the steering-free model (damper at ``c_min``).

    Parameters
    ----------
    params : NLGParams
    c_min, c_max : float
        Damper range [N m s/rad] (c_max sets the control weight).
    max_speed_kmh : float
        Highest tabulated speed [km/h].
    q : float
        State weight relative to the control weight [-].

    Returns
    -------
    speeds_kmh : ndarray, shape (nV,)
        1, 5, 10, ..., max_speed_kmh [km/h].
    K : ndarray, shape (nV, 5)
        Gains on the state (order :data:`shimmy_env.physics.STATE_NAMES`): moment u = -K x [N m]
        (read-only, cached).
    """
    A0, AV, AC = _affine_state_matrices(params, True)
    B = AC[:, _THETA_DOT:_THETA_DOT + 1]  # the damper moment u = C theta' enters exactly like C_Sh's column
    w = 2.0 * math.pi * params.f_steering_free_hz
    L = params.L
    scale = {"y": L, "theta": 1.0, "y_dot": L * w, "theta_dot": w, "Delta": L}  # state at unit swivel amplitude
    xs = np.array([scale[n] for n in STATE_NAMES])
    Q = q * np.diag(1.0 / xs**2)
    R = np.array([[1.0 / (c_max * w) ** 2]])
    v_tab = np.r_[1.0, np.arange(5.0, max_speed_kmh + 5.0, 5.0)]
    K = np.full((v_tab.size, len(STATE_NAMES)), np.nan)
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
    for j in range(len(STATE_NAMES)):  # fill any failed node from its neighbours
        K[~good, j] = np.interp(v_tab[~good], v_tab[good], K[good, j])
    K.flags.writeable = False
    v_tab.flags.writeable = False
    return v_tab, K
