"""Python front of the integrator: advance a batch over windows (:func:`run_windows`), or
bind the compiled driver to fixed buffers for repeated calls (:func:`bind_windows`).

The numerical scheme is :mod:`.newmark`'s and the driver is :mod:`.drivers`' block
driver, for every call: recorded or not, any batch size.  What is decided here is only
whether its blocks run on the calling thread or in threads (the thread policy,
:mod:`.threads`: by default threaded from B >= BLOCK_MIN_BATCH; or as ``parallel=``
says), which changes no result.

One episode, one answer: an element's result does not depend on its batch, block, slot
or thread (the vector pass runs the same instructions for every slot, in every block, on
any thread), nor on whether samples are recorded (they are copied out of the work rows
between passes), so an env's episode, an evaluation row and a ``simulate`` run of the
same inputs are the same bit for bit whatever the batch size, ``--max-envs``, shard,
thread count or recording.  (Before issue #26 a scalar element driver, equal to the
block driver only to round-off, ran recorded runs; its cost and the measurements that
dropped it: :mod:`.drivers`.)
"""

from __future__ import annotations

from time import perf_counter
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from . import threads
from .drivers import _WK_LEN, _equilibrium_batch, _run_blocks, _run_blocks_serial
from .jit import entry_point
from .layout import N_ACC, N_REC, N_STATS
from .newmark import BK

__all__ = ["run_windows", "bind_windows", "equilibrium_accel", "BLOCK_MIN_BATCH"]

#: Batch size from which the block driver runs threaded (default policy).
BLOCK_MIN_BATCH = 128

_EMPTY_REC = np.empty((1, 0, N_REC))


def _check_limits(theta_limit: float, y_limit: float) -> tuple[float, float]:
    """The state bounds as floats; a clear error unless each is a finite number > 0.

    (Finite bounds are also what makes a bounds check catch every non-finite state, see
    :func:`shimmy_env.physics.newmark._ok`.)"""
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


def _block_work(B: int, extra: int = 0) -> NDArray[np.float64]:
    """Work arrays (n_blocks, _WK_LEN + extra') for the block driver over B elements.

    ``extra`` floats per block (rounded up to a multiple of 8) are for a caller's own
    per-block scratch, after the driver's.  Every block's row starts 64-byte aligned: the
    driver's 512-bit loads and stores would otherwise each straddle two cache lines
    (about 10 % slower, measured).
    """
    if B < 1 or extra < 0:
        raise ValueError(f"block work: B = {B} must be >= 1 and extra = {extra} >= 0")
    nblk = (B + BK - 1) // BK
    row = _WK_LEN + -(-extra // 8) * 8
    raw = np.empty(nblk * row + 8)
    off = (-raw.ctypes.data % 64) // 8
    return raw[off: off + nblk * row].reshape(nblk, row)


def _driver(B: int, parallel: bool | None) -> tuple[Any, int | None]:
    """(kernel, threads to set or None) for a call over B elements: the block driver,
    threaded or on the calling thread."""
    threaded, n = (parallel, None) if parallel is not None else threads.plan(B, BLOCK_MIN_BATCH)
    return (_run_blocks, n) if threaded else (_run_blocks_serial, None)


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
        States ``[y, theta, y', theta', Delta]`` (SI, ``STATE_NAMES``), updated in place.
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
        (counted from 1 within this call); NaN after an element's failing substep.
        Recording changes no other output.
    rec_start, rec_every : int
        First recorded substep, and the substep interval between samples (>= 1).
    stats : ndarray, shape (B, W, 5), optional
        Receives the per-window statistics ``STAT_NAMES``.
    acc_out : ndarray, shape (B, 2), optional
        Receives the accelerations (y'', theta'') [m/s^2, rad/s^2] at the final state.
    fail_step : ndarray, shape (B,), int64, optional
        Receives the index of the substep that failed (-1: none).
    theta_limit, y_limit : float
        Bounds [rad], [m] beyond which an element is stopped as failed; finite and > 0
        (ValueError otherwise).
    parallel : bool, optional
        Run the blocks in threads (``True``) or on the calling thread (``False``); default
        by the thread policy (:mod:`shimmy_env.physics.threads`).  Results are the same.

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
        acc_out = np.empty((B, N_ACC))
    if fail_step is None:
        fail_step = np.empty(B, dtype=np.int64)
    if rec_every < 1:
        raise ValueError(f"rec_every = {rec_every} must be >= 1")
    run, n_threads = _driver(B, parallel)
    if n_threads is not None:
        nb.set_num_threads(n_threads)
    run(x, coef, V, c_sh, float(h), int(n_sub), int(rec_start), int(rec_every), rec, stats, acc_out, fail_step,
        float(theta_limit), float(y_limit), _block_work(B))
    return stats, acc_out, fail_step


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
    step): the driver is chosen once (thread policy at bind time; where the automatic
    policy picks a threaded driver, the callable measures it against the serial one as it
    runs and uses the faster, see :class:`_AdaptiveStep`) and the compiled entry
    point is bound to the arguments, removing the per-call argument handling (about 1 us,
    as much as 32 substeps of one element).  The arrays are used in place: update their
    contents (e.g. ``c_sh[:] = ...``), never rebind them.  Recording is not supported.
    """
    for name, a, dt in (("x", x, np.float64), ("coef", coef, np.float64), ("V", V, np.float64),
                        ("c_sh", c_sh, np.float64), ("stats", stats, np.float64),
                        ("acc_out", acc_out, np.float64), ("fail_step", fail_step, np.int64)):
        if a.dtype != dt or not a.flags.c_contiguous:
            raise ValueError(f"bind_windows: {name} must be a C-contiguous {np.dtype(dt).name} array")
    B = x.shape[0]
    tl, yl = _check_limits(theta_limit, y_limit)
    h, n_sub = float(h), int(n_sub)
    drv, n_threads = _driver(B, None)
    args = (x, coef, V, c_sh, h, n_sub, 1, 1, _EMPTY_REC, stats, acc_out, fail_step, tl, yl, _block_work(B))
    fn = entry_point(drv, args)
    if drv in _SERIAL_OF and threads.automatic():
        # threaded by the default policy: measure it against the serial driver as it runs
        return _AdaptiveStep(fn, entry_point(_SERIAL_OF[drv], args), args, n_threads)

    if n_threads is None:
        def step() -> None:
            fn(*args)
    else:
        def step() -> None:
            nb.set_num_threads(n_threads)
            fn(*args)

    return step


class _AdaptiveStep:
    """``step()`` of :func:`bind_windows` when the thread policy is automatic: runs each call
    on the threaded or the serial driver, whichever measured faster, and re-measures the
    other now and then.

    Why: a threaded call is only as fast as its slowest thread, so while another process
    keeps a core busy, the threaded driver runs slower than the serial one (measured: the
    default-grid evaluation 19.5 s threaded vs 12.6 s serial), whereas on free cores it wins
    (~1.3x).  Which case holds changes at run time, so it is measured, not guessed: per call
    ``time.perf_counter`` twice (~0.1 us against a step of >= 20 us at these batch sizes).

    Policy: the first ``2 * _WARM`` calls alternate the two drivers; after that every call
    runs the faster one by its exponentially weighted mean time, and the other is tried
    once after ``_gap`` calls, or at once when the current driver's mean has grown past the
    other's last time.  A probe that confirms the current choice doubles the gap
    (up to ``_GAP_MAX``), so a driver that is much slower is retried rarely (its cost stays
    below 1 % even at 10x slower); a probe that finds the other faster switches and resets
    the gap.  Results do not depend on the choice (each element's arithmetic is the same on
    any thread; see :mod:`.threads`).
    """

    _WARM = 3
    _GAP_MIN = 16
    _GAP_MAX = 2048
    _ALPHA = 0.2

    __slots__ = ("_fns", "_args", "_n_threads", "_mean", "_cur", "_calls", "_gap", "_since")

    def __init__(self, threaded: Any, serial: Any, args: tuple[Any, ...], n_threads: int | None) -> None:
        self._fns = (serial, threaded)
        self._args = args
        self._n_threads = n_threads
        self._mean = [0.0, 0.0]
        self._cur = 1
        self._calls = 0
        self._gap = self._GAP_MIN
        self._since = 0

    @property
    def threaded(self) -> bool:
        """Whether the next call runs the threaded driver (after the warm-up)."""
        return self._cur == 1

    def _run(self, k: int) -> float:
        if k == 1 and self._n_threads is not None:
            nb.set_num_threads(self._n_threads)
        t0 = perf_counter()
        self._fns[k](*self._args)
        return perf_counter() - t0

    def __call__(self) -> None:
        c = self._calls
        self._calls = c + 1
        if c < 2 * self._WARM:  # warm-up: alternate, keep the best of each
            k = c % 2
            dt = self._run(k)
            m = self._mean[k]
            self._mean[k] = dt if m == 0.0 or dt < m else m
            if c == 2 * self._WARM - 1:
                self._cur = 0 if self._mean[0] < self._mean[1] else 1
            return
        cur = self._cur
        # probe the other driver once: when due, or at once when the current one has become
        # slower than the other was last seen (e.g. another process just took a core)
        if self._since >= self._gap or self._mean[cur] > self._mean[1 - cur]:
            self._since = 0
            other = 1 - cur
            dt = self._run(other)
            if dt < self._mean[cur]:
                self._mean[other] = dt
                self._cur = other
                self._gap = self._GAP_MIN
            else:
                self._mean[other] = dt
                self._gap = min(2 * self._gap, self._GAP_MAX)
            return
        self._since += 1
        dt = self._run(cur)
        self._mean[cur] += self._ALPHA * (dt - self._mean[cur])


#: The serial driver with the threaded one's arguments.
_SERIAL_OF = {_run_blocks: _run_blocks_serial}


def equilibrium_accel(
    x: NDArray[np.float64], coef: NDArray[np.float64], V: NDArray[np.float64], c_sh: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Accelerations (y'', theta'') [m/s^2, rad/s^2] satisfying eqs. (1)-(2) at states ``x``.

    Parameters
    ----------
    x : ndarray, shape (B, 5)
        States (``STATE_NAMES``, SI).
    coef : ndarray, shape (B, N_COEF)
        Packed coefficients.
    V, c_sh : ndarray, shape (B,)
        Forward speed [m/s], damper [N m s/rad].

    Returns
    -------
    ndarray, shape (B, 2)
        Columns ``ACC_NAMES``.
    """
    out = np.empty((x.shape[0], N_ACC))
    _equilibrium_batch(np.ascontiguousarray(x, dtype=np.float64), coef,
                       np.ascontiguousarray(V, dtype=np.float64),
                       np.ascontiguousarray(c_sh, dtype=np.float64), out)
    return out
