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
  an exact linear solve: the in-gap solution is a fixed 2x7 map of the start-of-step
  vector, and the outer regions' solutions are rank-1 (Sherman-Morrison) updates of it,
  because K_theta changes one entry of the step matrix.  The step equation is a
  monotone, continuous, piecewise-linear function of theta1, so exactly one region's
  solution lands in its own region; it is selected exactly (no O(h) error at gap
  crossings, no iteration tolerance).
* Forward speed V and damper C_Sh are held constant over a *window* of ``n_sub``
  substeps (zero-order hold) and may change between windows (the environment's control
  period, a speed profile).  At each window start the accelerations are re-derived from
  equilibrium with the new V and C_Sh, because a change of damper coefficient changes
  the damper moment, and so the acceleration, instantly.

Failure handling: a non-finite value, or |theta| or |y| beyond the given (finite, > 0)
limits at a substep end, stops that batch element, keeps its last good state and reports
the substep index in ``fail_step`` (``-1`` means it ran to the end).  No NaN is written
to the state.  The element-major driver checks after every substep; the block driver
checks once per window, exactly (from the window maxima of |y| and |theta| and the end
state), and replays a failed element's window serially to stop at the same substep.

Kernel outputs per window (``stats[b, w, :]``): max |y|, max |theta|, max |Delta|,
max |hub acceleration| over the window's substep ends, and the integral of theta'^2 dt
(trapezoidal) over the window, from which dissipated damper energy C_Sh * int theta'^2
follows.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np
from numba import types as nbtypes
from numba.extending import intrinsic
from numpy.typing import NDArray

from .model import N_COEF, N_STATE

__all__ = ["run_windows", "bind_windows", "entry_point", "N_STATS", "N_REC", "STAT_NAMES", "REC_NAMES",
           "equilibrium_accel", "integrate_block", "block_work", "BK", "BLOCK_WORK_LEN", "BLOCK_MIN_BATCH",
           "WK_STATE", "WK_STATS", "WK_FAIL"]

#: Channels of the per-window statistics array.
STAT_NAMES = ("y_absmax", "theta_absmax", "Delta_absmax", "hub_accel_absmax", "theta_dot_sq_int")
N_STATS = len(STAT_NAMES)
#: Channels of recorded samples.
REC_NAMES = ("y", "theta", "y_dot", "theta_dot", "Delta", "hub_accel")
N_REC = len(REC_NAMES)

_JIT: dict[str, Any] = {"fastmath": {"contract"}, "cache": True, "nogil": True, "error_model": "numpy",
                        "boundscheck": False}


#: LLVM function attribute that lets the block driver's loops use 512-bit vectors.
_WIDE_VECTORS_ATTR = '"prefer-vector-width"="512"'


@intrinsic
def _prefer_wide_vectors(typingctx):  # type: ignore[no-untyped-def]
    """Mark the enclosing compiled function ``"prefer-vector-width"="512"``.

    LLVM's x86 cost model defaults to 256-bit vectors even on AVX-512 CPUs (a tuning
    choice against the clock drop of older Xeons); the block driver's substep loop is
    pure double-precision arithmetic on L1-resident rows, which runs markedly faster 8 wide
    than 4 wide on this project's benchmark machine.  This is what clang's
    ``-mprefer-vector-width=512`` does, per function, so the rest of a program's numba code
    keeps numba's defaults.  On CPUs without AVX-512 the attribute has no effect, and if
    llvmlite stops accepting it the call is a no-op (results are the same either way:
    only the vector width of independent per-element lanes changes).
    """
    sig = nbtypes.void()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        try:  # llvmlite's FunctionAttributes accepts only enum attributes through .add()
            set.add(builder.function.attributes, _WIDE_VECTORS_ATTR)
        except Exception:  # noqa: BLE001 - an optimisation hint only  # pragma: no cover
            pass
        return context.get_dummy_value()

    return sig, codegen


@nb.njit(inline="always", **_JIT)
def _coefs(coef, b):  # type: ignore[no-untyped-def]
    """Row b of the packed coefficients as a tuple (see ``model.COEF_NAMES``)."""
    return (coef[b, 0], coef[b, 1], coef[b, 2], coef[b, 3], coef[b, 4], coef[b, 5], coef[b, 6], coef[b, 7],
            coef[b, 8], coef[b, 9], coef[b, 10])


@nb.njit(inline="always", **_JIT)
def _equilibrium(c, V, csh, y, th, vy, vt, D):  # type: ignore[no-untyped-def]
    """Accelerations (y'', theta'') from eqs. (1)-(2) at a given state (M a = r); c = coefficients."""
    m, I, L, L_cg, K_S, C_S, K_th, C_th, K_D, C_D, fp = c  # noqa: E741
    mLcg = m * L_cg
    Mth = K_th * (th - min(max(th, -fp), fp))  # eq. (3): K_theta times the dead zone
    FN = K_D * D + C_D * (V * th + vy + L * vt)  # eqs. (4)-(5)
    r1 = -(C_S * vy + K_S * y + FN)
    r2 = -((C_th + csh) * vt + Mth + L * FN)
    det = m * I - mLcg * mLcg
    return (I * r1 - mLcg * r2) / det, (m * r2 - mLcg * r1) / det


#: Rows of the per-element step-map table (see :func:`_maps_into`).
N_MAP = 22
#: Elements per block of the block-major driver, and the row stride of the work array.
#: A compile-time stride lets LLVM prove the rows disjoint and vectorise over elements.
BK = 64
#: Work-array rows before the maps: state (7), window statistics (5), fail step,
#: coefficients (11), V, C_Sh.
_FAIL = 12
#: Rows of a block's work array that hold, after :func:`integrate_block`, the state
#: (y, theta, y', theta', Delta, y'', theta''; 7 rows), the last window's statistics
#: (``STAT_NAMES``; 5 rows) and the failing substep (-1: none) of each slot: row r of
#: slot j is ``wk[r * BK + j]``.  For callers that post-process a block while it is in
#: cache.
WK_STATE = 0
WK_STATS = 7
WK_FAIL = _FAIL
_COEF0 = 13
_MAP0 = _COEF0 + N_COEF + 2
#: Then the state (7 rows) at the start of the current window.
_XS0 = _MAP0 + N_MAP
_WK_LEN = (_XS0 + 7) * BK
#: Length of the work array of one block (:func:`integrate_block`).
BLOCK_WORK_LEN = _WK_LEN


@nb.njit(inline="always", **_JIT)
def _put_column(wk, j, i, r1, r2, S11, S12, S21, S22, inv0):  # type: ignore[no-untyped-def]
    """Column i of the in-gap map P0 = S0^-1 R."""
    wk[(_MAP0 + i) * BK + j] = (S22 * r1 - S12 * r2) * inv0
    wk[(_MAP0 + 7 + i) * BK + j] = (S11 * r2 - S21 * r1) * inv0


@nb.njit(inline="always", **_JIT)
def _maps_into(c, V, csh, h, wk, j):  # type: ignore[no-untyped-def]
    """Write the linear step maps for coefficients c (speed V, damper csh) into slot j of wk.

    Map row r of slot j is ``wk[(_MAP0 + r) * BK + j]``: rows 0-13 the in-gap map P0
    (a1 = P0 s, s = (y, theta, y', theta', Delta, y'', theta'')), rows 14-18 the
    outer-region update (below: ct0, ctt, ctr, rho, fpp), 19 h V / 2, 20 L,
    21 theta_fp.

    Derivation: with the Newmark predictors (a1 = 0)
    ``yh = y + h y' + h^2/4 y''``, ``vyh = y' + h/2 y''`` (same for theta) and
    ``Delta1 = Dh + h^2/4 (y''1 + (L + h V/2) theta''1)`` with
    ``Dh = Delta + (yh - y) + L (thh - theta) + h V/2 (theta + thh)`` (trapezoid on eq. 5),
    eqs. (1)-(2) at t1 read ``S0 a1 = R s`` inside the gap (M_theta = 0).  Outside,
    M_theta = K_theta (theta1 - reg theta_fp) with theta1 = thh + h^2/4 theta''1 adds
    ``k e2 e2^T`` to S0 and ``-K_theta (thh - reg theta_fp) e2`` to the right side: a
    rank-1 change, so (Sherman-Morrison) ``aK = a0 - uK g`` with ``uK = (S0 + k e2 e2^T)^-1 e2``
    and ``g = k theta''0 + K_theta (thh - reg theta_fp)``, where a0 = P0 s is the in-gap
    solution.  Check: (S0 + k e2 e2^T)(a0 - uK g) = R s + k theta''0 e2 - g e2.
    """
    m, I, L, L_cg, K_S, C_S, K_th, C_th, K_D, C_D, fp = c  # noqa: E741
    mLcg = m * L_cg
    C_t = C_th + csh
    bb = 0.25 * h * h
    gg = 0.5 * h
    hV2 = 0.5 * h * V
    # F_N1 = FNh + fa_y y''1 + fa_t theta''1   (eq. 4 with eq. 5 at t1)
    fa_y = K_D * bb + C_D * gg
    fa_t = K_D * bb * (L + hV2) + C_D * (V * bb + L * gg)
    S11 = m + C_S * gg + K_S * bb + fa_y
    S12 = mLcg + fa_t
    S21 = mLcg + L * fa_y
    S22 = I + C_t * gg + L * fa_t
    k = K_th * bb
    inv0 = 1.0 / (S11 * S22 - S12 * S21)
    invK = 1.0 / (S11 * (S22 + k) - S12 * S21)
    # r = R s for eqs. (1)-(2) at the predictor; column i of R is the response to s_i.
    # FN_i: coefficient of s_i in FNh = K_Delta Dh + C_Delta (V thh + vyh + L vth) (eqs. 4-5)
    FN1 = K_D * 2.0 * hV2 + C_D * V
    FN2 = K_D * h + C_D
    FN3 = K_D * (L * h + hV2 * h) + C_D * (V * h + L)
    FN5 = K_D * bb + C_D * gg
    FN6 = K_D * (L * bb + hV2 * bb) + C_D * (V * bb + L * gg)
    # eq. (1): r1 = -(C_S vyh + K_S yh + FNh); eq. (2): r2 = -(C_t vth + L FNh)
    _put_column(wk, j, 0, -K_S, 0.0, S11, S12, S21, S22, inv0)
    _put_column(wk, j, 1, -FN1, -L * FN1, S11, S12, S21, S22, inv0)
    _put_column(wk, j, 2, -(C_S + K_S * h + FN2), -L * FN2, S11, S12, S21, S22, inv0)
    _put_column(wk, j, 3, -FN3, -(C_t + L * FN3), S11, S12, S21, S22, inv0)
    _put_column(wk, j, 4, -K_D, -L * K_D, S11, S12, S21, S22, inv0)
    _put_column(wk, j, 5, -(C_S * gg + K_S * bb + FN5), -L * FN5, S11, S12, S21, S22, inv0)
    _put_column(wk, j, 6, -FN6, -(C_t * gg + L * FN6), S11, S12, S21, S22, inv0)
    # outside the gap: a1 = a0 - uK g, uK = (S0 + k e2 e2^T)^-1 e2, g = k theta''0 + K_theta (thh - reg fp);
    # stored expanded so that theta''1 = ct0 theta''0 + ctt thh + ctr reg (one FMA after a0)
    ut = S11 * invK  # (uK = (uy, ut), uy = -S12 invK)
    ctr = ut * K_th * fp
    wk[(_MAP0 + 14) * BK + j] = 1.0 - ut * k  # ct0
    wk[(_MAP0 + 15) * BK + j] = -ut * K_th  # ctt
    wk[(_MAP0 + 16) * BK + j] = ctr
    # y''1 - y''0 = (uy / ut) (theta''1 - theta''0) in every region (both are -uK g; zero in the gap)
    wk[(_MAP0 + 17) * BK + j] = -S12 / S11  # rho = uy / ut
    # the region tests theta1 = thh + bb (atK +- ctr) >< +-fp, as thh + bb atK >< +-(fp - bb ctr)
    wk[(_MAP0 + 18) * BK + j] = fp - bb * ctr  # fpp
    wk[(_MAP0 + 19) * BK + j] = hV2
    wk[(_MAP0 + 20) * BK + j] = L
    wk[(_MAP0 + 21) * BK + j] = fp


@nb.njit(inline="always", **_JIT)
def _accel_map(wk, j, y, th, vy, vt, D, ay, at):  # type: ignore[no-untyped-def]
    """The in-gap map P0 of slot j applied to s: (y''1, theta''1)."""
    o = _MAP0 * BK + j
    a1 = ((wk[o] * y + wk[o + BK] * th) + (wk[o + 2 * BK] * vy + wk[o + 3 * BK] * vt)) + (
        (wk[o + 4 * BK] * D + wk[o + 5 * BK] * ay) + wk[o + 6 * BK] * at)
    o += 7 * BK
    a2 = ((wk[o] * y + wk[o + BK] * th) + (wk[o + 2 * BK] * vy + wk[o + 3 * BK] * vt)) + (
        (wk[o + 4 * BK] * D + wk[o + 5 * BK] * ay) + wk[o + 6 * BK] * at)
    return a1, a2


@nb.njit(inline="always", **_JIT)
def _substep(y, th, vy, vt, D, ay, at, wk, j, h, bb, gg, branchless):  # type: ignore[no-untyped-def]
    """One Newmark-beta substep of one element (maps in slot j of wk); returns the new
    (y, theta, y', theta', Delta, y'', theta'').

    The end-of-step equilibrium is solved exactly in the consistent free-play region.
    The step equation is monotone and continuous in theta1, so exactly one region's
    linear solution lands in its own region.  The in-gap solution a0 is one 2x7 map; an
    outer region's solution is a0 - uK g (rank-1 update, see :func:`_maps_into`).
    ``branchless=False`` (latency-bound single runs) starts from the region of the
    predictor and moves to the region the solution lands in (monotone: at most three
    tries, one almost always); ``branchless=True`` (blocks of independent elements)
    forms both outer candidates and selects the consistent one.  Same result.
    """
    o = (_MAP0 + 14) * BK + j
    ct0 = wk[o]
    ctt = wk[o + BK]
    ctr = wk[o + 2 * BK]
    rho = wk[o + 3 * BK]
    fpp = wk[o + 4 * BK]
    hV2 = wk[o + 5 * BK]
    L = wk[o + 6 * BK]
    fp = wk[o + 7 * BK]
    thh = th + h * vt + bb * at  # Newmark predictor of theta1
    ay0, at0 = _accel_map(wk, j, y, th, vy, vt, D, ay, at)
    atK = ct0 * at0 + ctt * thh  # outer-region theta''1 without the +-theta_fp term
    if branchless:
        t0 = thh + bb * atK
        plus = t0 > fpp  # theta1 > theta_fp is consistent
        minus = t0 < -fpp  # theta1 < -theta_fp is consistent
        at1 = (atK + ctr) if plus else ((atK - ctr) if minus else at0)
        ay1 = ay0 + rho * (at1 - at0)  # (= ay0 exactly in the gap)
    else:
        r = 1 if thh > fp else (-1 if thh < -fp else 0)
        at1 = at0
        for _it in range(3):
            at1 = at0 if r == 0 else atK + r * ctr
            t1 = thh + bb * at1
            new_r = 1 if t1 > fp else (-1 if t1 < -fp else 0)
            if new_r == r:
                break
            r = new_r
        # the same update, associated so that it does not wait for theta''1 (this
        # driver is latency-bound)
        ay1 = ay0 if r == 0 else ay0 + rho * ((atK - at0) + r * ctr)
    y1 = y + h * vy + bb * (ay + ay1)
    th1 = thh + bb * at1
    vy1 = vy + gg * (ay + ay1)
    vt1 = vt + gg * (at + at1)
    # trapezoidal rule on eq. (5), exact with the Newmark velocity update (written with the
    # increments, which keeps the round-off relative to the change, not to y and theta)
    D1 = D + (y1 - y) + L * (th1 - th) + hV2 * (th + th1)
    return y1, th1, vy1, vt1, D1, ay1, at1


@nb.njit(inline="always", **_JIT)
def _ok(y, th, theta_limit, y_limit):  # type: ignore[no-untyped-def]
    """The new state is inside the bounds (comparisons with NaN are False).

    This also guarantees that the whole new state is finite, given a finite old state:
    y1 and theta1 carry y''1 and theta''1 (Newmark: x1 = x0 + h x0' + h^2/4 (a0 + a1)), so a
    non-finite acceleration, velocity update or tire deflection (which enters theta''1
    through the step map) makes y1 or theta1 non-finite in the same substep, and
    Delta1 = Delta0 + (y1 - y0) + L (theta1 - theta0) + h V (theta0 + theta1) / 2 is finite
    when they are.
    """
    return (abs(th) <= theta_limit) & (abs(y) <= y_limit)


@nb.njit(inline="always", **_JIT)
def _maxima(s_y, s_t, s_D, s_a, y, th, D, hub):  # type: ignore[no-untyped-def]
    """Window maxima of |y|, |theta|, |Delta|, |hub acceleration| with an accepted substep end."""
    return max(s_y, abs(y)), max(s_t, abs(th)), max(s_D, abs(D)), max(s_a, abs(hub))


@nb.njit(**_JIT)
def _integrate_element(
    b, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
    theta_limit, y_limit, wk,
):  # type: ignore[no-untyped-def]
    """Element-major driver: all windows of element b (latency-bound, records samples).

    ``wk`` is a work array of ``_WK_LEN`` floats (only slot 0 of the map rows is used; it
    is written before it is read), passed in so a caller stepping often allocates nothing.
    """
    L = coef[b, 2]
    bb = 0.25 * h * h  # Newmark beta h^2
    gg = 0.5 * h  # Newmark gamma h
    n_win = V.shape[1]
    n_rec = rec.shape[1]
    c = _coefs(coef, b)
    y = x[b, 0]
    th = x[b, 1]
    vy = x[b, 2]
    vt = x[b, 3]
    D = x[b, 4]
    ay = 0.0
    at = 0.0
    fail_step[b] = -1
    k = 0  # substeps completed in this call
    for w in range(n_win):
        # Accelerations re-derived from equilibrium with this window's V and C_Sh.
        ay, at = _equilibrium(c, V[b, w], csh[b, w], y, th, vy, vt, D)
        _maps_into(c, V[b, w], csh[b, w], h, wk, 0)
        s_y = 0.0
        s_t = 0.0
        s_D = 0.0
        s_a = 0.0
        s_int = 0.0
        for _ in range(n_sub):
            y1, th1, vy1, vt1, D1, ay1, at1 = _substep(y, th, vy, vt, D, ay, at, wk, 0, h, bb, gg, False)
            if not _ok(y1, th1, theta_limit, y_limit):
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
            s_y, s_t, s_D, s_a = _maxima(s_y, s_t, s_D, s_a, y, th, D, hub)
            if k >= rec_start and n_rec > 0:
                jr = k - rec_start
                if jr % rec_every == 0:
                    jr //= rec_every
                    if jr < n_rec:
                        rec[b, jr, 0] = y
                        rec[b, jr, 1] = th
                        rec[b, jr, 2] = vy
                        rec[b, jr, 3] = vt
                        rec[b, jr, 4] = D
                        rec[b, jr, 5] = hub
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


#: Work rows carried per slot through the block driver's substep loop: the state (7) and
#: the window statistics (5).
_N_LANE = 7 + N_STATS


@nb.njit(inline="always", **_JIT)
def _lane_load(wk, j):  # type: ignore[no-untyped-def]
    """Slot j's state (rows 0-6) and window statistics (rows 7-11)."""
    return (wk[j], wk[BK + j], wk[2 * BK + j], wk[3 * BK + j], wk[4 * BK + j], wk[5 * BK + j], wk[6 * BK + j],
            wk[7 * BK + j], wk[8 * BK + j], wk[9 * BK + j], wk[10 * BK + j], wk[11 * BK + j])


@nb.njit(inline="always", **_JIT)
def _lane_store(wk, j, ln):  # type: ignore[no-untyped-def]
    for r in range(_N_LANE):
        wk[r * BK + j] = ln[r]


@nb.njit(inline="always", **_JIT)
def _lane_substep(ln, wk, j, h, bb, gg):  # type: ignore[no-untyped-def]
    """One branch-free substep of slot j and its window statistics (see :func:`_lane_load`).

    Row 11 accumulates the sum of theta'^2 over the substep ends; the window's
    trapezoidal integral follows from it and the end points after the window.

    No bounds check here: a slot that leaves the bounds keeps integrating (its lanes are
    independent of the others).  :func:`_window_failed` finds it after the window from
    the maxima of |y| and |theta| and the end state, and :func:`_replay_window` then
    recomputes that window up to its first failing substep.
    """
    y, th, vy, vt, D, ay, at, s_y, s_t, s_D, s_a, s_i = ln
    y1, th1, vy1, vt1, D1, ay1, at1 = _substep(y, th, vy, vt, D, ay, at, wk, j, h, bb, gg, True)
    m_y = abs(y1)
    m_t = abs(th1)
    m_D = abs(D1)
    m_a = abs(ay1 + wk[(_MAP0 + 20) * BK + j] * at1)  # hub: y'' + L theta''
    return (y1, th1, vy1, vt1, D1, ay1, at1,
            m_y if m_y > s_y else s_y,
            m_t if m_t > s_t else s_t,
            m_D if m_D > s_D else s_D,
            m_a if m_a > s_a else s_a,
            s_i + vt1 * vt1)  # sum of theta'^2 at the substep ends (see _integrate_block)


@nb.njit(inline="always", **_JIT)
def _window_failed(wk, j, theta_limit, y_limit):  # type: ignore[no-untyped-def]
    """Slot j left the bounds, or its state became non-finite, somewhere in the window.

    Exact, not a heuristic: a substep end beyond a bound raises the window maximum of
    |y| or |theta| (rows 7, 8) past it; and a non-finite value never becomes finite
    again (y1 and theta1 contain y and theta, and a non-finite value anywhere in the state
    reaches y1 or theta1 in the same substep, see :func:`_ok`), so it shows in the end
    state, even where the maxima skip NaN.
    """
    return not ((wk[8 * BK + j] <= theta_limit) & (wk[7 * BK + j] <= y_limit)
                & _ok(wk[j], wk[BK + j], theta_limit, y_limit))


@nb.njit(**_JIT)
def _replay_window(wk, j, k0, n_sub, h, bb, gg, theta_limit, y_limit):  # type: ignore[no-untyped-def]
    """Recompute slot j's window from its saved start state, substep by substep, stopping
    at the first failing substep: the last good state, the statistics up to it and the
    failing substep index (exactly what the element-major driver does)."""
    for r in range(7):
        wk[r * BK + j] = wk[(_XS0 + r) * BK + j]
    y, th, vy, vt, D, ay, at = (wk[j], wk[BK + j], wk[2 * BK + j], wk[3 * BK + j], wk[4 * BK + j],
                                wk[5 * BK + j], wk[6 * BK + j])
    L = wk[(_MAP0 + 20) * BK + j]
    s_y = 0.0
    s_t = 0.0
    s_D = 0.0
    s_a = 0.0
    s_i = 0.0
    fail_k = -1.0  # (the vector loop's verdict is re-derived: they agree but for round-off)
    for k in range(n_sub):
        y1, th1, vy1, vt1, D1, ay1, at1 = _substep(y, th, vy, vt, D, ay, at, wk, j, h, bb, gg, True)
        if not _ok(y1, th1, theta_limit, y_limit):
            fail_k = float(k0 + k)
            break
        s_i += gg * (vt * vt + vt1 * vt1)
        y, th, vy, vt, D, ay, at = y1, th1, vy1, vt1, D1, ay1, at1
        s_y, s_t, s_D, s_a = _maxima(s_y, s_t, s_D, s_a, y, th, D, ay + L * at)
    for r, v in enumerate((y, th, vy, vt, D, ay, at, s_y, s_t, s_D, s_a, s_i)):
        wk[r * BK + j] = v
    wk[_FAIL * BK + j] = fail_k


@nb.njit(**_JIT)
def _integrate_block(lo, hi, x, coef, V, csh, h, n_sub, stats, acc_out, fail_step, theta_limit, y_limit,
                     wk):  # type: ignore[no-untyped-def]
    """Block-major driver: elements lo..hi-1 (at most BK) advanced together, substep by substep.

    ``wk`` is a work array of ``BLOCK_WORK_LEN`` floats, private to this call (its contents
    on entry do not matter: every row is written before it is read), best 64-byte aligned
    (:func:`block_work`); callers running blocks in threads give each block its own.

    The inner loop runs over a fixed BK slots (unused slots are dead: they repeat element
    lo and are never written out) of one work array with compile-time row stride, and is
    branch-free, so LLVM vectorises it over elements: throughput-bound instead of
    latency-bound.  It records no samples.  The substep arithmetic is :func:`_substep`'s,
    so the result equals the element-major driver's to round-off (~1e-15 relative: the
    compiler may contract multiply-adds differently in the vectorised loop), with
    failures at the same substep.  Failures are rare (the episode or run ends), so the
    vector loop carries no per-substep bounds check: after each window,
    :func:`_window_failed` finds the slots that failed in it, and their window is
    replayed serially (:func:`_replay_window`), which stops at the first failing substep;
    slots dead before the window are reset to their frozen state.  Work rows: 0-6 state
    (y, theta, y', theta', Delta, y'', theta''), 7-11 window statistics, 12 failing
    substep (-1: alive; dead slots 0), 13-23 coefficients, 24 V, 25 C_Sh, then the maps,
    then the state at the window start.
    """
    _prefer_wide_vectors()
    n = hi - lo
    bb = 0.25 * h * h
    gg = 0.5 * h
    full = n == BK
    # Copies in and out run row by row over the slots (contiguous work rows, vectorised);
    # a partial block fills its dead slots with element lo.  Element indices are cast to
    # unsigned: numba wraps negative signed indices around, and as lo is unknown to the
    # compiler that select would turn every access into a gather or scatter.
    for c in range(5):
        if full:
            for j in range(BK):
                wk[c * BK + j] = x[np.uint64(lo + j), c]
        else:
            for j in range(BK):
                wk[c * BK + j] = x[np.uint64(lo + j if j < n else lo), c]
    for c in range(N_COEF):
        if full:
            for j in range(BK):
                wk[(_COEF0 + c) * BK + j] = coef[np.uint64(lo + j), c]
        else:
            for j in range(BK):
                wk[(_COEF0 + c) * BK + j] = coef[np.uint64(lo + j if j < n else lo), c]
    for j in range(BK):
        wk[_FAIL * BK + j] = -1.0 if j < n else 0.0  # (dead slots count as failed)
    n_win = V.shape[1]
    for w in range(n_win):
        for j in range(BK):
            b = np.uint64(lo + j if j < n else lo)
            wk[(_COEF0 + N_COEF) * BK + j] = V[b, w]
            wk[(_COEF0 + N_COEF + 1) * BK + j] = csh[b, w]
        # per-window set-up of all slots: equilibrium accelerations and step maps
        # (branch-free, constant trip count: vectorised over the slots)
        for j in range(BK):
            o = _COEF0 * BK + j
            cj = (wk[o], wk[o + BK], wk[o + 2 * BK], wk[o + 3 * BK], wk[o + 4 * BK], wk[o + 5 * BK],
                  wk[o + 6 * BK], wk[o + 7 * BK], wk[o + 8 * BK], wk[o + 9 * BK], wk[o + 10 * BK])
            Vj = wk[o + 11 * BK]
            cs = wk[o + 12 * BK]
            ay, at = _equilibrium(cj, Vj, cs, wk[j], wk[BK + j], wk[2 * BK + j], wk[3 * BK + j], wk[4 * BK + j])
            alive = wk[_FAIL * BK + j] < 0.0  # a failed element keeps its last good accelerations
            wk[5 * BK + j] = ay if alive else wk[5 * BK + j]
            wk[6 * BK + j] = at if alive else wk[6 * BK + j]
            _maps_into(cj, Vj, cs, h, wk, j)
        # window-start state (for the replay / restore) and zeroed statistics; flat loops,
        # as LLVM fully unrolls a 64-trip copy into scalar moves
        for i in range(7 * BK):
            wk[_XS0 * BK + i] = wk[i]
        for i in range(7 * BK, 12 * BK):
            wk[i] = 0.0
        # One substep per pass over the slots.  (Two per pass, which keeps a slot in
        # registers between them, measured 12-25 % slower: the longer dependency chain per
        # iteration and the register pressure cost more than the halved memory traffic.)
        for _k in range(n_sub):
            for j in range(BK):
                _lane_store(wk, j, _lane_substep(_lane_load(wk, j), wk, j, h, bb, gg))
        # trapezoid: int theta'^2 dt = h/2 (v0^2 + 2 (v1^2 + ... + v(n-1)^2) + vn^2)
        #                          = h/2 (2 sum_1..n vk^2 + v0^2 - vn^2)   (vk = theta' at substep k)
        for j in range(BK):
            v0 = wk[(_XS0 + 3) * BK + j]
            vn = wk[3 * BK + j]
            wk[11 * BK + j] = gg * ((2.0 * wk[11 * BK + j] + v0 * v0) - vn * vn)
        k0 = w * n_sub
        for j in range(BK):
            if wk[_FAIL * BK + j] >= 0.0:  # dead before this window: back to its frozen state
                for r in range(7):
                    wk[r * BK + j] = wk[(_XS0 + r) * BK + j]
                for r in range(7, 12):
                    wk[r * BK + j] = 0.0
            elif _window_failed(wk, j, theta_limit, y_limit):  # failed in this window: replay it
                _replay_window(wk, j, k0, n_sub, h, bb, gg, theta_limit, y_limit)
        for c in range(N_STATS):
            for j in range(n):
                stats[np.uint64(lo + j), w, c] = wk[(7 + c) * BK + j]
    for c in range(5):
        for j in range(n):
            x[np.uint64(lo + j), c] = wk[c * BK + j]
    for j in range(n):
        b = np.uint64(lo + j)
        acc_out[b, 0] = wk[5 * BK + j]
        acc_out[b, 1] = wk[6 * BK + j]
        fail_step[b] = int(wk[_FAIL * BK + j])


#: The block driver for kernels that compose it with their own per-block work (the
#: environment fuses its pre- and post-step into the same threaded loop).
integrate_block = _integrate_block


@nb.njit(parallel=True, **_JIT)
def _run_blocks(x, coef, V, csh, h, n_sub, stats, acc_out, fail_step, theta_limit, y_limit, wk):  # type: ignore[no-untyped-def]
    """Blocks of BK elements in threads; wk is (n_blocks, BLOCK_WORK_LEN)."""
    B = x.shape[0]
    nblk = (B + BK - 1) // BK
    for ib in nb.prange(nblk):
        _prefer_wide_vectors()  # (the loop body is compiled as its own function)
        lo = ib * BK
        hi = min(B, lo + BK)
        _integrate_block(lo, hi, x, coef, V, csh, h, n_sub, stats, acc_out, fail_step, theta_limit, y_limit,
                         wk[ib])


@nb.njit(**_JIT)
def _run_serial(x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
                theta_limit, y_limit, wk):  # type: ignore[no-untyped-def]
    for b in range(x.shape[0]):
        _integrate_element(b, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats,
                           acc_out, fail_step, theta_limit, y_limit, wk)


@nb.njit(parallel=True, **_JIT)
def _run_parallel(x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
                  theta_limit, y_limit, wk):  # type: ignore[no-untyped-def]
    for b in nb.prange(x.shape[0]):
        wk_b = np.empty_like(wk)  # one per element: the iterations run on different threads
        _integrate_element(b, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats,
                           acc_out, fail_step, theta_limit, y_limit, wk_b)


@nb.njit(**_JIT)
def _equilibrium_batch(x, coef, V, csh, out):  # type: ignore[no-untyped-def]
    for b in range(x.shape[0]):
        out[b, 0], out[b, 1] = _equilibrium(_coefs(coef, b), V[b], csh[b], x[b, 0], x[b, 1], x[b, 2], x[b, 3],
                                            x[b, 4])


#: Batch size from which the multi-threaded drivers are used.
PARALLEL_MIN_BATCH = 64
#: Batch size from which the block-major driver is used when nothing is recorded.
BLOCK_MIN_BATCH = 128


def _check_limits(theta_limit: float, y_limit: float) -> tuple[float, float]:
    """The state bounds as floats; a clear error unless each is a finite number > 0.

    (Finite bounds are also what makes a bounds check catch every non-finite state, see
    :func:`_ok`.)"""
    out = []
    for name, v, unit in (("theta_limit", theta_limit, "rad"), ("y_limit", y_limit, "m")):
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} = {v!r} must be a finite number > 0 [{unit}]") from None
        if not (np.isfinite(f) and f > 0.0):
            raise ValueError(f"{name} = {v!r} must be a finite number > 0 [{unit}]")
        out.append(f)
    return out[0], out[1]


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
        Bounds [rad], [m] beyond which an element is stopped as failed; finite and > 0
        (ValueError otherwise).
    parallel : bool, optional
        Force the threaded (``True``) or serial driver; default by batch size.

    Returns
    -------
    stats, acc_out, fail_step : ndarray
    """
    theta_limit, y_limit = _check_limits(theta_limit, y_limit)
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
    threaded = parallel if parallel is not None else B >= PARALLEL_MIN_BATCH
    if rec.shape[1] == 0 and B >= BLOCK_MIN_BATCH and parallel is not False:
        # many elements, nothing to record: the block-major (vectorised, threaded) driver
        _run_blocks(x, coef, V, c_sh, float(h), int(n_sub), stats, acc_out, fail_step,
                    float(theta_limit), float(y_limit), block_work(B))
    else:
        run = _run_parallel if threaded else _run_serial
        run(x, coef, V, c_sh, float(h), int(n_sub), int(rec_start), int(rec_every), rec, stats, acc_out,
            fail_step, float(theta_limit), float(y_limit), np.empty(_WK_LEN))
    return stats, acc_out, fail_step


_EMPTY_REC = np.empty((1, 0, N_REC))


def block_work(B: int, extra: int = 0) -> NDArray[np.float64]:
    """Work arrays (n_blocks, BLOCK_WORK_LEN + extra') for the block driver over B elements.

    ``extra`` floats per block (rounded up to a multiple of 8) are for a caller's own
    per-block scratch, after the driver's.  Every block's row starts 64-byte aligned: the
    driver's 512-bit loads and stores would otherwise each straddle two cache lines
    (about 10 % slower, measured).
    """
    if B < 1 or extra < 0:
        raise ValueError(f"block_work: B = {B} must be >= 1 and extra = {extra} >= 0")
    nblk = (B + BK - 1) // BK
    row = _WK_LEN + -(-extra // 8) * 8
    raw = np.empty(nblk * row + 8)
    off = (-raw.ctypes.data % 64) // 8
    return raw[off: off + nblk * row].reshape(nblk, row)


def entry_point(kernel: Any, args: tuple[Any, ...]) -> Any:
    """The compiled entry point of a numba dispatcher for the types of ``args``.

    Calling it skips the dispatcher's per-call type resolution; the caller must always
    pass arguments of exactly these types.  Falls back to the dispatcher itself.
    """
    try:
        sig = tuple(nb.typeof(a) for a in args)
        kernel.compile(sig)
        return kernel.overloads[sig].entry_point
    except Exception:  # pragma: no cover - numba internals changed: use the dispatcher
        return kernel


def bind_windows(
    x: NDArray[np.float64],
    coef: NDArray[np.float64],
    V: NDArray[np.float64],
    c_sh: NDArray[np.float64],
    h: float,
    n_sub: int,
    *,
    stats: NDArray[np.float64],
    acc_out: NDArray[np.float64],
    fail_step: NDArray[np.int64],
    theta_limit: float = 0.5,
    y_limit: float = 1.0,
) -> Any:
    """A zero-argument callable equivalent to ``run_windows(x, coef, V, c_sh, h, n_sub, stats=...,
    acc_out=..., fail_step=..., theta_limit=..., y_limit=...)`` on these very arrays.

    For a loop that calls the kernel many times on the same buffers (an environment's
    step): the driver is chosen once and the compiled entry point is bound to the
    arguments, removing the per-call argument handling (about 1 us, as much as 32
    substeps of one element).  The arrays are used in place: update their contents
    (e.g. ``c_sh[:] = ...``), never rebind them.  Recording is not supported.
    """
    for name, a, dt in (("x", x, np.float64), ("coef", coef, np.float64), ("V", V, np.float64),
                        ("c_sh", c_sh, np.float64), ("stats", stats, np.float64),
                        ("acc_out", acc_out, np.float64), ("fail_step", fail_step, np.int64)):
        if a.dtype != dt or not a.flags.c_contiguous:
            raise ValueError(f"bind_windows: {name} must be a C-contiguous {np.dtype(dt).name} array")
    B = x.shape[0]
    tl, yl = _check_limits(theta_limit, y_limit)
    h, n_sub = float(h), int(n_sub)
    args: tuple[Any, ...]
    if B >= BLOCK_MIN_BATCH:
        args = (x, coef, V, c_sh, h, n_sub, stats, acc_out, fail_step, tl, yl, block_work(B))
        fn = entry_point(_run_blocks, args)
    else:
        drv = _run_parallel if B >= PARALLEL_MIN_BATCH else _run_serial
        # the work array is allocated once here and reused by every call
        args = (x, coef, V, c_sh, h, n_sub, 1, 1, _EMPTY_REC, stats, acc_out, fail_step, tl, yl,
                np.empty(_WK_LEN))
        fn = entry_point(drv, args)

    def step() -> None:
        fn(*args)

    return step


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
