"""Newmark-beta (average acceleration) integrator for the free-play NLG model.

One implementation, written over a leading batch axis, serves one run, a batch of runs
(sweeps, the vector environment) and the single environment.

Scheme (``PHYSICS_NOTES.md`` section 5)
---------------------------------------
* q = [y, theta] by Newmark-beta with beta = 1/4, gamma = 1/2 (no numerical damping)::

      q1 = q0 + h v0 + h^2/4 (a0 + a1),     v1 = v0 + h/2 (a0 + a1)

* Delta (first order, massless) by the trapezoidal rule on eq. (5); with the Newmark
  velocity update this is exactly
  ``Delta1 = Delta0 + (y1 - y0) + L (theta1 - theta0) + h V (theta0 + theta1) / 2``,
  linear in q1.
* Total equilibrium at the end of every step: eqs. (1)-(2) hold at t1 with the free-play
  moment M_theta(theta1).  The system is linear inside each free-play region
  (theta < -theta_fp, |theta| <= theta_fp, theta > theta_fp), so each region's step is
  an exact 2x2 linear solve.  The region is guessed from the predictor and corrected:
  because the step equation is a monotone, continuous, piecewise-linear function of
  theta1, the region of each trial solution moves monotonically toward the consistent
  one, so at most three solves are ever needed and the result is exact (no O(h) error
  at gap crossings, no iteration tolerance).
* Forward speed V and damper C_Sh are held constant over a *window* of ``n_sub``
  substeps (zero-order hold) and may change between windows (the environment's control
  period, a speed profile).  At each window start the accelerations are re-derived from
  equilibrium with the new V and C_Sh, because a change of damper coefficient changes
  the damper moment, and so the acceleration, instantly.

Failure handling: after every substep the new state is checked; a non-finite value, or
|theta| or |y| beyond the given limits, stops that batch element, keeps its last good
state and reports the substep index in ``fail_step`` (``-1`` means it ran to the end).
No NaN is written to the state.

Kernel outputs per window (``stats[b, w, :]``): max |y|, max |theta|, max |Delta|,
max |hub acceleration| over the window's substep ends, and the integral of theta'^2 dt
(trapezoidal) over the window, from which dissipated damper energy C_Sh * int theta'^2
follows.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from .model import N_COEF, N_STATE

__all__ = ["run_windows", "N_STATS", "N_REC", "STAT_NAMES", "REC_NAMES", "equilibrium_accel"]

#: Channels of the per-window statistics array.
STAT_NAMES = ("y_absmax", "theta_absmax", "Delta_absmax", "hub_accel_absmax", "theta_dot_sq_int")
N_STATS = len(STAT_NAMES)
#: Channels of recorded samples.
REC_NAMES = ("y", "theta", "y_dot", "theta_dot", "Delta", "hub_accel")
N_REC = len(REC_NAMES)

_JIT = {"fastmath": {"contract"}, "cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}


@nb.njit(inline="always", **_JIT)
def _region(theta: float, fp: float) -> int:
    if theta > fp:
        return 1
    if theta < -fp:
        return -1
    return 0


@nb.njit(**_JIT)
def _equilibrium(coef, b, V, csh, y, th, vy, vt, D, out):  # type: ignore[no-untyped-def]
    """Accelerations (y'', theta'') from eqs. (1)-(2) at a given state (M a = r)."""
    m = coef[b, 0]
    I = coef[b, 1]  # noqa: E741
    L = coef[b, 2]
    mLcg = m * coef[b, 3]
    K_S = coef[b, 4]
    C_S = coef[b, 5]
    K_th = coef[b, 6]
    C_t = coef[b, 7] + csh
    K_D = coef[b, 8]
    C_D = coef[b, 9]
    fp = coef[b, 10]
    if th > fp:
        Mth = K_th * (th - fp)
    elif th < -fp:
        Mth = K_th * (th + fp)
    else:
        Mth = 0.0
    FN = K_D * D + C_D * (V * th + vy + L * vt)  # eqs. (4)-(5)
    r1 = -(C_S * vy + K_S * y + FN)
    r2 = -(C_t * vt + Mth + L * FN)
    det = m * I - mLcg * mLcg
    out[0] = (I * r1 - mLcg * r2) / det
    out[1] = (m * r2 - mLcg * r1) / det


@nb.njit(**_JIT)
def _step_maps(m, I, mLcg, L, K_S, C_S, C_t, K_th, K_D, C_D, fp, V, h, P0, PK, qK):  # type: ignore[no-untyped-def]
    """Linear maps from the start-of-step vector s = (y, theta, y', theta', Delta, y'', theta'')
    to the end-of-step accelerations a1 = (y''1, theta''1), one per free-play region type.

    Derivation: with the Newmark predictors (a1 = 0)
    ``yh = y + h y' + h^2/4 y''``, ``vyh = y' + h/2 y''`` (same for theta) and
    ``Delta1 = Dh + b (y''1 + (L + h V/2) theta''1)``, ``Dh = Delta + (yh - y) + L (thh - theta)
    + h V/2 (theta + thh)`` (trapezoid on eq. 5), eqs. (1)-(2) at t1 read ``S_r a1 = r``
    with ``r`` linear in s.  ``S_r`` differs between regions only by K_theta h^2/4 in its
    (theta, theta) entry; outside the gap the moment K_theta (theta1 -+ theta_fp) adds
    the constant ``+- K_theta theta_fp`` to r.
    """
    bb = 0.25 * h * h
    gg = 0.5 * h
    hV2 = 0.5 * h * V
    # predictor rows (coefficients on s)
    e_yh = np.array([1.0, 0.0, h, 0.0, 0.0, bb, 0.0])
    e_thh = np.array([0.0, 1.0, 0.0, h, 0.0, 0.0, bb])
    e_vyh = np.array([0.0, 0.0, 1.0, 0.0, 0.0, gg, 0.0])
    e_vth = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, gg])
    e_Dh = np.array([0.0, 2.0 * hV2, h, L * h + hV2 * h, 1.0, bb, L * bb + hV2 * bb])
    e_Ddh = V * e_thh + e_vyh + L * e_vth  # eq. (5) at the predictor
    e_FNh = K_D * e_Dh + C_D * e_Ddh  # eq. (4)
    r1 = -(C_S * e_vyh + K_S * e_yh + e_FNh)
    r2 = -(C_t * e_vth + L * e_FNh)
    # F_N1 = FNh + fa_y y''1 + fa_t theta''1
    fa_y = K_D * bb + C_D * gg
    fa_t = K_D * bb * (L + hV2) + C_D * (V * bb + L * gg)
    S11 = m + C_S * gg + K_S * bb + fa_y
    S12 = mLcg + fa_t
    S21 = mLcg + L * fa_y
    S22 = I + C_t * gg + L * fa_t
    # region inside the gap: M_theta = 0
    inv = 1.0 / (S11 * S22 - S12 * S21)
    for j in range(7):
        P0[0, j] = (S22 * r1[j] - S12 * r2[j]) * inv
        P0[1, j] = (S11 * r2[j] - S21 * r1[j]) * inv
    # outside: M_theta = K_theta (thh + bb theta''1 - reg theta_fp)
    S22K = S22 + K_th * bb
    invK = 1.0 / (S11 * S22K - S12 * S21)
    for j in range(7):
        r2K = r2[j] - K_th * e_thh[j]
        PK[0, j] = (S22K * r1[j] - S12 * r2K) * invK
        PK[1, j] = (S11 * r2K - S21 * r1[j]) * invK
    qK[0] = (-S12 * K_th * fp) * invK
    qK[1] = (S11 * K_th * fp) * invK


@nb.njit(**_JIT)
def _integrate_element(
    b, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
    theta_limit, y_limit,
):  # type: ignore[no-untyped-def]
    m = coef[b, 0]
    I = coef[b, 1]  # noqa: E741
    L = coef[b, 2]
    mLcg = m * coef[b, 3]
    K_S = coef[b, 4]
    C_S = coef[b, 5]
    K_th = coef[b, 6]
    K_D = coef[b, 8]
    C_D = coef[b, 9]
    fp = coef[b, 10]
    bb = 0.25 * h * h  # Newmark beta h^2
    gg = 0.5 * h  # Newmark gamma h
    n_win = V.shape[1]
    n_rec = rec.shape[1]
    acc = np.empty(2)

    y = x[b, 0]
    th = x[b, 1]
    vy = x[b, 2]
    vt = x[b, 3]
    D = x[b, 4]
    fail_step[b] = -1
    k = 0  # substeps completed in this call
    P0 = np.empty((2, 7))  # region |theta1| <= theta_fp: a1 = P0 @ s
    PK = np.empty((2, 7))  # regions |theta1| > theta_fp: a1 = PK @ s + reg * qK
    qK = np.empty(2)
    for w in range(n_win):
        Vw = V[b, w]
        C_t = coef[b, 7] + csh[b, w]
        # Accelerations re-derived from equilibrium with this window's V and C_Sh.
        _equilibrium(coef, b, Vw, csh[b, w], y, th, vy, vt, D, acc)
        ay = acc[0]
        at = acc[1]
        hV2 = 0.5 * h * Vw
        _step_maps(m, I, mLcg, L, K_S, C_S, C_t, K_th, K_D, C_D, fp, Vw, h, P0, PK, qK)
        p00, p01, p02, p03, p04, p05, p06 = P0[0, 0], P0[0, 1], P0[0, 2], P0[0, 3], P0[0, 4], P0[0, 5], P0[0, 6]
        p10, p11, p12, p13, p14, p15, p16 = P0[1, 0], P0[1, 1], P0[1, 2], P0[1, 3], P0[1, 4], P0[1, 5], P0[1, 6]
        k00, k01, k02, k03, k04, k05, k06 = PK[0, 0], PK[0, 1], PK[0, 2], PK[0, 3], PK[0, 4], PK[0, 5], PK[0, 6]
        k10, k11, k12, k13, k14, k15, k16 = PK[1, 0], PK[1, 1], PK[1, 2], PK[1, 3], PK[1, 4], PK[1, 5], PK[1, 6]
        q0 = qK[0]
        q1 = qK[1]

        s_y = 0.0
        s_t = 0.0
        s_D = 0.0
        s_a = 0.0
        s_int = 0.0
        for _ in range(n_sub):
            thh = th + h * vt + bb * at  # Newmark predictor of theta1 (a1 = 0)
            reg = _region(thh, fp)
            ay1 = 0.0
            at1 = 0.0
            for _it in range(3):
                if reg == 0:
                    ay1 = ((p00 * y + p01 * th) + (p02 * vy + p03 * vt)) + ((p04 * D + p05 * ay) + p06 * at)
                    at1 = ((p10 * y + p11 * th) + (p12 * vy + p13 * vt)) + ((p14 * D + p15 * ay) + p16 * at)
                else:
                    ay1 = ((k00 * y + k01 * th) + (k02 * vy + k03 * vt)) + ((k04 * D + k05 * ay) + (k06 * at + reg * q0))
                    at1 = ((k10 * y + k11 * th) + (k12 * vy + k13 * vt)) + ((k14 * D + k15 * ay) + (k16 * at + reg * q1))
                new_reg = _region(thh + bb * at1, fp)
                if new_reg == reg:
                    break
                reg = new_reg
            y1 = y + h * vy + bb * (ay + ay1)
            th1 = thh + bb * at1
            vy1 = vy + gg * (ay + ay1)
            vt1 = vt + gg * (at + at1)
            # trapezoidal rule on eq. (5), exact with the Newmark velocity update
            D1 = D + (y1 - y) + L * (th1 - th) + hV2 * (th + th1)
            if not (abs(th1) <= theta_limit and abs(y1) <= y_limit and abs(D1) < 1e300
                    and abs(vy1) < 1e300 and abs(vt1) < 1e300):
                fail_step[b] = k
                break
            s_int += gg * (vt * vt + vt1 * vt1)
            y = y1
            th = th1
            vy = vy1
            vt = vt1
            D = D1
            ay = ay1
            at = at1
            k += 1
            hub = ay + L * at
            s_y = max(s_y, abs(y))
            s_t = max(s_t, abs(th))
            s_D = max(s_D, abs(D))
            s_a = max(s_a, abs(hub))
            if k >= rec_start and n_rec > 0:
                j = k - rec_start
                if j % rec_every == 0:
                    j //= rec_every
                    if j < n_rec:
                        rec[b, j, 0] = y
                        rec[b, j, 1] = th
                        rec[b, j, 2] = vy
                        rec[b, j, 3] = vt
                        rec[b, j, 4] = D
                        rec[b, j, 5] = hub
        stats[b, w, 0] = s_y
        stats[b, w, 1] = s_t
        stats[b, w, 2] = s_D
        stats[b, w, 3] = s_a
        stats[b, w, 4] = s_int
        if fail_step[b] >= 0:
            break
    x[b, 0] = y
    x[b, 1] = th
    x[b, 2] = vy
    x[b, 3] = vt
    x[b, 4] = D
    acc_out[b, 0] = ay
    acc_out[b, 1] = at


@nb.njit(**_JIT)
def _run_serial(x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
                theta_limit, y_limit):  # type: ignore[no-untyped-def]
    for b in range(x.shape[0]):
        _integrate_element(b, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats,
                           acc_out, fail_step, theta_limit, y_limit)


@nb.njit(parallel=True, **_JIT)
def _run_parallel(x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
                  theta_limit, y_limit):  # type: ignore[no-untyped-def]
    for b in nb.prange(x.shape[0]):
        _integrate_element(b, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats,
                           acc_out, fail_step, theta_limit, y_limit)


@nb.njit(**_JIT)
def _equilibrium_batch(x, coef, V, csh, out):  # type: ignore[no-untyped-def]
    acc = np.empty(2)
    for b in range(x.shape[0]):
        _equilibrium(coef, b, V[b], csh[b], x[b, 0], x[b, 1], x[b, 2], x[b, 3], x[b, 4], acc)
        out[b, 0] = acc[0]
        out[b, 1] = acc[1]


#: Batch size from which the multi-threaded driver is used.
PARALLEL_MIN_BATCH = 64


def run_windows(
    x: NDArray[np.float64],
    coef: NDArray[np.float64],
    V: NDArray[np.float64],
    c_sh: NDArray[np.float64],
    h: float,
    n_sub: int,
    *,
    rec: NDArray[np.float64] | None = None,
    rec_start: int = 1,
    rec_every: int = 1,
    stats: NDArray[np.float64] | None = None,
    acc_out: NDArray[np.float64] | None = None,
    fail_step: NDArray[np.int64] | None = None,
    theta_limit: float = 0.5,
    y_limit: float = 1.0,
    parallel: bool | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Advance a batch of states in place over ``W`` windows of ``n_sub`` substeps.

    Parameters
    ----------
    x : ndarray, shape (B, 5), float64, C-contiguous
        States ``[y, theta, y', theta', Delta]`` (SI), updated in place.
    coef : ndarray, shape (B, N_COEF)
        Packed coefficients (:func:`shimmy_env.physics.model.pack_coefficients`).
    V, c_sh : ndarray, shape (B, W)
        Forward speed [m/s] and damper coefficient [N m s/rad] held over each window.
    h : float
        Substep [s].
    n_sub : int
        Substeps per window.
    rec : ndarray, shape (B, R, 6), optional
        Receives samples ``REC_NAMES`` after substep ``rec_start + j * rec_every``
        (counted from 1 within this call).
    stats : ndarray, shape (B, W, 5), optional
        Receives the per-window statistics ``STAT_NAMES``.
    acc_out : ndarray, shape (B, 2), optional
        Receives the accelerations (y'', theta'') at the final state.
    fail_step : ndarray, shape (B,), int64, optional
        Receives the index of the substep that failed (-1: none).
    theta_limit, y_limit : float
        Bounds [rad], [m] beyond which an element is stopped as failed.
    parallel : bool, optional
        Force the threaded (``True``) or serial driver; default by batch size.

    Returns
    -------
    stats, acc_out, fail_step : ndarray
    """
    B = x.shape[0]
    W = V.shape[1]
    if rec is None:
        rec = _EMPTY_REC
    if stats is None:
        stats = np.empty((B, W, N_STATS))
    if acc_out is None:
        acc_out = np.empty((B, 2))
    if fail_step is None:
        fail_step = np.empty(B, dtype=np.int64)
    run = _run_parallel if (parallel if parallel is not None else B >= PARALLEL_MIN_BATCH) else _run_serial
    run(x, coef, V, c_sh, float(h), int(n_sub), int(rec_start), int(rec_every), rec, stats, acc_out,
        fail_step, float(theta_limit), float(y_limit))
    return stats, acc_out, fail_step


_EMPTY_REC = np.empty((1, 0, N_REC))


def equilibrium_accel(
    x: NDArray[np.float64], coef: NDArray[np.float64], V: NDArray[np.float64], c_sh: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Accelerations (y'', theta'') satisfying eqs. (1)-(2) at states ``x`` (B, 5)."""
    out = np.empty((x.shape[0], 2))
    _equilibrium_batch(np.ascontiguousarray(x, dtype=np.float64), coef,
                       np.ascontiguousarray(V, dtype=np.float64),
                       np.ascontiguousarray(c_sh, dtype=np.float64), out)
    return out


assert N_STATE == 5 and N_COEF == 11
