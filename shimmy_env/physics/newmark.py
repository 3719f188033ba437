"""The Newmark-beta step of the free-play NLG model: step maps and one substep.

The equations are the paper's (:mod:`.model`; how they are read:
docs/physics.md, section "Reading of the paper: the equations")::

    m y'' + m L_cg theta'' + C_S y' + K_S y + F_N = 0                              (1)
    I theta'' + m L_cg y'' + (C_theta + C_Sh) theta' + M_theta(theta) + F_N L = 0  (2)
    M_theta = K_theta dz(theta)   (dead zone of half width theta_fp)             (3)
    F_N = K_Delta Delta + C_Delta Delta'                                         (4)
    Delta' = V theta + y' + L theta'                                             (5)

Scheme (docs/physics.md, section "The numerical scheme")
--------------------------------------------------------
* q = [y, theta] by Newmark-beta with beta = 1/4, gamma = 1/2 (average acceleration, no
  numerical damping)::

      q1 = q0 + h v0 + h^2/4 (a0 + a1),     v1 = v0 + h/2 (a0 + a1)

* Delta (first order, massless) by the trapezoidal rule on eq. (5); with the Newmark
  velocity update this is exactly
  ``Delta1 = Delta0 + (y1 - y0) + L (theta1 - theta0) + h V (theta0 + theta1) / 2``,
  linear in q1.
* Total equilibrium at the end of every step: eqs. (1)-(2) hold at t1, with F_N1 from
  eqs. (4)-(5) at t1 and the free-play moment M_theta(theta1) of eq. (3).  The system is
  linear inside each free-play region (theta < -theta_fp, |theta| <= theta_fp,
  theta > theta_fp), so each region's step is an exact linear solve: the in-gap solution
  is a fixed 2x7 map of the start-of-step vector, and the outer regions' solutions are
  rank-1 (Sherman-Morrison) updates of it, because K_theta changes one entry of the step
  matrix (derivation in :func:`_maps_into`).  The step equation is a monotone,
  continuous, piecewise-linear function of theta1, so exactly one region's solution lands
  in its own region; it is selected exactly (no O(h) error at gap crossings, no
  iteration tolerance).
* Forward speed V and damper C_Sh are held constant over a *window* of substeps, so the
  maps are computed once per window (:func:`_maps_into`), and every driver re-derives the
  accelerations from equilibrium at each window start (eqs. 1-2, :func:`_equilibrium`):
  a change of damper coefficient changes the damper moment, and so the acceleration,
  instantly.

Storage of the maps
-------------------
The maps of one element are ``N_MAP`` floats stored ``BK`` apart (``wk[mo + r * BK]``,
row r): the block driver (:mod:`.drivers`) keeps the maps of BK elements in adjacent
columns of one work array so that its substep loop vectorises over elements.  Rows: 0-13
the in-gap map P0 (rows 0-6 give y''1, rows 7-13 theta''1, from
s = (y, theta, y', theta', Delta, y'', theta'')), then ``_M_CT0`` ... ``_M_L`` (see
:func:`_maps_into`).
"""

from __future__ import annotations

import numba as nb

from .jit import JIT
from .layout import COEF_NAMES
from .model import _hub

__all__ = ["hub_accel", "BK", "N_MAP"]

#: Row stride of the work arrays: a kernel's slots (elements) j = 0..BK-1 sit in adjacent
#: columns of each row.  A compile-time stride lets LLVM prove the rows disjoint and
#: vectorise over slots.  Private to the physics.
BK = 64
#: Rows of one element's step maps.
N_MAP = 21
# Map rows after the in-gap map P0 (rows 0-13): the outer-region update (see _maps_into)
_M_CT0 = 14
_M_CTT = 15
_M_CTR = 16
_M_RHO = 17
_M_FPP = 18
_M_HV2 = 19  # h V / 2
_M_L = 20  # caster length L

#: Order in which :func:`_equilibrium` and :func:`_maps_into` unpack a coefficient tuple.
_COEF_ORDER = ("m", "I", "L", "L_cg", "K_S", "C_S", "K_theta", "C_theta", "K_Delta", "C_Delta", "theta_fp")
assert COEF_NAMES == _COEF_ORDER, "the kernels unpack the coefficients in COEF_NAMES order"

#: Hub (axle) lateral acceleration y'' + L theta'' [m/s^2] for numba kernels: the formula
#: of :func:`shimmy_env.physics.model.hub_acceleration`, compiled (inlined at each call).
hub_accel = nb.njit(inline="always", **JIT)(_hub)


@nb.njit(inline="always", **JIT)
def _coef_tuple(a, o, s):  # type: ignore[no-untyped-def]
    """The 11 packed coefficients ``a[o], a[o + s], ..., a[o + 10 s]`` as a tuple, in
    ``COEF_NAMES`` order: a coefficient row (``coef[b], 0, 1``) or a work-array slot."""
    return (a[o], a[o + s], a[o + 2 * s], a[o + 3 * s], a[o + 4 * s], a[o + 5 * s], a[o + 6 * s],
            a[o + 7 * s], a[o + 8 * s], a[o + 9 * s], a[o + 10 * s])


@nb.njit(inline="always", **JIT)
def _equilibrium(c, V, csh, y, th, vy, vt, D):  # type: ignore[no-untyped-def]
    """Accelerations (y'', theta'') [m/s^2, rad/s^2] from eqs. (1)-(2) at a given state.

    Solves ``M a = r`` (M the 2x2 mass matrix of eqs. 1-2) with the forces of the state
    (y [m], theta [rad], y' [m/s], theta' [rad/s], Delta [m]) at speed V [m/s] and damper
    csh [N m s/rad]; c = coefficient tuple (:func:`_coef_tuple`).
    """
    m, I, L, L_cg, K_S, C_S, K_th, C_th, K_D, C_D, fp = c  # noqa: E741
    mLcg = m * L_cg
    Mth = K_th * (th - min(max(th, -fp), fp))  # eq. (3): K_theta times the dead zone
    FN = K_D * D + C_D * (V * th + vy + L * vt)  # eqs. (4)-(5)
    r1 = -(C_S * vy + K_S * y + FN)
    r2 = -((C_th + csh) * vt + Mth + L * FN)
    det = m * I - mLcg * mLcg
    return (I * r1 - mLcg * r2) / det, (m * r2 - mLcg * r1) / det


@nb.njit(inline="always", **JIT)
def _put_column(wk, mo, i, r1, r2, S11, S12, S21, S22, inv0):  # type: ignore[no-untyped-def]
    """Column i of the in-gap map P0 = S0^-1 R (maps at wk[mo + r * BK])."""
    wk[mo + i * BK] = (S22 * r1 - S12 * r2) * inv0
    wk[mo + (7 + i) * BK] = (S11 * r2 - S21 * r1) * inv0


@nb.njit(inline="always", **JIT)
def _maps_into(c, V, csh, h, wk, mo):  # type: ignore[no-untyped-def]
    """Write the linear step maps for coefficients c (speed V [m/s], damper csh
    [N m s/rad], substep h [s]) into ``wk[mo + r * BK]``, r = 0..N_MAP-1.

    Rows 0-13 the in-gap map P0 (a1 = P0 s, s = (y, theta, y', theta', Delta, y'', theta'')),
    rows 14-18 the outer-region update (ct0, ctt, ctr, rho, fpp below), 19 h V / 2, 20 L.

    Derivation (eqs. 1-5 at the end of the step).  With the Newmark predictors (a1 = 0)
    ``yh = y + h y' + h^2/4 y''``, ``vyh = y' + h/2 y''`` (same for theta), the end-of-step
    values are ``y1 = yh + h^2/4 y''1``, ``y'1 = vyh + h/2 y''1``; the trapezoid on eq. (5)
    gives ``Delta1 = Dh + h^2/4 (y''1 + (L + h V/2) theta''1)`` with
    ``Dh = Delta + (yh - y) + L (thh - theta) + h V/2 (theta + thh)``, and eq. (4) with
    eq. (5) at t1 gives ``F_N1 = FNh + fa_y y''1 + fa_t theta''1``.  Substituted into
    eqs. (1)-(2) at t1 this is ``S0 a1 = R s`` inside the gap (M_theta = 0, eq. 3).
    Outside, eq. (3) is M_theta = K_theta (theta1 - reg theta_fp) (reg = +-1) with
    theta1 = thh + h^2/4 theta''1: it adds ``k e2 e2^T`` (k = K_theta h^2/4) to S0 and
    ``-K_theta (thh - reg theta_fp) e2`` to the right side, a rank-1 change, so
    (Sherman-Morrison) ``aK = a0 - uK g`` with ``uK = (S0 + k e2 e2^T)^-1 e2`` and
    ``g = k theta''0 + K_theta (thh - reg theta_fp)``, where a0 = P0 s is the in-gap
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
    _put_column(wk, mo, 0, -K_S, 0.0, S11, S12, S21, S22, inv0)
    _put_column(wk, mo, 1, -FN1, -L * FN1, S11, S12, S21, S22, inv0)
    _put_column(wk, mo, 2, -(C_S + K_S * h + FN2), -L * FN2, S11, S12, S21, S22, inv0)
    _put_column(wk, mo, 3, -FN3, -(C_t + L * FN3), S11, S12, S21, S22, inv0)
    _put_column(wk, mo, 4, -K_D, -L * K_D, S11, S12, S21, S22, inv0)
    _put_column(wk, mo, 5, -(C_S * gg + K_S * bb + FN5), -L * FN5, S11, S12, S21, S22, inv0)
    _put_column(wk, mo, 6, -FN6, -(C_t * gg + L * FN6), S11, S12, S21, S22, inv0)
    # outside the gap: a1 = a0 - uK g, uK = (S0 + k e2 e2^T)^-1 e2, g = k theta''0 + K_theta (thh - reg fp);
    # stored expanded so that theta''1 = ct0 theta''0 + ctt thh + ctr reg (one FMA after a0)
    ut = S11 * invK  # (uK = (uy, ut), uy = -S12 invK)
    ctr = ut * K_th * fp
    wk[mo + _M_CT0 * BK] = 1.0 - ut * k  # ct0
    wk[mo + _M_CTT * BK] = -ut * K_th  # ctt
    wk[mo + _M_CTR * BK] = ctr
    # y''1 - y''0 = (uy / ut) (theta''1 - theta''0) in every region (both are -uK g; zero in the gap)
    wk[mo + _M_RHO * BK] = -S12 / S11  # rho = uy / ut
    # the region tests theta1 = thh + bb (atK +- ctr) >< +-fp, as thh + bb atK >< +-(fp - bb ctr)
    wk[mo + _M_FPP * BK] = fp - bb * ctr  # fpp
    wk[mo + _M_HV2 * BK] = hV2
    wk[mo + _M_L * BK] = L


@nb.njit(inline="always", **JIT)
def _accel_map(wk, mo, y, th, vy, vt, D, ay, at):  # type: ignore[no-untyped-def]
    """The in-gap map P0 (at ``wk[mo + r * BK]``) applied to s: (y''1, theta''1)."""
    o = mo
    a1 = ((wk[o] * y + wk[o + BK] * th) + (wk[o + 2 * BK] * vy + wk[o + 3 * BK] * vt)) + (
        (wk[o + 4 * BK] * D + wk[o + 5 * BK] * ay) + wk[o + 6 * BK] * at)
    o += 7 * BK
    a2 = ((wk[o] * y + wk[o + BK] * th) + (wk[o + 2 * BK] * vy + wk[o + 3 * BK] * vt)) + (
        (wk[o + 4 * BK] * D + wk[o + 5 * BK] * ay) + wk[o + 6 * BK] * at)
    return a1, a2


@nb.njit(inline="always", **JIT)
def _substep(y, th, vy, vt, D, ay, at, wk, mo, h, bb, gg):  # type: ignore[no-untyped-def]
    """One Newmark-beta substep of one element (maps at ``wk[mo + r * BK]``).

    Parameters: the state y [m], theta [rad], y' [m/s], theta' [rad/s], Delta [m] and
    accelerations y'' [m/s^2], theta'' [rad/s^2] at the step start; the substep h [s],
    bb = h^2/4 (Newmark beta h^2) and gg = h/2 (gamma h).  Returns the new
    (y, theta, y', theta', Delta, y'', theta'').

    The end-of-step equilibrium (eqs. 1-2 at t1) is solved exactly in the consistent
    free-play region of eq. (3).  The step equation is monotone and continuous in theta1,
    so exactly one region's linear solution lands in its own region.  The in-gap
    solution a0 is one 2x7 map; an outer region's solution is a0 - uK g (rank-1 update,
    see :func:`_maps_into`).  Branch-free (it runs in the block driver's vector pass over
    independent elements): both outer candidates are formed and the consistent one is
    selected.
    """
    o = mo + _M_CT0 * BK
    ct0 = wk[o]
    ctt = wk[o + BK]
    ctr = wk[o + 2 * BK]
    rho = wk[o + 3 * BK]
    fpp = wk[o + 4 * BK]
    hV2 = wk[o + 5 * BK]
    L = wk[o + 6 * BK]
    thh = th + h * vt + bb * at  # Newmark predictor of theta1
    ay0, at0 = _accel_map(wk, mo, y, th, vy, vt, D, ay, at)
    atK = ct0 * at0 + ctt * thh  # outer-region theta''1 without the +-theta_fp term
    t0 = thh + bb * atK
    plus = t0 > fpp  # theta1 > theta_fp is consistent
    minus = t0 < -fpp  # theta1 < -theta_fp is consistent
    at1 = (atK + ctr) if plus else ((atK - ctr) if minus else at0)
    ay1 = ay0 + rho * (at1 - at0)  # (= ay0 exactly in the gap)
    y1 = y + h * vy + bb * (ay + ay1)
    th1 = thh + bb * at1
    vy1 = vy + gg * (ay + ay1)
    vt1 = vt + gg * (at + at1)
    # trapezoidal rule on eq. (5), exact with the Newmark velocity update (written with the
    # increments, which keeps the round-off relative to the change, not to y and theta)
    D1 = D + (y1 - y) + L * (th1 - th) + hV2 * (th + th1)
    return y1, th1, vy1, vt1, D1, ay1, at1


@nb.njit(inline="always", **JIT)
def _ok(y, th, theta_limit, y_limit):  # type: ignore[no-untyped-def]
    """The new state is inside the bounds |theta| <= theta_limit [rad], |y| <= y_limit [m]
    (comparisons with NaN are False).

    This also guarantees that the whole new state is finite, given a finite old state:
    y1 and theta1 carry y''1 and theta''1 (Newmark: x1 = x0 + h x0' + h^2/4 (a0 + a1)), so a
    non-finite acceleration, velocity update or tire deflection (which enters theta''1
    through the step map) makes y1 or theta1 non-finite in the same substep, and
    Delta1 = Delta0 + (y1 - y0) + L (theta1 - theta0) + h V (theta0 + theta1) / 2 is finite
    when they are.
    """
    return (abs(th) <= theta_limit) & (abs(y) <= y_limit)
