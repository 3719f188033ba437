"""Simulation front ends: one run, a batch of runs, and (V, theta_fp, C_Sh) sweeps.

All three call the same integrator (:func:`shimmy_env.physics.windows.run_windows`)
over a leading batch axis.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .analysis import G0, max_growth_rate
from .layout import (
    A_THETA,
    A_Y,
    C_THETA_FP,
    N_REC,
    N_STATE,
    N_STATS,
    R_DELTA,
    R_HUB,
    R_THETA,
    R_THETADOT,
    R_Y,
    R_YDOT,
    REC_NAMES,
    STATE_NAMES,
)
from .model import _hub, pack_coefficients, paper_initial_state
from .params import NLGParams
from .results import BatchResult, SimulationResult, SweepResult
from .windows import equilibrium_accel, run_windows

__all__ = ["simulate", "simulate_batch", "sweep", "DEFAULT_DTAU", "substep"]

#: The paper's nondimensional time step (tau = omega_s t).
DEFAULT_DTAU = 0.01
#: Default statistics window for constant-input runs [s].
DEFAULT_WINDOW_S = 0.05

Schedule = float | ArrayLike | Callable[[float], float]
#: Progress callback: ``progress(done_s, total_s)`` in simulated seconds.
ProgressFn = Callable[[float, float], None]


def substep(params: NLGParams, dt: float | None = None, dtau: float = DEFAULT_DTAU) -> float:
    """The integrator substep [s]: ``dt`` if given, else ``dtau / omega_s``."""
    if dt is not None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r} s must be a finite number > 0")
        return float(dt)
    if not (math.isfinite(dtau) and 0 < dtau <= 1.0):
        raise ValueError(f"dtau = {dtau!r} must be in (0, 1]")
    return float(dtau) / params.omega_s


def _check_positive(name: str, value: float, unit: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r} {unit} must be a finite number > 0")
    return value


def _schedule(name: str, sched: Schedule, n_win: int, win_s: float, low: float, unit: str) -> NDArray[np.float64]:
    """Values held over each window: a constant, a callable of the window start time [s],
    or an array with one value per window."""
    if callable(sched):
        vals = np.array([float(sched(w * win_s)) for w in range(n_win)])
    else:
        arr = np.asarray(sched, dtype=float)
        if arr.ndim == 0:
            vals = np.full(n_win, float(arr))
        elif arr.shape == (n_win,):
            vals = arr.copy()
        else:
            raise ValueError(
                f"{name} schedule has shape {arr.shape}; expected a scalar, a callable of t, "
                f"or one value per hold window ({n_win},)"
            )
    bad = ~np.isfinite(vals) | (vals < low)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(f"{name} = {vals[i]!r} {unit} at t = {i * win_s:g} s is out of range: must be >= {low:g}")
    return vals


def simulate_batch(
    params: NLGParams | Sequence[NLGParams],
    V: ArrayLike,
    t_end: float,
    *,
    C_Sh: ArrayLike | None = None,
    theta_fp: ArrayLike | None = None,
    initial_state: ArrayLike | None = None,
    dt: float | None = None,
    dtau: float = DEFAULT_DTAU,
    window_s: float = DEFAULT_WINDOW_S,
    record_tail_s: float = 1.0,
    record_every: int = 4,
    theta_limit: float = 0.5,
    y_limit: float = 1.0,
    progress: ProgressFn | None = None,
) -> BatchResult:
    """Run a batch of constant-speed, constant-damper simulations in one kernel call.

    Parameters
    ----------
    params : NLGParams or sequence of B NLGParams
        One set broadcast to every run, or one per run (same substep: the first set's
        omega_s fixes ``dtau``).
    V : array_like, shape () or (B,)
        Forward speeds [m/s], >= 0.
    t_end : float
        Simulated time [s] (rounded up to whole windows).
    C_Sh, theta_fp : array_like, shape () or (B,), optional
        Damper [N m s/rad] and free play [rad] per run; default from ``params``.
    initial_state : array_like, shape (5,) or (B, 5), optional
        ``[y, theta, y', theta', Delta]`` (SI); default the paper's IC.
    dt, dtau : float
        Substep [s], or nondimensional step (default 0.01, the paper's).
    window_s : float
        Statistics window [s].
    record_tail_s : float
        Length of the recorded tail [s] (for frequencies); 0 records nothing.
    record_every : int
        Record every n-th substep of the tail.
    theta_limit, y_limit : float
        State bounds [rad], [m], finite and > 0; a run that leaves them stops
        (``fail_step``).
    progress : callable, optional
        Called as ``progress(done_s, total_s)`` after each of ~50 chunks of simulated time
        (the CLI passes a tqdm bar; the physics itself shows nothing).
    """
    plist = [params] if isinstance(params, NLGParams) else list(params)
    if not plist:
        raise ValueError("params is empty")
    p0 = plist[0]
    V_arr = np.atleast_1d(np.asarray(V, dtype=float))
    B = max(len(plist), V_arr.size,
            np.size(C_Sh) if C_Sh is not None else 1, np.size(theta_fp) if theta_fp is not None else 1)
    if len(plist) not in (1, B):
        raise ValueError(f"got {len(plist)} parameter sets for a batch of {B}")
    coef = pack_coefficients(plist)
    if coef.shape[0] == 1 and B > 1:
        coef = np.repeat(coef, B, axis=0)

    def per_run(
        name: str, val: ArrayLike | None, default: NDArray[np.float64], low: float, unit: str
    ) -> NDArray[np.float64]:
        arr = default if val is None else np.asarray(val, dtype=float)
        arr = np.broadcast_to(np.atleast_1d(arr), (B,)).astype(float)
        bad = ~np.isfinite(arr) | (arr < low)
        if np.any(bad):
            raise ValueError(f"{name} = {arr[bad][0]!r} {unit} is out of range: must be finite and >= {low:g}")
        return arr

    V_arr = per_run("V", V_arr, V_arr, 0.0, "m/s")
    c_arr = per_run("C_Sh", C_Sh, np.array([p.C_Sh for p in plist]), 0.0, "N m s/rad")
    fp_arr = per_run("theta_fp", theta_fp, coef[:, C_THETA_FP].copy(), 0.0, "rad")
    coef[:, C_THETA_FP] = fp_arr
    t_end = _check_positive("t_end", t_end, "s")
    window_s = _check_positive("window_s", window_s, "s")
    if record_every < 1:
        raise ValueError(f"record_every = {record_every} must be >= 1")
    h = substep(p0, dt, dtau)
    n_sub = max(1, int(round(window_s / h)))
    win = n_sub * h
    W = max(1, int(math.ceil(t_end / win - 1e-9)))
    if initial_state is None:
        x = np.stack([paper_initial_state(p) for p in plist]) if len(plist) > 1 else paper_initial_state(p0)[None]
        x = np.broadcast_to(x, (B, N_STATE)).copy()
    else:
        x0 = np.asarray(initial_state, dtype=float)
        if x0.shape not in ((N_STATE,), (B, N_STATE)) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial_state must be finite with shape (5,) or ({B}, 5), got {x0.shape}")
        x = np.broadcast_to(x0, (B, N_STATE)).copy()
    x = np.ascontiguousarray(x)

    n_total = W * n_sub
    n_tail = min(n_total, int(round(record_tail_s / h))) if record_tail_s > 0 else 0
    n_rec = n_tail // record_every
    tail_first = n_total - (n_rec - 1) * record_every if n_rec else n_total + 1  # 1-based substep

    stats = np.zeros((B, W, N_STATS))
    rec = np.zeros((B, n_rec, N_REC))
    fail = np.full(B, -1, dtype=np.int64)
    fail_chunk = np.empty(B, dtype=np.int64)
    acc = np.empty((B, 2))
    Vw = np.repeat(V_arr[:, None], W, axis=1)
    Cw = np.repeat(c_arr[:, None], W, axis=1)

    # Run in chunks of windows (state carried in place; each window re-derives its start
    # accelerations, so chunking changes nothing) to show progress and bound memory.
    chunk = W if progress is None else max(1, W // 50)
    w0 = 0
    alive = np.ones(B, dtype=bool)
    while w0 < W:
        w1 = min(W, w0 + chunk)
        k0 = w0 * n_sub  # substeps done before this chunk
        # recorded substeps (1-based within the whole run) that fall in this chunk
        j_lo = 0 if not n_rec else max(0, int(math.ceil((k0 + 1 - tail_first) / record_every)))
        j_hi = 0 if not n_rec else min(n_rec, (w1 * n_sub - tail_first) // record_every + 1)
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        xs = np.ascontiguousarray(x[idx])
        sub_rec = np.zeros((idx.size, max(0, j_hi - j_lo), N_REC))
        sub_stats = np.zeros((idx.size, w1 - w0, N_STATS))
        start_local = tail_first + j_lo * record_every - k0 if j_hi > j_lo else 1
        run_windows(
            xs, np.ascontiguousarray(coef[idx]), np.ascontiguousarray(Vw[idx, w0:w1]),
            np.ascontiguousarray(Cw[idx, w0:w1]), h, n_sub,
            rec=sub_rec if j_hi > j_lo else None, rec_start=start_local, rec_every=record_every,
            stats=sub_stats, acc_out=acc[: idx.size], fail_step=fail_chunk[: idx.size],
            theta_limit=theta_limit, y_limit=y_limit,
        )
        x[idx] = xs
        stats[idx, w0:w1] = sub_stats
        if j_hi > j_lo:
            rec[idx, j_lo:j_hi] = sub_rec
        f = fail_chunk[: idx.size]
        newly = idx[f >= 0]
        fail[newly] = k0 + f[f >= 0]
        alive[newly] = False
        if progress is not None:
            progress(w1 * win, W * win)
        w0 = w1

    window_t = ((np.arange(W) + 1) * win).astype(np.float64)
    tail_t = ((tail_first + np.arange(n_rec) * record_every) * h).astype(np.float64) if n_rec else np.zeros(0)
    # A failed run's records after its failure were never written: keep them out of sight.
    for i in np.flatnonzero(fail >= 0):
        wf = int(fail[i] // n_sub)
        stats[i, wf + 1:] = 0.0
        if n_rec:
            rec[i, tail_t / h > fail[i]] = np.nan
    growth = np.array([
        max_growth_rate(plist[i if len(plist) > 1 else 0], float(V_arr[i]), C_Sh=float(c_arr[i]))
        for i in range(B)
    ])
    return BatchResult(
        dt=h,
        linear_growth_rate=growth,
        window_t=window_t,
        window_stats=stats,
        tail_t=tail_t,
        tail=rec,
        fail_step=fail,
        final_state=x,
        V=V_arr,
        C_Sh=c_arr,
        theta_fp=fp_arr,
    )


def simulate(
    params: NLGParams,
    V: Schedule,
    t_end: float,
    *,
    C_Sh: Schedule | None = None,
    initial_state: ArrayLike | None = None,
    dt: float | None = None,
    dtau: float = DEFAULT_DTAU,
    record_every: int = 1,
    hold_s: float | None = None,
    theta_limit: float = 0.5,
    y_limit: float = 1.0,
) -> SimulationResult:
    """Simulate one run of the free-play NLG model with Newmark-beta.

    Parameters
    ----------
    params : NLGParams
        Model parameters (``params.theta_fp`` is the free play).
    V : float, callable or array
        Forward speed [m/s]: a constant, a function of time ``V(t)``, or one value per
        hold window.  Time-varying values are held over windows of ``hold_s``.
    t_end : float
        Simulated time [s], rounded up to a whole number of windows.
    C_Sh : float, callable or array, optional
        Damper coefficient [N m s/rad], same forms as ``V``; default ``params.C_Sh``.
    initial_state : array_like, shape (5,), optional
        ``[y, theta, y', theta', Delta]`` in SI units; default the paper's IC
        (y' = 0.02 L omega_s, theta' = -0.02 omega_s).
    dt, dtau : float
        Substep [s], or the nondimensional step (default 0.01, the paper's).
    record_every : int
        Keep every n-th substep in the returned time histories.
    hold_s : float, optional
        Zero-order-hold period of time-varying ``V`` / ``C_Sh`` [s]; default 2 ms for
        time-varying inputs and 0.05 s (the statistics window) for constant ones.
    theta_limit, y_limit : float
        State bounds [rad], [m]; leaving them (or a non-finite value) stops the run and
        sets ``failed``; the histories end at the last good sample.

    Returns
    -------
    SimulationResult
    """
    h = substep(params, dt, dtau)
    t_end = _check_positive("t_end", t_end, "s")
    if record_every < 1:
        raise ValueError(f"record_every = {record_every} must be >= 1")
    varying = callable(V) or np.ndim(V) > 0 or callable(C_Sh) or (C_Sh is not None and np.ndim(C_Sh) > 0)
    hold = hold_s if hold_s is not None else (2e-3 if varying else DEFAULT_WINDOW_S)
    hold = _check_positive("hold_s", hold, "s")
    n_sub = max(1, int(round(hold / h)))
    win = n_sub * h
    W = max(1, int(math.ceil(t_end / win - 1e-9)))
    Vw = _schedule("V", V, W, win, 0.0, "m/s")
    Cw = _schedule("C_Sh", params.C_Sh if C_Sh is None else C_Sh, W, win, 0.0, "N m s/rad")
    x0 = paper_initial_state(params) if initial_state is None else np.asarray(initial_state, dtype=float)
    if x0.shape != (N_STATE,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"initial_state must be 5 finite numbers [y, theta, y', theta', Delta], got {x0!r}")
    coef = pack_coefficients(params)
    x = np.ascontiguousarray(x0[None].copy())
    n_total = W * n_sub
    n_rec = n_total // record_every
    rec = np.zeros((1, n_rec, N_REC))
    stats = np.zeros((1, W, N_STATS))
    acc = np.empty((1, 2))
    fail = np.empty(1, dtype=np.int64)
    run_windows(x, coef, Vw[None], Cw[None], h, n_sub, rec=rec, rec_start=record_every,
                rec_every=record_every, stats=stats, acc_out=acc, fail_step=fail,
                theta_limit=theta_limit, y_limit=y_limit)
    a0 = equilibrium_accel(x0[None], coef, Vw[:1], Cw[:1])[0]
    hub0 = _hub(a0[A_Y], a0[A_THETA], params.L)
    k_rec = (np.arange(n_rec) + 1) * record_every  # substep index of each record
    n_good = n_rec if fail[0] < 0 else int(np.searchsorted(k_rec, fail[0], side="right"))
    data = np.concatenate([np.r_[x0, hub0][None], rec[0, :n_good]], axis=0)  # (REC_NAMES columns)
    k_all = np.r_[0, k_rec[:n_good]]
    t = k_all * h
    w_idx = np.minimum((np.maximum(k_all - 1, 0)) // n_sub, W - 1)
    if fail[0] >= 0:
        stats[0, int(fail[0] // n_sub) + 1:] = 0.0
    window_t = ((np.arange(W) + 1) * win).astype(np.float64)
    tail_sel = t >= t[-1] - 1.0 - 0.5 * h
    batch = BatchResult(
        dt=h, window_t=window_t, window_stats=stats,
        tail_t=t[tail_sel], tail=data[None, tail_sel], fail_step=fail.copy(), final_state=x,
        V=Vw[-1:], C_Sh=Cw[-1:], theta_fp=np.array([params.theta_fp]),
        linear_growth_rate=np.array([max_growth_rate(params, float(Vw[-1]), C_Sh=float(Cw[-1]))]),
    )
    return SimulationResult(
        t=t, y=data[:, R_Y], theta=data[:, R_THETA], y_dot=data[:, R_YDOT], theta_dot=data[:, R_THETADOT],
        Delta=data[:, R_DELTA], hub_accel=data[:, R_HUB], C_Sh=Cw[w_idx], V=Vw[w_idx], params=params,
        dt=h, failed=bool(fail[0] >= 0), batch=batch,
    )


def sweep(
    params: NLGParams,
    speeds_mps: ArrayLike,
    free_plays_rad: ArrayLike | None = None,
    c_sh: ArrayLike | None = None,
    *,
    t_end: float = 20.0,
    initial_state: ArrayLike | None = None,
    ic_scales_with_free_play: bool = False,
    steady_window_s: float = 1.0,
    progress: ProgressFn | None = None,
    **batch_kwargs: Any,
) -> SweepResult:
    """Run the whole grid speeds x free plays x C_Sh in one batched call.

    Parameters
    ----------
    params : NLGParams
        Base parameters.
    speeds_mps : array_like
        Forward speeds [m/s].
    free_plays_rad, c_sh : array_like, optional
        Free plays [rad] and damper coefficients [N m s/rad]; default ``params``'s.
    t_end : float
        Simulated time of every run [s] (the paper uses ~20 s; slow transients near the
        zone edges need it: docs/physics.md, section "Slow transients near the zone edges").
    initial_state : array_like, shape (5,), optional
        Default the paper's IC.
    ic_scales_with_free_play : bool
        Scale the IC by theta_fp / 5e-4 (homogeneity: the response then scales too).
    steady_window_s : float
        Window of the steady-state metrics [s].
    progress : callable, optional
        ``progress(done_s, total_s)`` callback (see :func:`simulate_batch`).
    **batch_kwargs
        Passed to :func:`simulate_batch` (``dtau``, ``window_s``, ...).
    """
    Vs = np.atleast_1d(np.asarray(speeds_mps, dtype=float))
    fps = np.atleast_1d(np.asarray(params.theta_fp if free_plays_rad is None else free_plays_rad, dtype=float))
    cs = np.atleast_1d(np.asarray(params.C_Sh if c_sh is None else c_sh, dtype=float))
    if Vs.size == 0 or fps.size == 0 or cs.size == 0:
        raise ValueError("speeds, free plays and C_Sh values must each have at least one entry")
    VV, FF, CC = np.meshgrid(Vs, fps, cs, indexing="ij")
    x0 = paper_initial_state(params) if initial_state is None else np.asarray(initial_state, dtype=float)
    if ic_scales_with_free_play:
        x0 = x0[None] * (FF.ravel()[:, None] / 5e-4)
    res = simulate_batch(params, VV.ravel(), t_end, C_Sh=CC.ravel(), theta_fp=FF.ravel(),
                         initial_state=x0, progress=progress, **batch_kwargs)
    metrics = res.steady_state(steady_window_s)
    shape = VV.shape

    def arr(name: str) -> NDArray[Any]:
        return np.array([getattr(m, name) for m in metrics]).reshape(shape)

    return SweepResult(
        speeds_mps=Vs, free_plays_rad=fps, c_sh=cs, t_end=res.t_end,
        classification=arr("classification"), theta_amplitude_rad=arr("theta_amplitude_rad"),
        y_amplitude_m=arr("y_amplitude_m"), delta_amplitude_m=arr("delta_amplitude_m"),
        hub_accel_peak_g=arr("hub_accel_peak_g"), frequency_hz=arr("frequency_hz"),
        growth_rate_per_s=arr("growth_rate_per_s"), params=params,
    )


_ = G0
assert REC_NAMES[:N_STATE] == STATE_NAMES  # a record starts with the state (simulate's data rows)
