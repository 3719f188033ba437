"""The batched core of ``NLGShimmy-v0``: all per-step environment logic, written once.

:class:`NLGShimmyCore` holds ``B`` independent episodes of the free-play NLG model and
implements everything an environment step does *around* the physics: the action ->
damper mapping, the actuator lag and rate limit, the speed profile, runway disturbances,
the call of the physics kernel (:func:`shimmy_env.physics.integrator.run_windows`, one
window of ``n_sub`` substeps per control step), the observation, reward and termination,
and the episode sampling at reset.

* the single environment :class:`~shimmy_env.envs.nlg_env.NLGShimmyEnv` is this core with B = 1,
* the Gymnasium vector environment :class:`~shimmy_env.envs.vector.NLGShimmyVectorEnv` is
  this core with B = ``num_envs`` (next-step autoreset),
* the SB3 adapter :class:`~shimmy_env.envs.sb3_vec.NLGShimmySB3VecEnv` is this core with
  same-step autoreset.

There are no model equations here.  Per step, the logic around the kernel runs in two
small numba functions over the batch (:func:`_pre_step`: action, actuator, speed
profile, disturbances; :func:`_post_step`: reward, termination, info values,
observation), so a step costs three compiled calls whatever B is, and no Python loop
runs over the batch except in resets.  Batches of at least ``FUSED_MIN_BATCH`` envs run
the whole step as one threaded kernel instead (:func:`_step_fused`: per block of envs the
pre-step, the physics' block driver and the post-step, while the block is in cache).

Performance notes (the single env must step faster than CartPole through ``gym.make``):
the compiled entry points of the kernels are bound once (skipping numba's per-call type
dispatch; the physics through :func:`shimmy_env.physics.integrator.bind_windows`),
the observation's asinh is a branch-free polynomial that vectorises over the batch, the
output rows and the per-env quantities (``E``, one row per quantity, contiguous over
envs) are padded apart (4 KiB aliasing) and handed to the kernels as C-contiguous
arrays, and no kernel allocates per step.  Making numba's loops vectorise (the vector
env's step must beat CartPole's, measured in ``benchmarks/bench_env.py``): env indices
in block loops are unsigned (numba's negative-index wraparound would turn contiguous
accesses into gathers and scatters), and values bound for several 2-D outputs are
staged in a 1-D scratch with a compile-time row stride and copied out row by row (with
run-time row strides, LLVM gives up on the alias checks).

Random numbers
--------------
Episode sampling at reset draws ``rng.random(5)`` from each episode's own
``numpy.random.Generator`` (the one seeded by ``reset(seed=...)``; in a batch, env i has
its own generator), so env i of a batch seeded ``s`` reproduces a single env seeded
``s + i``.  Per-step noise (sensor noise, runway disturbances) comes from a counter-based
generator (splitmix64 of a 53-bit key drawn at reset, the step index and a channel), so
it is identical in a single env and in any batch, and costs no Python call per step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, NoReturn, TypeVar

import numba as nb
import numpy as np
from gymnasium import spaces
from llvmlite import ir as llvm_ir
from numba import types as nbtypes
from numba.extending import intrinsic
from numpy.typing import NDArray

from ..physics.analysis import G0
from ..physics.integrator import (
    BK,
    BLOCK_MIN_BATCH,
    BLOCK_WORK_LEN,
    WK_FAIL,
    WK_STATE,
    WK_STATS,
    _prefer_wide_vectors,
    block_work,
    entry_point,
    equilibrium_accel,
    integrate_block,
)
from ..physics.model import pack_coefficients, paper_initial_state
from ..physics.params import KMH, NLGParams, preset
from ..physics.simulation import DEFAULT_DTAU
from .observation import SENSOR_OBS_NAMES, STATE_OBS_NAMES, ObservationCodec

__all__ = [
    "NLGShimmyCore",
    "RewardWeights",
    "SensorNoise",
    "INFO_KEYS",
    "REWARD_TERM_KEYS",
    "OPTION_KEYS",
    "SPEED_PROFILES",
    "THETA_REF_FLOOR",
    "resolve_params",
]

#: Smallest free play used to normalise the swivel angle in the reward [rad]
#: (theta_ref = max(theta_fp, THETA_REF_FLOOR), so theta_fp = 0, the linear model, works).
THETA_REF_FLOOR = 1e-5

#: Per-step ``info`` entries (besides ``reward_terms``), in the order of the output rows.
INFO_KEYS = (
    "C_Sh",  # applied damper coefficient over the step [N m s/rad]
    "C_Sh_command",  # commanded coefficient (after clipping, before actuator lag) [N m s/rad]
    "damper_moment",  # C_Sh * theta' at the end of the step [N m]
    "damper_power",  # mean power dissipated by the damper over the step [W], >= 0
    "theta_absmax_rad",  # max |theta| over the step [rad]
    "theta_absmax_rel",  # max |theta| / theta_ref over the step [-]
    "hub_accel_absmax_g",  # max |hub lateral acceleration| over the step [g]
    "speed_kmh",  # forward speed over the step [km/h]
    "time_s",  # episode time at the end of the step [s]
    "failed",  # 1.0 if the step ended in physical failure
)
#: Entries of ``info["reward_terms"]`` (signed contributions; they sum to the reward).
REWARD_TERM_KEYS = ("oscillation", "acceleration", "effort", "failure")
#: Keys accepted in ``reset(options=...)``.
OPTION_KEYS = (
    "speed_kmh",
    "free_play_rad",
    "ic_scale",
    "initial_state",
    "params",
    "speed_profile",
    "profile_accel_mps2",
    "c_sh_init",
)
#: Named speed profiles.
SPEED_PROFILES = ("constant", "takeoff", "landing")

# Output rows of the post-step kernel: reward, terminated, INFO_KEYS, REWARD_TERM_KEYS.
def _padded(B: int) -> int:
    """Row length of the (rows, B) arrays the kernels stream through: B + 8, so that their
    rows are not exactly 4 KiB apart (which aliases in the L1 cache) when B is a multiple of 512."""
    return B + 8


_O_REW = 0
_O_TERM = 1
_O_INFO = 2
_O_TERMS = _O_INFO + len(INFO_KEYS)
N_OUT = _O_TERMS + len(REWARD_TERM_KEYS)

# Rows of E (one column per env): commanded and applied C_Sh, theta_ref, V, profile flag, caster L,
# noise key (an integer < 2^53, exact in float64), steps taken in the episode.
_E_CCMD, _E_CAPP, _E_THREF, _E_V, _E_PROF, _E_L, _E_KEY, _E_STEP = range(8)
_N_E = 8

# Configuration vector (constants of the run), indices.
(_C_CMIN, _C_CMAX, _C_ALPHA, _C_MAXDC, _C_T, _C_PDIST, _C_SYD, _C_STD, _C_WOSC, _C_WACC,
 _C_WEFF, _C_DEAD, _C_CAP, _C_AREF, _C_PEN, _C_HOR, _C_NACC, _C_NTH, _C_NTD, _C_VREF,
 _C_VOBS, _C_MODE, _C_TLIM, _C_X0) = range(24)
# Codec channels, in this order, at _C_X0 .. _C_X0 + 5 (x0) and _C_X0 + 6 .. + 11 (asinh(x_max/x0)).
_CODEC_CH = ("y", "theta", "y_dot", "theta_dot", "Delta", "hub_accel")
_N_CFG = _C_X0 + 2 * len(_CODEC_CH)

_F32 = np.dtype(np.float32)
_F64 = np.dtype(np.float64)

_JIT: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}


# ---------------------------------------------------------------------------- numba kernels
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
def _obs_speed_damper(E, b, inv_v, v_max, inv_c):  # type: ignore[no-untyped-def]
    """The last two observation channels of env b: V / V_ref (clipped to [0, v_max]), C_Sh / C_max."""
    return min(max(E[_E_V, b] * inv_v, 0.0), v_max), E[_E_CAPP, b] * inv_c


@nb.njit(inline="always", **_JIT)
def _encode_state_range(cfg, E, x, obs, lo, n, work):  # type: ignore[no-untyped-def]
    """:func:`_encode_obs` in state mode for the envs lo..lo+n-1 of a block (the same
    arithmetic in plain contiguous loops, with unsigned env indices: see :func:`_post_block`)."""
    for i in range(5):
        inv = 1.0 / cfg[_C_X0 + i]
        for j in range(n):
            work[i * n + j] = x[np.uint64(lo + j), i] * inv
    for j in range(5 * n):  # vectorised
        work[j] = _asinh(work[j])
    for i in range(5):
        invA = 1.0 / cfg[_C_X0 + 6 + i]
        for j in range(n):
            obs[np.uint64(lo + j), i] = _obs_log(work[i * n + j], invA)
    inv_v = 1.0 / cfg[_C_VREF]
    v_max = cfg[_C_VOBS]
    inv_c = 1.0 / cfg[_C_CMAX]
    for j in range(n):
        b = np.uint64(lo + j)
        obs[b, 5], obs[b, 6] = _obs_speed_damper(E, b, inv_v, v_max, inv_c)


@nb.njit(**_JIT)
def _encode_obs(cfg, E, x, acc, obs, rows, lo, hi, work):  # type: ignore[no-untyped-def]
    """Observations of envs ``rows`` (if not empty; else envs lo..hi-1) into obs[b].

    Staged over the batch: physical value / x0 of every log channel into a buffer, one
    vectorised asinh pass, then the scaled and clipped observation.  ``work`` is a scratch
    array of at least 5 * n floats (passed in: an allocation per call would cost as much
    as the encoding of a block of envs, and the threaded kernel calls this per block).
    """
    all_rows = rows.shape[0] == 0
    n = hi - lo if all_rows else rows.shape[0]
    state = cfg[_C_MODE] == 0.0
    nch = 5 if state else 3
    buf = work[: nch * n]
    if state:
        for i in range(5):
            inv = 1.0 / cfg[_C_X0 + i]
            for j in range(n):
                b = lo + j if all_rows else rows[j]
                buf[i * n + j] = x[b, i] * inv
    else:
        n_acc = cfg[_C_NACC]
        n_th = cfg[_C_NTH]
        n_td = cfg[_C_NTD]
        for j in range(n):
            b = lo + j if all_rows else rows[j]
            key = np.int64(E[_E_KEY, b])
            k = np.int64(E[_E_STEP, b])
            hub = acc[b, 0] + E[_E_L, b] * acc[b, 1]  # hub lateral acceleration y'' + L theta''
            th = x[b, 1]
            td = x[b, 3]
            if n_acc > 0.0:
                hub += n_acc * _hash_normal(key, k, 3)
            if n_th > 0.0:
                th += n_th * _hash_normal(key, k, 4)
            if n_td > 0.0:
                td += n_td * _hash_normal(key, k, 5)
            buf[j] = hub / cfg[_C_X0 + 5]
            buf[n + j] = th / cfg[_C_X0 + 1]
            buf[2 * n + j] = td / cfg[_C_X0 + 3]
    for j in range(nch * n):  # vectorised
        buf[j] = _asinh(buf[j])
    inv_v = 1.0 / cfg[_C_VREF]
    v_max = cfg[_C_VOBS]
    inv_c = 1.0 / cfg[_C_CMAX]
    for i in range(nch):
        ch = i if state else (5, 1, 3)[i]
        invA = 1.0 / cfg[_C_X0 + 6 + ch]
        for j in range(n):
            b = lo + j if all_rows else rows[j]
            obs[b, i] = _obs_log(buf[i * n + j], invA)
    for j in range(n):
        b = lo + j if all_rows else rows[j]
        obs[b, nch], obs[b, nch + 1] = _obs_speed_damper(E, b, inv_v, v_max, inv_c)


@nb.njit(**_JIT)
def _pre_step(action, cfg, E, prof, x, V, csh):  # type: ignore[no-untyped-def]
    """Action -> applied damper, speed profile, runway disturbance, for every env.

    Returns the index of the first non-finite action (nothing is changed then), or -1.
    """
    B = x.shape[0]
    for b in range(B):
        if not np.isfinite(action[b]):
            return b
    _pre_range(0, B, action, cfg, E, prof, x, V, csh)
    return -1


@nb.njit(inline="always", **_JIT)
def _pre_range(lo, hi, action, cfg, E, prof, x, V, csh):  # type: ignore[no-untyped-def]
    """:func:`_pre_step` for envs lo..hi-1 (actions known to be finite)."""
    c_min = cfg[_C_CMIN]
    c_max = cfg[_C_CMAX]
    alpha = cfg[_C_ALPHA]
    max_dc = cfg[_C_MAXDC]
    p_dist = cfg[_C_PDIST]
    n_prof = prof.shape[1]
    ideal = alpha >= 1.0
    for j in range(hi - lo):
        b = np.uint64(lo + j)  # (unsigned: no negative-index wraparound, see _post_block)
        a = min(max(float(action[b]), -1.0), 1.0)  # out-of-range actions are clipped
        c_cmd = c_min + 0.5 * (a + 1.0) * (c_max - c_min)
        c_old = E[_E_CAPP, b]
        c_new = c_cmd if ideal else c_old + alpha * (c_cmd - c_old)  # first-order lag
        c_new = min(max(c_new, c_old - max_dc), c_old + max_dc)  # rate limit
        c_new = min(max(c_new, c_min), c_max)
        E[_E_CCMD, b] = c_cmd
        E[_E_CAPP, b] = c_new
        csh[b, 0] = c_new
    for j in range(hi - lo):
        b = np.uint64(lo + j)
        k = np.int64(E[_E_STEP, b])
        if E[_E_PROF, b] != 0.0:
            vv = prof[b, min(k, n_prof - 1)]
            V[b, 0] = vv
            E[_E_V, b] = vv
        if p_dist > 0.0:
            key = np.int64(E[_E_KEY, b])
            if _hash_uniform(key, k, 12) < p_dist:  # lateral runway impulse before this step
                x[b, 2] += cfg[_C_SYD] * _hash_normal(key, k, 0)
                x[b, 3] += cfg[_C_STD] * _hash_normal(key, k, 1)


@nb.njit(inline="always", **_JIT)
def _post_work_len(n):  # type: ignore[no-untyped-def]
    """Scratch floats the post-step needs for n envs (:func:`_post_block`'s staging rows, the
    observation encoder's 5 n)."""
    return max((N_OUT + 2) * BK, 5 * n)


@nb.njit(inline="always", **_JIT)
def _post_consts(cfg):  # type: ignore[no-untyped-def]
    """The post-step's constants from the config vector (read once per call)."""
    w_osc = cfg[_C_WOSC]
    w_acc = cfg[_C_WACC]
    w_eff = cfg[_C_WEFF]
    dead = cfg[_C_DEAD]
    return (w_osc, w_acc, w_eff, w_osc + w_acc + w_eff, dead, 1.0 / (cfg[_C_CAP] - dead),
            1.0 / (G0 * cfg[_C_AREF]), 1.0 / cfg[_C_CMAX], cfg[_C_PEN], cfg[_C_HOR], cfg[_C_TLIM], cfg[_C_T],
            1.0 / cfg[_C_T])


@nb.njit(inline="always", **_JIT)
def _env_values(pc, E, b, dst, j, stride, th_max, a_max, s_int, failed, vt):  # type: ignore[no-untyped-def]
    """Reward, its terms, the termination row and the info values of env b after its
    window, into ``dst[r * stride + j]`` for the :data:`N_OUT` output rows r; returns the
    new step count and whether the time limit truncates the episode.

    th_max, a_max, s_int: the window's max |theta| [rad], max |hub acceleration| [m/s^2]
    and integral of theta'^2 [rad^2/s]; failed: the env failed in it; vt: theta' at its end.
    """
    w_osc, w_acc, w_eff, w_sum, dead, inv_span, inv_g, inv_cmax, pen_fixed, horizon, t_lim, T, inv_T = pc
    k = E[_E_STEP, b] + 1.0
    c = E[_E_CAPP, b]
    rho = th_max / E[_E_THREF, b]
    osc = min(max((rho - dead) * inv_span, 0.0), 1.0)
    acc_t = a_max * inv_g
    acc_t = acc_t if acc_t <= 1.0 else 1.0  # (also maps NaN / inf to 1)
    eff = c * inv_cmax
    truncated = (t_lim > 0.0) & (k >= t_lim)
    pen_auto = w_sum * max(horizon - k, 1.0)
    pen = (pen_fixed if pen_fixed >= 0.0 else pen_auto) if failed else 0.0
    t_osc = -w_osc * osc
    t_acc = -w_acc * acc_t
    t_eff = -w_eff * eff
    f = 1.0 if failed else 0.0
    power = c * s_int * inv_T
    a_g = a_max * (1.0 / G0)
    dst[_O_REW * stride + j] = ((t_osc + t_acc) + t_eff) - pen
    dst[_O_TERM * stride + j] = f
    dst[(_O_INFO + 0) * stride + j] = c
    dst[(_O_INFO + 1) * stride + j] = E[_E_CCMD, b]
    dst[(_O_INFO + 2) * stride + j] = c * vt
    dst[(_O_INFO + 3) * stride + j] = power if power <= 1e300 else 1e300
    dst[(_O_INFO + 4) * stride + j] = th_max
    dst[(_O_INFO + 5) * stride + j] = rho
    dst[(_O_INFO + 6) * stride + j] = a_g if a_g <= 1e300 else 1e300
    dst[(_O_INFO + 7) * stride + j] = E[_E_V, b] * 3.6
    dst[(_O_INFO + 8) * stride + j] = k * T
    dst[(_O_INFO + 9) * stride + j] = f
    dst[(_O_TERMS + 0) * stride + j] = t_osc
    dst[(_O_TERMS + 1) * stride + j] = t_acc
    dst[(_O_TERMS + 2) * stride + j] = t_eff
    dst[(_O_TERMS + 3) * stride + j] = -pen
    return k, truncated


@nb.njit(**_JIT)
def _post_range(lo, hi, cfg, E, x, stats, acc, fail, obs, out, flags, work):  # type: ignore[no-untyped-def]
    """Reward, termination, info values and observation of envs lo..hi-1 after their window.

    ``out`` is the C-contiguous padded (N_OUT, B + pad) output array.  flags[0, b] =
    terminated (physical failure), flags[1, b] = truncated (steps taken >= the time limit
    cfg[_C_TLIM], if > 0).  Returns the number of envs that ended.  (Small batches; the
    fused kernel uses :func:`_post_block`, the same values.)
    """
    pc = _post_consts(cfg)
    out_flat = out.reshape(out.size)
    stride = out.shape[1]
    n_done = 0
    for b in range(lo, hi):
        failed = fail[b] >= 0
        k, truncated = _env_values(pc, E, b, out_flat, b, stride, stats[b, 0, 1], stats[b, 0, 3], stats[b, 0, 4],
                                   failed, x[b, 3])
        E[_E_STEP, b] = k
        flags[0, b] = failed
        flags[1, b] = truncated
        n_done += 1 if (failed | truncated) else 0
    _encode_obs(cfg, E, x, acc, obs, _NO_ROWS, lo, hi, work)
    return n_done


@nb.njit(**_JIT)
def _post_block(lo, n, cfg, E, x, acc, obs, out, flags, wk, work):  # type: ignore[no-untyped-def]
    """:func:`_post_range` for the block of envs lo..lo+n-1 (n <= BK) that
    :func:`~shimmy_env.physics.integrator.integrate_block` has just advanced with work array
    ``wk``: the window statistics, end theta' and failures are read from its rows
    (contiguous over the block) instead of the strided (B, ...) arrays.  Same values.

    The values are computed in one loop whose only stores go to the 1-D scratch ``work``
    (rows BK apart, a compile-time stride, so the compiler can vectorise it), then copied
    out row by row.  Stored straight into the 2-D outputs, whose row strides are run-time
    values, the loop needs more alias checks than LLVM accepts: scalar code.  Env indices
    are cast to unsigned: numba wraps negative signed indices around, and with lo unknown
    to the compiler that select turns contiguous accesses into gathers and scatters.
    """
    _prefer_wide_vectors()
    pc = _post_consts(cfg)
    for j in range(n):
        k, truncated = _env_values(pc, E, np.uint64(lo + j), work, j, BK, wk[(WK_STATS + 1) * BK + j],
                                   wk[(WK_STATS + 3) * BK + j], wk[(WK_STATS + 4) * BK + j],
                                   wk[WK_FAIL * BK + j] >= 0.0, wk[(WK_STATE + 3) * BK + j])
        work[N_OUT * BK + j] = k
        work[(N_OUT + 1) * BK + j] = 1.0 if truncated else 0.0
    for r in range(N_OUT):
        for j in range(n):
            out[r, np.uint64(lo + j)] = work[r * BK + j]
    for j in range(n):
        E[_E_STEP, np.uint64(lo + j)] = work[N_OUT * BK + j]
    for j in range(n):
        flags[0, np.uint64(lo + j)] = work[_O_TERM * BK + j] != 0.0
    for j in range(n):
        flags[1, np.uint64(lo + j)] = work[(N_OUT + 1) * BK + j] != 0.0
    n_done = 0
    for j in range(n):
        n_done += 1 if (work[_O_TERM * BK + j] + work[(N_OUT + 1) * BK + j]) != 0.0 else 0
    if cfg[_C_MODE] == 0.0:
        _encode_state_range(cfg, E, x, obs, lo, n, work)
    else:
        _encode_obs(cfg, E, x, acc, obs, _NO_ROWS, lo, lo + n, work)
    return n_done


_NO_ROWS = np.zeros(0, dtype=np.intp)


@nb.njit(**_JIT)
def _post_step(cfg, E, x, stats, acc, fail, obs_flat, out, flags):  # type: ignore[no-untyped-def]
    """:func:`_post_range` over the whole batch (serial); obs_flat is (B * n_obs,)."""
    B = x.shape[0]
    obs = obs_flat.reshape((B, obs_flat.shape[0] // B))
    return _post_range(0, B, cfg, E, x, stats, acc, fail, obs, out, flags, np.empty(_post_work_len(B)))


#: Batch size from which a step runs as one fused threaded kernel (:func:`_step_fused`):
#: the physics' block-driver threshold, so the same envs take the block driver either way.
FUSED_MIN_BATCH = BLOCK_MIN_BATCH

#: Envs per task of the threaded post-step kernel.
POST_BLOCK = 256
#: Batch size from which the post-step kernel runs threaded (read at construction).
#: Off by default: it saves ~7 us per step at 1024 envs on an idle 2-core machine, but on
#: a loaded one every parallel region can stall for a scheduler time slice (~7 ms
#: measured with numba's omp layer), so one region per step (the physics) is the robust
#: choice.  Set to e.g. 512 to enable.
POST_PARALLEL_MIN_BATCH = 2**62


@nb.njit(parallel=True, **_JIT)
def _post_step_parallel(cfg, E, x, stats, acc, fail, obs_flat, out, flags):  # type: ignore[no-untyped-def]
    """:func:`_post_range` over blocks of POST_BLOCK envs, threaded (large batches)."""
    B = x.shape[0]
    obs = obs_flat.reshape((B, obs_flat.shape[0] // B))
    nblk = (B + POST_BLOCK - 1) // POST_BLOCK
    n_done = 0
    for ib in nb.prange(nblk):
        lo = ib * POST_BLOCK
        n_done += _post_range(lo, min(B, lo + POST_BLOCK), cfg, E, x, stats, acc, fail, obs, out, flags,
                              np.empty(_post_work_len(POST_BLOCK)))
    return n_done


@nb.njit(parallel=True, **_JIT)
def _step_fused(action, cfg, E, prof, x, V, csh, coef, h, n_sub, stats, acc, fail, theta_limit, y_limit, wk,
                obs_flat, out, flags):  # type: ignore[no-untyped-def]
    """A whole env step of a large batch in one threaded region: per block of BK envs the
    pre-step, the physics (:func:`~shimmy_env.physics.integrator.integrate_block`, the same
    substeps as every other driver) and the post-step, while the block is in cache.

    ``wk`` is (n_blocks, BLOCK_WORK_LEN + _post_work_len(BK)): per block the physics' work array, then
    the post-step's scratch (nothing is allocated per step).  Returns the number
    of envs that ended, or ``-1 - b`` for the first non-finite action ``action[b]``
    (nothing is changed then).
    """
    B = x.shape[0]
    for b in range(B):
        if not np.isfinite(action[b]):
            return -1 - b
    obs = obs_flat.reshape((B, obs_flat.shape[0] // B))
    nblk = (B + BK - 1) // BK
    n_done = 0
    for ib in nb.prange(nblk):
        _prefer_wide_vectors()  # the physics block loop is inlined here (see the integrator)
        lo = ib * BK
        hi = min(B, lo + BK)
        _pre_range(lo, hi, action, cfg, E, prof, x, V, csh)
        integrate_block(lo, hi, x, coef, V, csh, h, n_sub, stats, acc, fail, theta_limit, y_limit,
                        wk[ib, :BLOCK_WORK_LEN])
        n_done += _post_block(lo, hi - lo, cfg, E, x, acc, obs, out, flags, wk[ib, :BLOCK_WORK_LEN],
                              wk[ib, BLOCK_WORK_LEN:])
    return n_done


def _compiled(kernel: Any, *args: Any) -> Any:
    """The compiled entry point of a numba kernel for the types of ``args`` (skips the
    dispatcher's per-call type resolution; see :func:`shimmy_env.physics.integrator.entry_point`)."""
    return entry_point(kernel, args)


def _physics_stepper(x: NDArray[np.float64], coef: NDArray[np.float64], V: NDArray[np.float64],
                     csh: NDArray[np.float64], h: float, n_sub: int, stats: NDArray[np.float64],
                     acc: NDArray[np.float64], fail: NDArray[np.int64], theta_limit: float,
                     y_limit: float) -> Callable[[], Any]:
    """A zero-argument callable that advances the batch by one window (the physics'
    :func:`~shimmy_env.physics.integrator.bind_windows`, which binds the compiled driver
    to these buffers so the per-step call costs no argument handling)."""
    from ..physics.integrator import bind_windows

    return bind_windows(x, coef, V, csh, h, n_sub, stats=stats, acc_out=acc, fail_step=fail,
                        theta_limit=theta_limit, y_limit=y_limit)


# ---------------------------------------------------------------------------- configuration
@dataclass(frozen=True)
class RewardWeights:
    """Weights and shape constants of the ``NLGShimmy-v0`` reward (see the env docstring).

    Per step::

        rho    = max|theta|_step / theta_ref,   theta_ref = max(theta_fp, 1e-5 rad)
        osc    = clip((rho - deadband) / (cap - deadband), 0, 1)
        acc    = min(max|hub accel|_step [g] / accel_ref_g, 1)
        effort = C_Sh / c_max
        r      = -(w_osc * osc + w_acc * acc + w_eff * effort) - failure_term

    with (w_osc, w_acc, w_eff) = (oscillation, acceleration, effort), so
    ``-(w_osc + w_acc + w_eff) <= r <= 0`` on every non-terminal step.

    Parameters
    ----------
    oscillation : float
        Weight w_osc of the scale-invariant oscillation term [-], in [0, 1e6].
    acceleration : float
        Weight w_acc of the hub-acceleration term [-], in [0, 1e6].
    effort : float
        Weight w_eff of the damping-effort term C_Sh / c_max [-], in [0, 1e6].
    deadband : float
        rho below which the oscillation term is 0 [-] (0.25: the wheel stays well inside
        the free-play gap, the "suppressed" criterion), in [0, cap).
    cap : float
        rho at which the oscillation term saturates at 1 [-], > deadband.
    accel_ref_g : float
        Hub acceleration at which the acceleration term saturates [g], > 0.
    failure_penalty : float or None
        Penalty subtracted on the step of a physical failure [-], >= 0.  ``None``
        (default) uses ``(oscillation + acceleration + effort) * max(failure_horizon - k, 1)``
        with k the steps taken: failing is never cheaper than the worst possible
        remainder of the episode.
    failure_horizon : int
        Horizon of the automatic failure penalty [steps], >= 1 (the default time limit).
    """

    oscillation: float = 1.0
    acceleration: float = 0.1
    effort: float = 0.2
    deadband: float = 0.25
    cap: float = 3.0
    accel_ref_g: float = 1.0
    failure_penalty: float | None = None
    failure_horizon: int = 1000

    def __post_init__(self) -> None:
        for name in ("oscillation", "acceleration", "effort", "deadband"):
            _check_real(f"RewardWeights.{name}", getattr(self, name), 0.0, 1e6, "-")
        _check_real("RewardWeights.cap", self.cap, 0.0, 1e6, "-", lo_strict=True)
        if not self.cap > self.deadband:
            raise ValueError(f"RewardWeights.cap = {self.cap!r} must exceed deadband = {self.deadband!r}")
        _check_real("RewardWeights.accel_ref_g", self.accel_ref_g, 0.0, 1e6, "g", lo_strict=True)
        if self.failure_penalty is not None:
            _check_real("RewardWeights.failure_penalty", self.failure_penalty, 0.0, 1e12, "-")
        if isinstance(self.failure_horizon, (int, np.integer)) and self.failure_horizon > 10**9:
            raise ValueError(f"RewardWeights.failure_horizon = {self.failure_horizon!r} must be <= 1e9")
        if isinstance(self.failure_horizon, bool) or not isinstance(self.failure_horizon, (int, np.integer)) \
                or self.failure_horizon < 1:
            raise ValueError(f"RewardWeights.failure_horizon = {self.failure_horizon!r} must be an integer >= 1")

    @property
    def total(self) -> float:
        """Sum of the three term weights: the per-step reward lies in [-total, 0]."""
        return float(self.oscillation + self.acceleration + self.effort)

    @classmethod
    def from_any(cls, value: RewardWeights | Mapping[str, Any] | None) -> RewardWeights:
        """A RewardWeights from itself, a mapping of its fields (e.g. from YAML) or None."""
        return _dataclass_from_any(cls, value, "reward")


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the Gaussian sensor noise in ``observation_mode="sensor"``.

    Parameters
    ----------
    hub_accel_g : float
        Hub lateral acceleration noise [g], >= 0.
    theta_rad : float
        Swivel angle noise [rad], >= 0.
    theta_dot_radps : float
        Swivel rate noise [rad/s], >= 0.
    """

    hub_accel_g: float = 0.0
    theta_rad: float = 0.0
    theta_dot_radps: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            _check_real(f"SensorNoise.{f.name}", getattr(self, f.name), 0.0, 1e6, "")

    @classmethod
    def from_any(cls, value: SensorNoise | Mapping[str, Any] | None) -> SensorNoise:
        """A SensorNoise from itself, a mapping of its fields, or None (noise-free)."""
        return _dataclass_from_any(cls, value, "sensor_noise")


_DC = TypeVar("_DC")


def _dataclass_from_any(cls: type[_DC], value: Any, arg: str) -> _DC:
    """``cls`` from an instance, a mapping of its fields (unknown keys are errors) or None."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        bad = sorted(set(value) - names)
        if bad:
            raise ValueError(f"unknown {arg} field(s) {bad}: allowed {sorted(names)}")
        return cls(**dict(value))
    raise ValueError(f"{arg} = {value!r} must be a {cls.__name__}, a mapping of its fields, or None")


def _check_real(name: str, value: Any, lo: float, hi: float, unit: str, *, lo_strict: bool = False,
                hi_strict: bool = False) -> float:
    """float(value) if it is a real number in the range, else ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} = {value!r} must be a real number")
    v = float(value)
    lo_ok = v > lo if lo_strict else v >= lo
    hi_ok = v < hi if hi_strict else v <= hi
    if math.isnan(v) or not (lo_ok and hi_ok):
        rng = f"{'(' if lo_strict else '['}{lo:g}, {hi:g}{')' if hi_strict else ']'}"
        raise ValueError(f"{name} = {value!r} {unit} is out of range: must be in {rng}".replace("  ", " "))
    return v


def _check_range(name: str, value: Any, lo: float, hi: float, unit: str, *,
                 positive: bool = False) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} must be a pair (low, high)") from None
    a = _check_real(f"{name}[0]", a, lo, hi, unit, lo_strict=positive)
    b = _check_real(f"{name}[1]", b, lo, hi, unit, lo_strict=positive)
    if a > b:
        raise ValueError(f"{name} = {value!r}: low must be <= high")
    return a, b


def resolve_params(value: NLGParams | str | Mapping[str, Any] | None, base: NLGParams | None = None) -> NLGParams:
    """Parameters from an NLGParams, a preset name, a mapping of field overrides (applied
    to ``base``, default the baseline preset) or None (``base``)."""
    base = preset("baseline") if base is None else base
    if value is None:
        return base
    if isinstance(value, NLGParams):
        return value
    if isinstance(value, str):
        return preset(value)
    if isinstance(value, Mapping):
        overrides = dict(value)
        if "preset" in overrides:
            base = preset(str(overrides.pop("preset")))
        names = {f.name for f in fields(NLGParams)}
        bad = sorted(set(overrides) - names)
        if bad:
            raise ValueError(f"unknown NLGParams field(s) {bad}: allowed {sorted(names)} (and 'preset')")
        try:
            return base.replace(**overrides)
        except TypeError as e:  # NLGParams raises TypeError for a non-number
            raise ValueError(str(e)) from None
    raise ValueError(f"params = {value!r} must be an NLGParams, a preset name, a mapping of fields, or None")


SpeedProfile = str | Callable[[float], float] | tuple[Sequence[float], Sequence[float]] | None


# ---------------------------------------------------------------------------- the core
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


class NLGShimmyCore:
    """B episodes of ``NLGShimmy-v0`` advanced together (see the module docstring).

    The constructor arguments are those of :class:`~shimmy_env.envs.nlg_env.NLGShimmyEnv`
    (documented there) plus ``num_envs``.

    Attributes
    ----------
    num_envs : int
    codec : ObservationCodec
    c_min, c_max : float
        Damper range [N m s/rad].
    control_period_s, substep_s : float
        Control period and integrator substep [s]; ``n_sub`` substeps per step.
    observation_space, action_space : gymnasium.spaces.Box
        Spaces of one env.
    rngs : list of numpy.random.Generator
        Per-env generators (set by :meth:`seed_rows`).
    """

    def __init__(
        self,
        num_envs: int = 1,
        *,
        params: NLGParams | str | Mapping[str, Any] | None = None,
        c_min: float = 0.0,
        c_max: float = 200.0,
        control_period_s: float = 2e-3,
        dtau: float = DEFAULT_DTAU,
        actuator_tau_s: float = 0.0,
        rate_limit: float = math.inf,
        observation_mode: str = "state",
        sensor_noise: SensorNoise | Mapping[str, Any] | None = None,
        reward: RewardWeights | Mapping[str, Any] | None = None,
        speed_range_kmh: tuple[float, float] = (10.0, 300.0),
        free_play_range_rad: tuple[float, float] = (5e-4, 1e-2),
        ic_scale_range: tuple[float, float] = (0.05, 5.0),
        random_ic_sign: bool = True,
        speed_profile: SpeedProfile = None,
        profile_accel_mps2: float | None = None,
        max_speed_kmh: float = 400.0,
        theta_limit_rad: float = 0.5,
        y_limit_m: float | None = None,
        disturbance_rate_hz: float = 0.0,
        disturbance_y_dot_mps: float = 0.05,
        disturbance_theta_dot_radps: float = 0.5,
        profile_steps: int = 1000,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r} must be an integer >= 1")
        B = self.num_envs = int(num_envs)
        self.base_params = resolve_params(params)
        p = self.base_params
        self.c_min = _check_real("c_min", c_min, 0.0, 1e7, "N m s/rad")
        self.c_max = _check_real("c_max", c_max, 0.0, 1e7, "N m s/rad", lo_strict=True)
        if not self.c_max > self.c_min:
            raise ValueError(f"c_max = {c_max!r} must exceed c_min = {c_min!r} N m s/rad")
        self.control_period_s = _check_real("control_period_s", control_period_s, 0.0, 1.0, "s", lo_strict=True)
        self.dtau = _check_real("dtau", dtau, 0.0, 1.0, "", lo_strict=True)
        # Substep: the paper's step dtau / omega_s, shortened so a whole number of
        # substeps fills the control period (h <= paper's step).
        h_max = self.dtau / p.omega_s
        self.n_sub = max(1, int(math.ceil(self.control_period_s / h_max - 1e-9)))
        if self.n_sub > 100_000:
            raise ValueError(f"control_period_s = {control_period_s!r} s needs {self.n_sub} substeps (> 100000)")
        self.substep_s = self.control_period_s / self.n_sub
        self.actuator_tau_s = _check_real("actuator_tau_s", actuator_tau_s, 0.0, 1e3, "s")
        self.rate_limit = _check_real("rate_limit", rate_limit, 0.0, math.inf, "N m s/rad per s", lo_strict=True)
        if observation_mode not in ("state", "sensor"):
            raise ValueError(f"observation_mode = {observation_mode!r} must be 'state' or 'sensor'")
        self.observation_mode = observation_mode
        self.sensor_noise = SensorNoise.from_any(sensor_noise)
        self.reward_weights = RewardWeights.from_any(reward)
        self.max_speed_kmh = _check_real("max_speed_kmh", max_speed_kmh, 0.0, 2000.0, "km/h", lo_strict=True)
        self.speed_range_kmh = _check_range("speed_range_kmh", speed_range_kmh, 0.0, self.max_speed_kmh, "km/h")
        self.theta_limit_rad = _check_real("theta_limit_rad", theta_limit_rad, 1e-4, 1.0, "rad")
        self.free_play_range_rad = _check_range("free_play_range_rad", free_play_range_rad, 0.0,
                                                0.5 * self.theta_limit_rad, "rad", positive=True)
        self.ic_scale_range = _check_range("ic_scale_range", ic_scale_range, 0.0, 1e3, "", positive=True)
        if not isinstance(random_ic_sign, (bool, np.bool_)):
            raise ValueError(f"random_ic_sign = {random_ic_sign!r} must be a bool")
        self.random_ic_sign = bool(random_ic_sign)
        self.y_limit_m = (p.L * self.theta_limit_rad if y_limit_m is None
                          else _check_real("y_limit_m", y_limit_m, 0.0, 10.0, "m", lo_strict=True))
        self.disturbance_rate_hz = _check_real("disturbance_rate_hz", disturbance_rate_hz, 0.0, 1e4, "Hz")
        self.disturbance_y_dot_mps = _check_real("disturbance_y_dot_mps", disturbance_y_dot_mps, 0.0, 100.0, "m/s")
        self.disturbance_theta_dot_radps = _check_real("disturbance_theta_dot_radps", disturbance_theta_dot_radps,
                                                       0.0, 1000.0, "rad/s")
        if isinstance(profile_steps, bool) or not isinstance(profile_steps, (int, np.integer)) \
                or not 1 <= profile_steps <= 10_000_000:
            raise ValueError(f"profile_steps = {profile_steps!r} must be an integer in [1, 1e7]")
        self.profile_steps = int(profile_steps)
        self.profile_accel_mps2 = (None if profile_accel_mps2 is None else
                                   _check_real("profile_accel_mps2", profile_accel_mps2, 0.0, 1e4, "m/s^2"))
        self.speed_profile = speed_profile
        if speed_profile is not None:  # validate now (raises ValueError on a bad spec)
            self._profile(speed_profile, 0.5 * sum(self.speed_range_kmh) * KMH, profile_accel_mps2)

        self.codec = ObservationCodec(L=p.L, c_max=self.c_max, theta_max=self.theta_limit_rad)
        self._v_obs_max = self.max_speed_kmh * KMH / self.codec.V_ref
        if observation_mode == "state":
            n_obs = len(STATE_OBS_NAMES)
        else:
            n_obs = len(SENSOR_OBS_NAMES)
        low = -np.ones(n_obs, dtype=np.float32)
        high = np.ones(n_obs, dtype=np.float32)
        low[-2:] = 0.0
        high[-2] = np.float32(self._v_obs_max)
        self.n_obs = n_obs
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

        self._cfg = self._build_cfg()
        self._base_coef = pack_coefficients(p)[0]
        self._base_ic = paper_initial_state(p)
        # state of the batch
        self.x = np.zeros((B, 5))
        self.coef = np.repeat(self._base_coef[None], B, axis=0)
        self.V = np.zeros((B, 1))
        self.csh = np.full((B, 1), self.c_min)
        # one row per quantity, contiguous over envs; the kernels get the padded base (rows
        # 8 floats longer than B: rows exactly 4 KiB apart would alias in the L1 cache, and a
        # C-contiguous array lets the compiler vectorise over envs), users the (_N_E, B) view
        self._E_full = np.zeros((_N_E, _padded(B)))
        self.E = self._E_full[:, :B]
        self.E[_E_THREF] = 1.0
        self.E[_E_L] = p.L
        self.E[_E_CAPP] = self.c_min
        self.stats = np.zeros((B, 1, 5))
        self.acc = np.zeros((B, 2))
        self.fail = np.full(B, -1, dtype=np.int64)
        self._prof = np.zeros((B, 1))
        self._obs = np.zeros((B, n_obs), dtype=np.float32)
        self.episode_params: list[NLGParams | None] = [None] * B  # None: base_params
        self._params_cache: dict[int, NLGParams] = {}
        self.rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(B)]
        self.ic_scale = np.zeros(B)
        self.started = False
        self._obs_size = B * n_obs
        self._flags_shape = (2, B)
        self._out_shape = (N_OUT, _padded(B))
        self._last_out: Any = None
        self._last_base: Any = None
        # large batches: the whole step in one threaded kernel (see _step_fused); smaller
        # ones: the pre-step, the bound physics call and the post-step kernels
        self.fused = B >= FUSED_MIN_BATCH
        if self.fused:
            # per block: the physics' work array, then the observation encoder's scratch
            self._block_work = block_work(B, extra=_post_work_len(BK))
        else:
            post = _post_step_parallel if B >= POST_PARALLEL_MIN_BATCH else _post_step
            self._post = _compiled(post, self._cfg, self._E_full, self.x, self.stats, self.acc, self.fail,
                                   np.empty(B * n_obs, dtype=np.float32), self._new_out_full(), self.new_flags())
            self._post_args = (self._cfg, self._E_full, self.x, self.stats, self.acc, self.fail)
            # the physics call as a zero-argument callable, so that step() makes a single call
            self._adv = _physics_stepper(self.x, self.coef, self.V, self.csh, self.substep_s, self.n_sub,
                                         self.stats, self.acc, self.fail, self.theta_limit_rad, self.y_limit_m)
        self._set_pre_args()

    # ------------------------------------------------------------------ config vector
    def _build_cfg(self) -> NDArray[np.float64]:
        cfg = np.zeros(_N_CFG)
        T = self.control_period_s
        rw = self.reward_weights
        cfg[_C_CMIN] = self.c_min
        cfg[_C_CMAX] = self.c_max
        cfg[_C_ALPHA] = 1.0 if self.actuator_tau_s == 0.0 else -math.expm1(-T / self.actuator_tau_s)
        cfg[_C_MAXDC] = self.rate_limit * T if math.isfinite(self.rate_limit) else 1e300
        cfg[_C_T] = T
        cfg[_C_PDIST] = -math.expm1(-self.disturbance_rate_hz * T)
        cfg[_C_SYD] = self.disturbance_y_dot_mps
        cfg[_C_STD] = self.disturbance_theta_dot_radps
        cfg[_C_WOSC] = rw.oscillation
        cfg[_C_WACC] = rw.acceleration
        cfg[_C_WEFF] = rw.effort
        cfg[_C_DEAD] = rw.deadband
        cfg[_C_CAP] = rw.cap
        cfg[_C_AREF] = rw.accel_ref_g
        cfg[_C_PEN] = -1.0 if rw.failure_penalty is None else rw.failure_penalty
        cfg[_C_HOR] = rw.failure_horizon
        cfg[_C_NACC] = self.sensor_noise.hub_accel_g * G0
        cfg[_C_NTH] = self.sensor_noise.theta_rad
        cfg[_C_NTD] = self.sensor_noise.theta_dot_radps
        cfg[_C_VREF] = self.codec.V_ref
        cfg[_C_VOBS] = self._v_obs_max
        cfg[_C_MODE] = 0.0 if self.observation_mode == "state" else 1.0
        sc = self.codec.scales()
        for i, ch in enumerate(_CODEC_CH):
            x0, xm = sc[ch]
            cfg[_C_X0 + i] = x0
            cfg[_C_X0 + 6 + i] = math.asinh(xm / x0)
        return cfg

    # ------------------------------------------------------------------ seeding / reset
    def seed_rows(self, rows: Sequence[int], seeds: Sequence[int | None]) -> None:
        """Give env ``rows[j]`` a fresh generator seeded ``seeds[j]`` (None: OS entropy),
        exactly as :meth:`gymnasium.Env.reset` seeds ``np_random``."""
        from gymnasium.utils import seeding

        for i, s in zip(rows, seeds):
            self.rngs[i] = seeding.np_random(s)[0]

    def _profile(self, spec: SpeedProfile, v0: float, accel: float | None) -> NDArray[np.float64] | None:
        """Speeds [m/s] at the start of steps 0 .. profile_steps-1, or None (constant)."""
        if spec is None or (isinstance(spec, str) and spec == "constant"):
            return None
        t = np.arange(self.profile_steps) * self.control_period_s
        vmax = self.max_speed_kmh * KMH
        if isinstance(spec, str):
            if spec == "takeoff":  # takeoff roll: constant acceleration up to the range top
                a = 2.5 if accel is None else accel
                v_top = max(self.speed_range_kmh[1] * KMH, v0)
                return np.minimum(v0 + a * t, v_top)
            if spec == "landing":  # landing rollout: constant deceleration down to rest
                a = 3.0 if accel is None else accel
                return np.maximum(v0 - a * t, 0.0)
            raise ValueError(f"speed_profile = {spec!r}: named profiles are {SPEED_PROFILES}")
        if callable(spec):
            try:
                v = np.array([float(spec(float(tk))) for tk in t]) * KMH
            except (TypeError, ValueError) as e:
                raise ValueError(f"speed_profile callable failed: {e}") from None
        else:
            try:
                ts, vs = (np.asarray(a_, dtype=float) for a_ in spec)  # type: ignore[misc]
            except (TypeError, ValueError):
                raise ValueError(
                    f"speed_profile = {spec!r} must be a name {SPEED_PROFILES}, a callable t [s] -> "
                    "V [km/h], or a table (times_s, speeds_kmh)") from None
            if ts.ndim != 1 or ts.shape != vs.shape or ts.size < 1 or not np.all(np.isfinite(ts)) \
                    or np.any(np.diff(ts) <= 0):
                raise ValueError("speed_profile table needs 1-D times_s (finite, strictly increasing) and "
                                 f"speeds_kmh of the same length; got shapes {ts.shape}, {vs.shape}")
            v = np.interp(t, ts, vs) * KMH
        bad = ~np.isfinite(v) | (v < 0) | (v > vmax * (1 + 1e-12))
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(f"speed_profile gives V = {v[i] / KMH!r} km/h at t = {t[i]:g} s: "
                             f"must be in [0, {self.max_speed_kmh:g}]")
        return v

    def _option_array(self, options: Mapping[str, Any], name: str, n: int, lo: float, hi: float,
                      unit: str) -> NDArray[np.float64] | None:
        if name not in options or options[name] is None:
            return None
        arr = np.asarray(options[name], dtype=float) if not isinstance(options[name], bool) else None
        if arr is None or arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
            raise ValueError(f"options[{name!r}] = {options[name]!r} must be a number or {n} numbers")
        arr = np.broadcast_to(arr, (n,)).astype(float)
        bad = ~np.isfinite(arr) | (arr < lo) | (arr > hi)
        if np.any(bad):
            raise ValueError(f"options[{name!r}] = {arr[bad][0]!r} {unit} is out of range: must be in "
                             f"[{lo:g}, {hi:g}]")
        return arr

    def reset_rows(self, rows: NDArray[np.intp] | Sequence[int], options: Mapping[str, Any] | None = None
                   ) -> NDArray[np.float32]:
        """Start new episodes in envs ``rows``; returns their observations (n, n_obs).

        Draws ``rng.random(5)`` from each env's generator (speed, free play, IC scale, IC
        sign, noise key), then applies ``options`` (see the env docstring).
        """
        rows = np.asarray(rows, dtype=np.intp)
        n = rows.size
        if options is None:
            options = {}
        elif not isinstance(options, Mapping):
            raise ValueError(f"options = {options!r} must be a dict")
        elif options:
            bad = sorted(set(options) - set(OPTION_KEYS) - {"reset_mask"})
            if bad:
                raise ValueError(f"unknown reset option(s) {bad}: allowed {list(OPTION_KEYS)}")
        U = np.empty((n, 5))
        for j, i in enumerate(rows.tolist()):
            U[j] = self.rngs[i].random(5)
        lo, hi = self.speed_range_kmh
        speed_kmh = lo + U[:, 0] * (hi - lo)
        f0, f1 = self.free_play_range_rad
        fp = np.exp(math.log(f0) + U[:, 1] * (math.log(f1) - math.log(f0)))
        s0, s1 = self.ic_scale_range
        scale = np.exp(math.log(s0) + U[:, 2] * (math.log(s1) - math.log(s0)))
        if self.random_ic_sign:
            scale = np.where(U[:, 3] < 0.5, -scale, scale)
        key = np.floor(U[:, 4] * 9007199254740992.0)  # 53-bit integer

        # options
        ep_params: NLGParams | None = None
        if options:
            v = self._option_array(options, "speed_kmh", n, 0.0, self.max_speed_kmh, "km/h")
            if v is not None:
                speed_kmh = v
            v = self._option_array(options, "free_play_rad", n, 0.0, 0.5 * self.theta_limit_rad, "rad")
            if v is not None:
                fp = v
            v = self._option_array(options, "ic_scale", n, -1e3, 1e3, "")
            if v is not None:
                scale = v
            if options.get("params") is not None:
                ep_params = resolve_params(options["params"], self.base_params)
        coef_rows = self._base_coef[None] if ep_params is None else pack_coefficients(ep_params)
        ic = self._base_ic if ep_params is None else paper_initial_state(ep_params)
        x0 = scale[:, None] * ic[None]
        if options.get("initial_state") is not None:
            x0 = self._initial_state(options["initial_state"], n)
            scale = np.full(n, np.nan)
        c0 = np.full(n, self.c_min)
        c_opt = self._option_array(options, "c_sh_init", n, self.c_min, self.c_max, "N m s/rad")
        if c_opt is not None:
            c0 = c_opt
        profile_spec = options.get("speed_profile", self.speed_profile) if options else self.speed_profile
        accel = options.get("profile_accel_mps2", self.profile_accel_mps2) if options else self.profile_accel_mps2
        if accel is not None:
            accel = _check_real("profile_accel_mps2", accel, 0.0, 1e4, "m/s^2")
        V0 = speed_kmh * KMH
        profiles = None
        if profile_spec is not None and not (isinstance(profile_spec, str) and profile_spec == "constant"):
            profiles = [self._profile(profile_spec, float(v0), accel) for v0 in V0]

        # everything is validated: write the new episodes
        self.x[rows] = x0
        self.coef[rows] = coef_rows
        self.coef[rows, 10] = fp
        self.E[_E_THREF, rows] = np.maximum(fp, THETA_REF_FLOOR)
        self.E[_E_L, rows] = coef_rows[0, 2]
        self.E[_E_CCMD, rows] = c0
        self.E[_E_CAPP, rows] = c0
        self.csh[rows, 0] = c0
        self.E[_E_PROF, rows] = 0.0
        if profiles is not None:
            if self._prof.shape[1] != self.profile_steps:
                self._prof = np.zeros((self.num_envs, self.profile_steps))
                self._set_pre_args()
            for j, i in enumerate(rows.tolist()):
                prof = profiles[j]
                assert prof is not None
                self._prof[i] = prof
                V0[j] = prof[0]
            self.E[_E_PROF, rows] = 1.0
        self.V[rows, 0] = V0
        self.E[_E_V, rows] = V0
        self.E[_E_KEY, rows] = key
        self.E[_E_STEP, rows] = 0.0
        self.fail[rows] = -1
        self.stats[rows] = 0.0
        self.ic_scale[rows] = scale
        for i in rows.tolist():
            self.episode_params[i] = ep_params
            self._params_cache.pop(i, None)
        self.acc[rows] = equilibrium_accel(self.x[rows], self.coef[rows], self.V[rows, 0], self.csh[rows, 0])
        _encode_obs(self._cfg, self._E_full, self.x, self.acc, self._obs, rows, 0, 0, np.empty(5 * rows.size))
        self.started = True
        return self._obs[rows]

    def _initial_state(self, value: Any, n: int) -> NDArray[np.float64]:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            arr = np.zeros(0)
        if arr.shape not in ((5,), (n, 5)) or not np.all(np.isfinite(arr)):
            raise ValueError(f"options['initial_state'] = {value!r} must be 5 finite numbers "
                             "[y (m), theta (rad), y' (m/s), theta' (rad/s), Delta (m)]"
                             + (f" or an array ({n}, 5)" if n > 1 else ""))
        arr = np.broadcast_to(arr, (n, 5))
        if np.any(np.abs(arr[:, 1]) >= self.theta_limit_rad) or np.any(np.abs(arr[:, 0]) >= self.y_limit_m) \
                or np.any(np.abs(arr) > 1e6):
            raise ValueError(f"options['initial_state'] = {value!r} is out of range: need |theta| < "
                             f"{self.theta_limit_rad:g} rad, |y| < {self.y_limit_m:g} m, all |x| <= 1e6")
        return arr.copy()

    def reset_info(self, rows: NDArray[np.intp] | Sequence[int]) -> dict[str, NDArray[np.float64]]:
        """What was drawn for envs ``rows`` at their last reset (arrays)."""
        rows = np.asarray(rows, dtype=np.intp)
        return {
            "speed_kmh": self.V[rows, 0] / KMH,
            "free_play_rad": self.coef[rows, 10].copy(),
            "ic_scale": self.ic_scale[rows].copy(),
            "C_Sh": self.csh[rows, 0].copy(),
        }

    def fill_reset_out(self, rows: NDArray[np.intp], out: NDArray[np.float64]) -> None:
        """Output rows for envs just (auto)reset: zero reward and terms, current C_Sh, speed."""
        out[:, rows] = 0.0
        c = self.E[_E_CAPP, rows]
        out[_O_INFO + 0, rows] = c
        out[_O_INFO + 1, rows] = self.E[_E_CCMD, rows]
        out[_O_INFO + 2, rows] = c * self.x[rows, 3]
        out[_O_INFO + 7, rows] = self.E[_E_V, rows] * 3.6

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
            Row 0 reward, row 1 terminated (1.0 / 0.0), then :data:`INFO_KEYS` and
            :data:`REWARD_TERM_KEYS`.
        flags : ndarray (2, B) bool
            Row 0 terminated, row 1 truncated (steps >= :attr:`time_limit`, if set).
        n_done : int
            Number of envs whose episode ended in this step.
        """
        if self.fused:
            return self._step_fused(action, out, flags)
        pre = self._pre_by_dtype.get(action.dtype) if type(action) is np.ndarray else None
        if pre is None or action.ndim != 1:
            action = self._as_action(action)
            pre = self._pre_by_dtype.get(action.dtype, _pre_step)
        if action.shape[0] != self.num_envs:
            self._wrong_size(action)
        if pre(action, *self._pre_args) >= 0:
            self._non_finite(action, int(np.flatnonzero(~np.isfinite(action))[0]))
        self._adv()
        obs, out, full, flags = self._outputs(out, flags)
        n_done = self._post(*self._post_args, obs, full, flags)
        return obs, out, flags, n_done

    def _step_fused(self, action: Any, out: NDArray[np.float64] | None, flags: NDArray[np.bool_] | None
                    ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], int]:
        """:meth:`step` through :func:`_step_fused` (one compiled call)."""
        fn = None
        if type(action) is np.ndarray:
            if action.ndim != 1:  # e.g. (B, 1): a view, no copy
                action = action.reshape(-1)
            fn = self._fused_by_dtype.get(action.dtype)
        if fn is None:
            action = self._as_action(action)
            fn = self._fused_entry(action.dtype)
        if action.shape[0] != self.num_envs:
            self._wrong_size(action)
        obs, out, full, flags = self._outputs(out, flags)
        n_done = fn(action, *self._fused_args, obs, full, flags)
        if n_done < 0:
            self._non_finite(action, -1 - n_done)
        return obs, out, flags, n_done

    def _outputs(self, out: NDArray[np.float64] | None, flags: NDArray[np.bool_] | None
                 ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """A step's fresh observation array, ``out`` (given or new) with the padded base the
        kernels fill, and ``flags`` (given or new)."""
        if out is None:
            full = self._new_out_full()
            out = full[:, : self.num_envs]
        else:
            full = self._out_base(out)
        if flags is None:
            flags = np.empty(self._flags_shape, np.bool_)
        return np.empty(self._obs_size, _F32), out, full, flags

    def _wrong_size(self, action: NDArray[np.floating]) -> NoReturn:
        raise ValueError(f"action has {action.shape[0]} values; expected {self.num_envs} (shape "
                         f"({self.num_envs}, 1))")

    @staticmethod
    def _non_finite(action: NDArray[np.floating], bad: int) -> NoReturn:
        raise ValueError(f"action[{bad}] = {action[bad]!r} is not finite: actions must be real numbers "
                         "in [-1, 1] (finite out-of-range values are clipped)")

    def _fused_entry(self, dtype: np.dtype[Any]) -> Any:
        """Compiled entry point of :func:`_step_fused` for 1-D actions of ``dtype`` (compiled
        on first use: float32 for most agents, float64 for controllers and numpy users)."""
        fn = self._fused_by_dtype.get(dtype)
        if fn is None:
            nbt = nbtypes.float32 if dtype == _F32 else nbtypes.float64
            sig = ((nbtypes.Array(nbt, 1, "A"),) + tuple(nb.typeof(a) for a in self._fused_args)
                   + (nb.typeof(np.empty(1, _F32)), nb.typeof(self._new_out_full()), nb.typeof(self.new_flags())))
            try:
                _step_fused.compile(sig)
                fn = _step_fused.overloads[sig].entry_point
            except Exception:  # pragma: no cover - numba internals changed
                fn = _step_fused
            self._fused_by_dtype[dtype] = fn
        return fn

    def new_flags(self) -> NDArray[np.bool_]:
        """An uninitialised (2, B) bool array for :meth:`step`."""
        return np.empty(self._flags_shape, dtype=np.bool_)

    @property
    def time_limit(self) -> int:
        """Steps after which :meth:`step` flags truncation (0: never; the single env
        leaves truncation to Gymnasium's TimeLimit wrapper)."""
        return int(self._cfg[_C_TLIM])

    @time_limit.setter
    def time_limit(self, steps: int) -> None:
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise ValueError(f"time_limit = {steps!r} must be an integer >= 0")
        self._cfg[_C_TLIM] = float(steps)

    def _as_action(self, action: Any) -> NDArray[np.floating]:
        try:
            a = np.asarray(action)
            if a.dtype.kind not in "fiu":
                raise TypeError
            if a.dtype not in (_F32, _F64):  # ints, float16, longdouble, non-native byte order
                a = a.astype(np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action = {action!r} must be {self.num_envs} real number(s)") from None
        return a.reshape(-1)

    def _set_pre_args(self) -> None:
        self._pre_args = (self._cfg, self._E_full, self._prof, self.x, self.V, self.csh)
        if self.fused:
            self._fused_args = self._pre_args + (
                self.coef, float(self.substep_s), int(self.n_sub), self.stats, self.acc, self.fail,
                float(self.theta_limit_rad), float(self.y_limit_m), self._block_work)
            self._fused_by_dtype: dict[np.dtype[Any], Any] = {}
            return
        # compiled entry points for 1-D float32 / float64 actions of any layout ('A')
        rest = tuple(nb.typeof(a) for a in self._pre_args)
        self._pre_by_dtype = {}
        for dt, nbt in ((_F32, nbtypes.float32), (_F64, nbtypes.float64)):
            sig = (nbtypes.Array(nbt, 1, "A"),) + rest
            try:
                _pre_step.compile(sig)
                self._pre_by_dtype[dt] = _pre_step.overloads[sig].entry_point
            except Exception:  # pragma: no cover - numba internals changed
                self._pre_by_dtype[dt] = _pre_step

    def new_out(self) -> NDArray[np.float64]:
        """An uninitialised (N_OUT, B) output array for :meth:`step`.

        Its rows are contiguous but padded apart: with B a multiple of 512, rows exactly
        4 KiB apart alias in the L1 cache and make the kernel's 16 row streams ~10x slower.
        It is a view of a C-contiguous (N_OUT, B + 8) array, which is what the kernels fill.
        """
        return self._new_out_full()[:, : self.num_envs]

    def _new_out_full(self) -> NDArray[np.float64]:
        return np.empty(self._out_shape)

    def _out_base(self, out: NDArray[np.float64]) -> NDArray[np.float64]:
        """The padded C-contiguous array behind an ``out`` from :meth:`new_out`."""
        if out is self._last_out:  # the single env passes the same buffer every step
            return self._last_base
        base = out.base
        if (type(base) is not np.ndarray or base.shape != self._out_shape or base.dtype != np.float64
                or not base.flags.c_contiguous or out.shape != (N_OUT, self.num_envs)
                or out.ctypes.data != base.ctypes.data):
            raise ValueError("out must be an array from new_out() (a view of a padded buffer)")
        self._last_out, self._last_base = out, base
        return base

    # ------------------------------------------------------------------ views
    @property
    def steps(self) -> NDArray[np.float64]:
        """Steps taken in each env's current episode (a float view; exact integers)."""
        return self.E[_E_STEP]

    def params_of(self, i: int) -> NLGParams:
        """NLGParams of env i's current episode (theta_fp = its free play); cached per episode."""
        cached = self._params_cache.get(i)
        if cached is None:
            base = self.episode_params[i] or self.base_params
            cached = self._params_cache[i] = base.replace(theta_fp=float(self.coef[i, 10]))
        return cached

    def c_applied(self) -> NDArray[np.float64]:
        """Applied damper coefficients [N m s/rad] (copy)."""
        return self.csh[:, 0].copy()
