"""The numba kernels of ``NLGShimmy-v0`` around the physics: pre-step, post-step, observation.

A step of the batched core is three compiled calls, whatever the batch size B:
:func:`pre_step` (action -> damper command, actuator lag and rate limit, speed profile,
runway disturbances), the physics window (``shimmy_env.physics.bind_windows``), and
:func:`post_step` (reward, termination, info values, observation).  Every row and column
these kernels touch is named in :mod:`shimmy_env.envs.layout`.

Performance notes: the observation's asinh is a branch-free polynomial that vectorises
over the batch (staged: physical value / x0 of every log channel into a scratch buffer,
one asinh pass, then the scaling), and nothing is allocated per step except the
post-step's small scratch.

Random numbers: per-step noise (sensor noise, runway disturbances) comes from a
counter-based generator (splitmix64 of the episode's 53-bit key, the step index and a
channel), so it is identical in a single env and in any batch.

The numba cache is keyed by this file only; kernels compiled against another
:mod:`~shimmy_env.envs.layout` (or another physics ``hub_accel``) are detected at import
(:data:`BUILD_KEY`) and the cache is flushed so that they recompile.
"""

from __future__ import annotations

import hashlib
import inspect
import math
from collections import namedtuple
from typing import Any

import numba as nb
import numpy as np
from llvmlite import ir as llvm_ir
from numba import types as nbtypes
from numba.extending import intrinsic

from ..physics import G0, KMH_PER_MPS, hub_accel
from .layout import (
    ACC_THETA,
    ACC_Y,
    C_ALIM,
    C_ALPHA,
    C_AREF,
    C_ASINH,
    C_CAP,
    C_CMAX,
    C_CMIN,
    C_COST_ALIM,
    C_DEAD,
    C_ECAP,
    C_HOR,
    C_MAXDC,
    C_MODE,
    C_MRSAT,
    C_PDIST,
    C_PEN,
    C_SIG_TD,
    C_SIG_YD,
    C_T,
    C_TLIM,
    C_TRK_INVL,
    C_TRK_SIG,
    C_VOBS,
    C_VREF,
    C_W_ACC,
    C_W_EFF,
    C_W_EXC,
    C_W_OSC,
    C_X0,
    COEF_C_DELTA,
    COEF_I,
    COEF_L,
    COEF_LCG,
    COEF_M,
    E_CAPP,
    E_CCMD,
    E_CUR,
    E_KEY,
    E_L,
    E_PROF,
    E_STEP,
    E_THREF,
    E_TRK,
    E_V,
    F_TERM,
    F_TRUNC,
    LAYOUT_FINGERPRINT,
    MODE_STATE,
    N_LOG_MAX,
    NOISE_CH_DIST_EVENT,
    NOISE_CH_DIST_TD,
    NOISE_CH_DIST_YD,
    NOISE_CH_TRACK,
    NOISE_CH_TRACK0,
    O_ACC_G,
    O_C_CMD,
    O_C_SH,
    O_COST,
    O_COST_CONTACT,
    O_COST_HUB,
    O_FAILED,
    O_MOMENT,
    O_POWER,
    O_REW,
    O_SPEED,
    O_T_ACC,
    O_T_EFF,
    O_T_EXC,
    O_T_FAIL,
    O_T_OSC,
    O_TERM,
    O_TH_MAX,
    O_TH_REL,
    O_TIME,
    SENSOR_LOG_COL,
    SENSOR_LOG_NCH,
    SENSOR_LOG_NROW,
    SENSOR_LOG_QROW,
    SENSOR_LOG_SCALE,
    SENSOR_LOG_SRC,
    SENSOR_OBS_C,
    SENSOR_OBS_V,
    SRC_HUB,
    ST_HUB_ABSMAX,
    ST_THETA_ABSMAX,
    ST_THETA_DOT_SQ,
    STATE_LOG_COL,
    STATE_LOG_SCALE,
    STATE_LOG_SRC,
    STATE_OBS_C,
    STATE_OBS_V,
    W0,
    X_DELTA,
    X_THETA,
    X_THETA_DOT,
    X_Y_DOT,
)

__all__ = ["command_of_action", "action_of_command", "pre_step", "track_step", "post_step",
           "encode_obs", "NO_ROWS", "obs_work_len"]

_JIT: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}


# ---------------------------------------------------------------------------- action mapping
def command_of_action(a: Any, c_min: Any, c_max: Any) -> Any:
    """Damper command [N m s/rad] of action ``a`` in [-1, 1] (the affine map of the action
    space onto [c_min, c_max]); the one definition, compiled into :func:`pre_step`."""
    return c_min + 0.5 * (a + 1.0) * (c_max - c_min)


def action_of_command(c: Any, c_min: Any, c_max: Any) -> Any:
    """Action in [-1, 1] that commands damper coefficient ``c`` in [c_min, c_max]
    (the inverse of :func:`command_of_action`; numbers or arrays)."""
    return 2.0 * (c - c_min) / (c_max - c_min) - 1.0


def current_of_coefficient(c: Any, c_min: float, c_max: float, kappa: float) -> Any:
    """The coil current, in coefficient units c_min ... c_max, that gives the damper coefficient
    ``c`` [N m s/rad] on the ``mr_saturation`` curve of index ``kappa`` (the curve's inverse;
    ``c`` itself, clipped to the range, when kappa = 0; numbers or arrays).

    The curve (``EnvConfig.mr_saturation``): ``C = c_min + span (1 - exp(-kappa u)) / (1 - exp(-kappa))``
    with u = (i - c_min) / span, so ``u = -log(1 + x (exp(-kappa) - 1)) / kappa`` for
    x = (C - c_min) / span.
    """
    cc = np.clip(np.asarray(c, dtype=np.float64), c_min, c_max)
    if kappa == 0.0:
        return cc
    span = c_max - c_min
    x = (cc - c_min) / span
    return c_min + span * np.clip(-np.log1p(x * np.expm1(-kappa)) / kappa, 0.0, 1.0)


def action_of_coefficient(c: Any, c_min: float, c_max: float, kappa: float) -> Any:
    """Action in [-1, 1] that commands damper coefficient ``c`` [N m s/rad] (clipped to the
    range) through the whole actuator map: the ``mr_saturation`` curve's inverse (none when
    kappa = 0), then :func:`action_of_command` (numbers or arrays)."""
    return action_of_command(current_of_coefficient(c, c_min, c_max, kappa), c_min, c_max)


_command_of_action = nb.njit(inline="always", **_JIT)(command_of_action)


# ---------------------------------------------------------------------------- scalar helpers
@intrinsic
def _f2i(typingctx, x):  # type: ignore[no-untyped-def]
    """Bit pattern of a float64 as int64 (no conversion)."""
    if isinstance(x, nbtypes.Float) and x.bitwidth == 64:
        def codegen(context, builder, sig, args):  # type: ignore[no-untyped-def]
            return builder.bitcast(args[0], llvm_ir.IntType(64))
        return nbtypes.int64(nbtypes.float64), codegen
    return None


@intrinsic
def _i2f(typingctx, x):  # type: ignore[no-untyped-def]
    """float64 with the given int64 bit pattern."""
    if isinstance(x, nbtypes.Integer) and x.bitwidth == 64:
        def codegen(context, builder, sig, args):  # type: ignore[no-untyped-def]
            return builder.bitcast(args[0], llvm_ir.DoubleType())
        return nbtypes.float64(x), codegen
    return None


@nb.njit(inline="always", **_JIT)
def _asinh(v):  # type: ignore[no-untyped-def]
    """asinh(v), branch-free so that loops over it vectorise (libm's asinh does not).

    ``log(t + sqrt(t^2 + 1))`` with the logarithm from the exponent bits and an atanh
    series of the mantissa (|z| <= 0.172, 10 terms); ``t - t^3/6`` below 1e-4; |v| is
    capped at 1e100 (far beyond any observation's saturation).  Error < 1e-13 absolute
    and relative, far below the float32 resolution of the observation.
    """
    t = min(abs(v), 1e100)
    u = t + math.sqrt(t * t + 1.0)
    bits = _f2i(u)
    e = (bits >> 52) - 1023
    m = _i2f((bits & 0xFFFFFFFFFFFFF) | 0x3FF0000000000000)  # mantissa in [1, 2)
    big = m > 1.4142135623730951
    m = 0.5 * m if big else m
    e = e + 1 if big else e
    z = (m - 1.0) / (m + 1.0)
    z2 = z * z
    p = 1.0 / 19.0
    p = p * z2 + 1.0 / 17.0
    p = p * z2 + 1.0 / 15.0
    p = p * z2 + 1.0 / 13.0
    p = p * z2 + 1.0 / 11.0
    p = p * z2 + 1.0 / 9.0
    p = p * z2 + 1.0 / 7.0
    p = p * z2 + 1.0 / 5.0
    p = p * z2 + 1.0 / 3.0
    p = p * z2 + 1.0
    r = e * 0.6931471805599453 + 2.0 * z * p
    r = t * (1.0 - t * t * (1.0 / 6.0)) if t < 1e-4 else r
    return r if v >= 0.0 else -r


@nb.njit(inline="always", **_JIT)
def _hash_uniform(key, k, ch):  # type: ignore[no-untyped-def]
    """Uniform [0, 1) from (key, step k, channel ch): splitmix64 finaliser."""
    z = (np.uint64(key) + np.uint64(k) * np.uint64(0x9E3779B97F4A7C15)
         + np.uint64(ch) * np.uint64(0xD1B54A32D192ED03))
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@nb.njit(inline="always", **_JIT)
def _hash_normal(key, k, ch):  # type: ignore[no-untyped-def]
    """Standard normal from (key, k, ch) by Box-Muller on two hashed uniforms."""
    u1 = 1.0 - _hash_uniform(key, k, 2 * ch)  # (0, 1]
    u2 = _hash_uniform(key, k, 2 * ch + 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@nb.njit(inline="always", **_JIT)
def _obs_log(a, invA):  # type: ignore[no-untyped-def]
    """Observation of a log channel from a = asinh(value / x0): times invA = 1 / asinh(x_max / x0),
    clipped to [-1, 1] (NaN, unreachable for a finite state, to 0)."""
    s = min(max(a * invA, -1.0), 1.0)
    return s if s == s else 0.0


@nb.njit(inline="always", **_JIT)
def _log_source(x, acc, E, b, src):  # type: ignore[no-untyped-def]
    """Physical value of log-channel source ``src`` of env b (a state column, or SRC_HUB)."""
    if src == SRC_HUB:
        return hub_accel(acc[b, ACC_Y], acc[b, ACC_THETA], E[E_L, b])
    return x[b, src]


# ---------------------------------------------------------------------------- observation
def obs_work_len(n: int) -> int:
    """Scratch floats :func:`encode_obs` needs for n envs."""
    return N_LOG_MAX * max(n, 1)


@nb.njit(**_JIT)
def encode_obs(cfg, E, x, acc, obs, rows, lo, hi, work):  # type: ignore[no-untyped-def]
    """Observations of envs ``rows`` (if not empty; else envs lo..hi-1) into obs[b].

    The channels are the layout's (``OBS_CHANNELS`` of the mode ``cfg[C_MODE]``).  Staged
    over the batch: physical value / x0 of every log channel into ``work`` (at least
    N_LOG_MAX * n floats), one vectorised asinh pass, then the scaled and clipped
    observation.  In state mode the value is multiplied by 1 / x0, in sensor mode the
    (noisy) value is divided by x0.
    """
    all_rows = rows.shape[0] == 0
    n = hi - lo if all_rows else rows.shape[0]
    state = cfg[C_MODE] == MODE_STATE
    nch = len(STATE_LOG_COL) if state else len(SENSOR_LOG_COL)
    buf = work[: nch * n]
    if state:
        for i in range(nch):
            src = STATE_LOG_SRC[i]
            inv = 1.0 / cfg[C_X0 + STATE_LOG_SCALE[i]]
            for j in range(n):
                b = lo + j if all_rows else rows[j]
                buf[i * n + j] = _log_source(x, acc, E, b, src) * inv
    else:
        for j in range(n):
            b = lo + j if all_rows else rows[j]
            key = np.int64(E[E_KEY, b])
            k = np.int64(E[E_STEP, b])
            for i in range(nch):
                v = _log_source(x, acc, E, b, SENSOR_LOG_SRC[i])
                nrow = SENSOR_LOG_NROW[i]
                if nrow >= 0:
                    sigma = cfg[nrow]
                    if sigma > 0.0:
                        v += sigma * _hash_normal(key, k, SENSOR_LOG_NCH[i])
                qrow = SENSOR_LOG_QROW[i]
                if qrow >= 0:
                    q = cfg[qrow]
                    if q > 0.0:  # quantised reading (absolute encoder)
                        v = q * math.floor(v / q + 0.5)
                buf[i * n + j] = v / cfg[C_X0 + SENSOR_LOG_SCALE[i]]
    for j in range(nch * n):  # vectorised
        buf[j] = _asinh(buf[j])
    inv_v = 1.0 / cfg[C_VREF]
    v_max = cfg[C_VOBS]
    inv_c = 1.0 / cfg[C_CMAX]
    for i in range(nch):
        col = STATE_LOG_COL[i] if state else SENSOR_LOG_COL[i]
        invA = 1.0 / cfg[C_ASINH + (STATE_LOG_SCALE[i] if state else SENSOR_LOG_SCALE[i])]
        for j in range(n):
            b = lo + j if all_rows else rows[j]
            obs[b, col] = _obs_log(buf[i * n + j], invA)
    col_v = STATE_OBS_V if state else SENSOR_OBS_V
    col_c = STATE_OBS_C if state else SENSOR_OBS_C
    for j in range(n):
        b = lo + j if all_rows else rows[j]
        obs[b, col_v] = min(max(E[E_V, b] * inv_v, 0.0), v_max)
        obs[b, col_c] = E[E_CAPP, b] * inv_c


#: ``rows`` argument of :func:`encode_obs` meaning "the range lo..hi-1".
NO_ROWS = np.zeros(0, dtype=np.intp)


# ---------------------------------------------------------------------------- pre-step
@nb.njit(inline="always", **_JIT)
def _lagged(old, cmd, alpha, ideal, max_dc, lo, hi):  # type: ignore[no-untyped-def]
    """One step of the actuator: first-order lag (factor alpha; ideal: none), rate limit
    max_dc, bounds [lo, hi]; of the coefficient, or with an MR curve of the current."""
    new = cmd if ideal else old + alpha * (cmd - old)
    new = min(max(new, old - max_dc), old + max_dc)
    return min(max(new, lo), hi)


@nb.njit(**_JIT)
def pre_step(action, cfg, E, prof, x, V, csh):  # type: ignore[no-untyped-def]
    """Action -> applied damper, speed profile, runway disturbance, for every env.

    Returns the index of the first non-finite action (nothing is changed then), or -1.
    """
    B = x.shape[0]
    for b in range(B):
        if not np.isfinite(action[b]):
            return b
    c_min = cfg[C_CMIN]
    c_max = cfg[C_CMAX]
    alpha = cfg[C_ALPHA]
    max_dc = cfg[C_MAXDC]
    p_dist = cfg[C_PDIST]
    n_prof = prof.shape[1]
    ideal = alpha >= 1.0
    kappa = cfg[C_MRSAT]
    if kappa > 0.0:  # MR coefficient-current curve: lag and rate limit on the current, then the curve
        span = c_max - c_min
        inv_norm = 1.0 / -np.expm1(-kappa)
        for j in range(B):
            b = np.uint64(j)
            a = min(max(float(action[b]), -1.0), 1.0)
            i_cmd = _command_of_action(a, c_min, c_max)  # the current, in coefficient units
            i_new = _lagged(E[E_CUR, b], i_cmd, alpha, ideal, max_dc, c_min, c_max)
            c_new = c_min + span * (-np.expm1(-kappa * (i_new - c_min) / span)) * inv_norm
            c_new = min(max(c_new, c_min), c_max)
            E[E_CCMD, b] = i_cmd
            E[E_CUR, b] = i_new
            E[E_CAPP, b] = c_new
            csh[b, W0] = c_new
    else:
        for j in range(B):
            b = np.uint64(j)  # (unsigned: no negative-index wraparound, the loop vectorises)
            a = min(max(float(action[b]), -1.0), 1.0)  # out-of-range actions are clipped
            c_cmd = _command_of_action(a, c_min, c_max)
            c_old = E[E_CAPP, b]
            c_new = _lagged(c_old, c_cmd, alpha, ideal, max_dc, c_min, c_max)
            E[E_CCMD, b] = c_cmd
            E[E_CAPP, b] = c_new
            csh[b, W0] = c_new
    for j in range(B):
        b = np.uint64(j)
        k = np.int64(E[E_STEP, b])
        if E[E_PROF, b] != 0.0:
            vv = prof[b, min(k, n_prof - 1)]
            V[b, W0] = vv
            E[E_V, b] = vv
        if p_dist > 0.0:
            key = np.int64(E[E_KEY, b])
            if _hash_uniform(key, k, NOISE_CH_DIST_EVENT) < p_dist:  # lateral runway impulse before this step
                x[b, X_Y_DOT] += cfg[C_SIG_YD] * _hash_normal(key, k, NOISE_CH_DIST_YD)
                x[b, X_THETA_DOT] += cfg[C_SIG_TD] * _hash_normal(key, k, NOISE_CH_DIST_TD)
    return -1


# ---------------------------------------------------------------------------- runway track input
@nb.njit(**_JIT)
def track_step(cfg, E, coef, x):  # type: ignore[no-untyped-def]
    """Runway track irregularity over the coming step, for every env (called after
    :func:`pre_step` only when ``cfg[C_TRK_SIG] > 0``: the no-input path never runs it).

    The track's lateral position r is an Ornstein-Uhlenbeck process in distance rolled
    (rms ``sigma = cfg[C_TRK_SIG]`` [m], correlation length ``1 / cfg[C_TRK_INVL]`` [m]; its
    spatial PSD falls as 1/wavenumber^2 above the corner, the slope of ISO 8608 road
    profiles), sampled exactly at the control rate: r1 = a r + sigma sqrt(1 - a^2) xi with
    a = exp(-V T / length), xi from the episode's counter-based noise (common random numbers:
    the same seed gives the same track whatever the controller does).

    It enters the tire kinematics, eq. (5) Delta' = V theta + y' + L theta' - w(t), with
    w = r' the track's lateral rate.  r is held piecewise constant over a step and moves by
    dr = r1 - r at the step start, so w is an impulse dr delta(t): the tire deflection
    jumps by -dr and the impulse -C_Delta dr of F_N (eq. 4) changes the velocities by
    M^-1 C_Delta dr (1, L) (eqs. 1-2 integrated over the impulse; M the mass matrix).  Over
    each step this has the same integral effect as a continuous w of the same increment.
    """
    sigma = cfg[C_TRK_SIG]
    inv_len = cfg[C_TRK_INVL]
    T = cfg[C_T]
    for b in range(x.shape[0]):
        key = np.int64(E[E_KEY, b])
        k = np.int64(E[E_STEP, b])
        r = E[E_TRK, b]
        if k == 0:  # stationary start
            r = sigma * _hash_normal(key, 0, NOISE_CH_TRACK0)
        s = abs(E[E_V, b]) * T * inv_len
        a = math.exp(-s)
        r1 = a * r + sigma * math.sqrt(-math.expm1(-2.0 * s)) * _hash_normal(key, k, NOISE_CH_TRACK)
        dr = r1 - r
        E[E_TRK, b] = r1
        m = coef[b, COEF_M]
        inertia = coef[b, COEF_I]
        mLcg = m * coef[b, COEF_LCG]
        j1 = coef[b, COEF_C_DELTA] * dr  # impulse of -F_N on eq. (1) [N s]
        j2 = coef[b, COEF_L] * j1  # and on eq. (2) [N m s]
        det = m * inertia - mLcg * mLcg
        x[b, X_Y_DOT] += (inertia * j1 - mLcg * j2) / det
        x[b, X_THETA_DOT] += (m * j2 - mLcg * j1) / det
        x[b, X_DELTA] -= dr


# ---------------------------------------------------------------------------- post-step
#: Constants of the post-step, read once per call from the config vector.
PostConsts = namedtuple("PostConsts", ("w_osc", "w_acc", "w_eff", "w_exc", "w_sum", "dead", "inv_span", "inv_g",
                                       "inv_glim", "exc_cap", "inv_cmax", "pen_fixed", "horizon", "t_lim", "T",
                                       "inv_T", "inv_cost_glim"))


@nb.njit(inline="always", **_JIT)
def _post_consts(cfg):  # type: ignore[no-untyped-def]
    w_osc = cfg[C_W_OSC]
    w_acc = cfg[C_W_ACC]
    w_eff = cfg[C_W_EFF]
    w_exc = cfg[C_W_EXC]
    dead = cfg[C_DEAD]
    exc_cap = cfg[C_ECAP]
    return PostConsts(w_osc, w_acc, w_eff, w_exc, w_osc + w_acc + w_eff + w_exc * exc_cap, dead,
                      1.0 / (cfg[C_CAP] - dead), 1.0 / (G0 * cfg[C_AREF]), 1.0 / (G0 * cfg[C_ALIM]),
                      exc_cap, 1.0 / cfg[C_CMAX], cfg[C_PEN], cfg[C_HOR], cfg[C_TLIM], cfg[C_T],
                      1.0 / cfg[C_T], 1.0 / (G0 * cfg[C_COST_ALIM]))


@nb.njit(inline="always", **_JIT)
def _env_values(pc, E, b, out, th_max, a_max, s_int, failed, vt):  # type: ignore[no-untyped-def]
    """Reward, its terms, the termination row, the info values and the cost terms of env b
    after its window, into the output rows ``out[O_*, b]``; returns the new step count and whether
    the time limit truncates the episode.

    th_max, a_max, s_int: the window's max |theta| [rad], max |hub acceleration| [m/s^2]
    and integral of theta'^2 [rad^2/s]; failed: the env failed in it; vt: theta' at its end.
    """
    k = E[E_STEP, b] + 1.0
    c = E[E_CAPP, b]
    rho = th_max / E[E_THREF, b]
    osc = min(max((rho - pc.dead) * pc.inv_span, 0.0), 1.0)
    acc_t = a_max * pc.inv_g
    acc_t = acc_t if acc_t <= 1.0 else 1.0  # (also maps NaN / inf to 1)
    eff = c * pc.inv_cmax
    exc = a_max * pc.inv_glim - 1.0
    exc = exc if exc <= pc.exc_cap else pc.exc_cap  # (also maps NaN / inf to the cap)
    exc = exc if exc >= 0.0 else 0.0
    truncated = (pc.t_lim > 0.0) & (k >= pc.t_lim)
    pen_auto = pc.w_sum * max(pc.horizon - k, 1.0)
    pen = (pc.pen_fixed if pc.pen_fixed >= 0.0 else pen_auto) if failed else 0.0
    t_osc = -pc.w_osc * osc
    t_acc = -pc.w_acc * acc_t
    t_eff = -pc.w_eff * eff
    t_exc = -pc.w_exc * exc
    f = 1.0 if failed else 0.0
    power = c * s_int * pc.inv_T
    a_g = a_max * (1.0 / G0)
    out[O_REW, b] = (((t_osc + t_acc) + t_eff) - pen) + t_exc  # added last: default rewards bit-identical
    out[O_TERM, b] = f
    out[O_C_SH, b] = c
    out[O_C_CMD, b] = E[E_CCMD, b]
    out[O_MOMENT, b] = c * vt
    out[O_POWER, b] = power if power <= 1e300 else 1e300
    out[O_TH_MAX, b] = th_max
    out[O_TH_REL, b] = rho
    out[O_ACC_G, b] = a_g if a_g <= 1e300 else 1e300
    out[O_SPEED, b] = E[E_V, b] * KMH_PER_MPS
    out[O_TIME, b] = k * pc.T
    out[O_FAILED, b] = f
    out[O_T_OSC, b] = t_osc
    out[O_T_ACC, b] = t_acc
    out[O_T_EFF, b] = t_eff
    out[O_T_EXC, b] = t_exc
    out[O_T_FAIL, b] = -pen
    # the cost terms (layout.COST_TERMS; never in the reward): a failed step costs 1 in each
    contact = 1.0 if (th_max > E[E_THREF, b]) | failed else 0.0
    hub_x = a_max * pc.inv_cost_glim - 1.0
    hub_x = hub_x if hub_x <= 1.0 else 1.0  # (also maps NaN / inf to 1)
    hub_x = 1.0 if failed else (hub_x if hub_x >= 0.0 else 0.0)
    out[O_COST_CONTACT, b] = contact
    out[O_COST_HUB, b] = hub_x
    out[O_COST, b] = contact + hub_x
    return k, truncated


@nb.njit(**_JIT)
def _post_range(lo, hi, cfg, E, x, stats, acc, fail, obs, out, flags, work):  # type: ignore[no-untyped-def]
    """Reward, termination, info values and observation of envs lo..hi-1 after their window.

    ``out`` is the C-contiguous padded (N_OUT, B + pad) output array.  flags[F_TERM, b] =
    terminated (physical failure), flags[F_TRUNC, b] = truncated (steps taken >= the time limit
    cfg[C_TLIM], if > 0).  Returns the number of envs that ended.
    """
    pc = _post_consts(cfg)
    n_done = 0
    for b in range(lo, hi):
        failed = fail[b] >= 0
        k, truncated = _env_values(pc, E, b, out, stats[b, W0, ST_THETA_ABSMAX], stats[b, W0, ST_HUB_ABSMAX],
                                   stats[b, W0, ST_THETA_DOT_SQ], failed, x[b, X_THETA_DOT])
        if failed and out[O_TH_MAX, b] == 0.0:  # failed in the first substep: no window stats (info only)
            out[O_TH_MAX, b] = abs(x[b, X_THETA])
        E[E_STEP, b] = k
        flags[F_TERM, b] = failed
        flags[F_TRUNC, b] = truncated
        n_done += 1 if (failed | truncated) else 0
    encode_obs(cfg, E, x, acc, obs, NO_ROWS, lo, hi, work)
    return n_done


@nb.njit(**_JIT)
def post_step(cfg, E, x, stats, acc, fail, obs_flat, out, flags):  # type: ignore[no-untyped-def]
    """:func:`_post_range` over the whole batch (serial); obs_flat is (B * n_obs,)."""
    B = x.shape[0]
    obs = obs_flat.reshape((B, obs_flat.shape[0] // B))
    return _post_range(0, B, cfg, E, x, stats, acc, fail, obs, out, flags, np.empty(N_LOG_MAX * B))


# ---------------------------------------------------------------------------- cache check
def _build_key() -> int:
    """63-bit key of what these kernels compile in from other files: the layout's
    fingerprint and the source of the physics' inlined ``hub_accel``."""
    try:
        dep = inspect.getsource(getattr(hub_accel, "py_func", hub_accel))
    except (OSError, TypeError):  # pragma: no cover - no source available
        dep = ""
    return int(hashlib.sha256(f"{LAYOUT_FINGERPRINT}|{dep}".encode()).hexdigest()[:15], 16)


#: See :func:`_build_key` (a compile-time constant of :func:`_compiled_key`).
BUILD_KEY = _build_key()


@nb.njit(**_JIT)
def _compiled_key():  # type: ignore[no-untyped-def]
    """The build key these kernels were compiled with (a cached constant)."""
    return BUILD_KEY


def _check_cache() -> None:
    """Flush this module's numba cache if it holds kernels built against another layout
    (or another ``hub_accel``).

    numba keys a cached kernel by its own source file only; the layout's constants and the
    physics' inlined helper are compiled in from other files, so an edit there would
    otherwise run with stale kernels.
    """
    if _compiled_key() == BUILD_KEY:
        return
    for fn in (_compiled_key, encode_obs, pre_step, track_step, _post_range, post_step):
        cache = getattr(fn, "_cache", None)
        if cache is None or not hasattr(cache, "flush"):  # pragma: no cover - numba internals changed
            raise RuntimeError("numba kernels of shimmy_env/envs/kernels.py are stale (the layout changed): "
                               "delete their numba cache files (__pycache__/kernels.*.nb*)")
        cache.flush()


_check_cache()
