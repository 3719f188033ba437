"""Drivers of the Newmark-beta step over windows and batches: element, block, replay.

The step itself is :mod:`.newmark`'s.  A *window* is ``n_sub`` substeps with constant
forward speed V and damper C_Sh; a call advances a batch of B elements over W windows
(:func:`shimmy_env.physics.run_windows`).  Two drivers:

* the **element driver** (:func:`_integrate_element`) runs one element through all its
  windows, substep after substep (latency-bound), checks the bounds after every substep
  and records samples;
* the **block driver** (:func:`_integrate_block`) advances BK = 64 elements ("slots") of
  a work array together, one substep of every slot per pass (throughput-bound: the pass
  is branch-free with a compile-time row stride, so LLVM vectorises it over the slots).
  It records nothing and checks the bounds once per window; a slot that failed in a
  window is then *replayed* (:func:`_replay_window`).

What is shared
--------------
* :func:`_window` is the one per-window routine of one element: the substep loop with
  the bounds check after every substep, the window statistics and the recording.  The
  element driver calls it for each window; the failure replay is the very same routine
  applied to the failed slot, from its saved window-start state, so it stops at the
  same substep with the last good state and the statistics up to it.  Two arguments
  set the variant: ``branchless`` (the element driver's branchy region search, or the
  vector pass's branch-free selection, which the replay continues; the two agree to
  round-off) and ``rec`` (an array of zero samples records nothing).
* The window set-up (equilibrium accelerations :func:`~.newmark._equilibrium`, then the
  step maps :func:`~.newmark._maps_into`), the coefficient unpacking
  (:func:`~.newmark._coef_tuple`), the substep (:func:`~.newmark._substep`), the maxima
  update (:func:`_maxima`) and the hub acceleration (:func:`~.newmark.hub_accel`) are
  the same functions in both drivers.  (The block driver calls the two set-up functions
  itself, as it stores the accelerations of live slots between them: keeping that order
  keeps its compiled code, and so its results, bit-identical to the previous layout.)

Why the block driver's substep pass is not :func:`_window`: the pass must run *one*
substep of all BK slots before the next substep (the vector loop is the loop over slots,
innermost, so consecutive iterations are independent lanes), whereas :func:`_window` runs
all substeps of *one* element (each iteration depends on the previous one).  Calling
:func:`_window` per slot would make the block driver latency-bound like the element
driver.  The pass therefore carries each slot's state and statistics in work rows
(:func:`_lane_substep`: :func:`~.newmark._substep` + :func:`_maxima`), without a bounds
check and with the cheapest form of the theta'^2 integral: a running sum of theta'^2
(one multiply-add per substep, :func:`_lane_substep`) closed by the trapezoid end
correction after the window (:func:`_trapezoid_close`).  The element window accumulates
the trapezoid term by term (:func:`_trapezoid_add`, three operations per substep, which
the latency-bound element driver hides).  Both are the trapezoidal rule; they differ by
round-off only, and the element form is kept so that single runs stay bit-identical.

Which driver runs (:mod:`.windows`): the block driver for every unrecorded call, whatever
the batch size (a batch of fewer than BK elements is one partial block), so that an
element's result does not depend on its batch: the vector pass runs the same instructions
for every slot of every block.  The element driver's scalar code equals it only to
round-off (the compiler contracts multiply-adds into FMAs differently in scalar and
vectorised code, and the region search and the trapezoid differ in form), so it runs only
where samples are recorded.

Failure handling: a non-finite value, or |theta| or |y| beyond the given (finite, > 0)
limits at a substep end, stops that batch element, keeps its last good state and reports
the substep index in ``fail_step`` (``-1`` means it ran to the end).  No NaN is written
to the state.  The block driver finds the slots that failed in a window exactly, from
the window maxima of |y| and |theta| and the end state (:func:`_window_failed`).

Kernel outputs per window (``stats[b, w, :]``, ``STAT_NAMES``): max |y|, max |theta|,
max |Delta|, max |hub acceleration| over the window's substep ends, and the integral of
theta'^2 dt (trapezoidal) over the window, from which dissipated damper energy
C_Sh * int theta'^2 follows.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .jit import JIT, _prefer_wide_vectors
from .layout import (
    A_THETA,
    A_Y,
    C_L,
    N_ACC,
    N_COEF,
    N_REC,
    N_STATE,
    N_STATS,
    R_DELTA,
    R_HUB,
    R_THETA,
    R_THETADOT,
    R_Y,
    R_YDOT,
    S_DELTA,
    S_HUB,
    S_THETA,
    S_THETADOT_SQ,
    S_Y,
    X_DELTA,
    X_THETA,
    X_THETADOT,
    X_Y,
    X_YDOT,
)
from .newmark import _M_L, BK, N_MAP, _coef_tuple, _equilibrium, _maps_into, _ok, _substep, hub_accel

__all__: list[str] = []  # private: the public front is shimmy_env.physics.windows

# ---------------------------------------------------------------------------------------
# Work-array layout (private).  Row r of slot j is wk[r * BK + j].
# ---------------------------------------------------------------------------------------
#: A lane: the state (y, theta, y', theta', Delta), the accelerations (y'', theta'') and
#: the window statistics (``STAT_NAMES``); rows 0-11.
_N_LSTATE = N_STATE + N_ACC
_L_AY = N_STATE + A_Y
_L_AT = N_STATE + A_THETA
_W_STATS = _N_LSTATE
_N_LANE = _N_LSTATE + N_STATS
#: Failing substep of the slot (-1: alive; dead slots of a partial block 0).
_W_FAIL = _N_LANE
#: The slot's coefficients (``COEF_NAMES``), then V and C_Sh of the current window.
_W_COEF = _W_FAIL + 1
_W_V = _W_COEF + N_COEF
_W_CSH = _W_V + 1
#: The slot's step maps (:mod:`.newmark`).
_W_MAP = _W_CSH + 1
#: The slot's lane state (7 rows) at the start of the current window.
_W_XS0 = _W_MAP + N_MAP
#: Floats of one block's work array.
_WK_LEN = (_W_XS0 + _N_LSTATE) * BK


@nb.njit(inline="always", **JIT)
def _maxima(s_y, s_t, s_D, s_a, y, th, D, hub):  # type: ignore[no-untyped-def]
    """Window maxima of |y|, |theta|, |Delta|, |hub acceleration| updated with a substep end.

    ``m if m > s else s`` keeps the old maximum if m is NaN (the block driver's pass does
    not stop at a non-finite state; the element window never passes one).
    """
    m_y = abs(y)
    m_t = abs(th)
    m_D = abs(D)
    m_a = abs(hub)
    return (m_y if m_y > s_y else s_y, m_t if m_t > s_t else s_t, m_D if m_D > s_D else s_D,
            m_a if m_a > s_a else s_a)


@nb.njit(inline="always", **JIT)
def _trapezoid_add(s, gg, v0, v1):  # type: ignore[no-untyped-def]
    """Running trapezoid of theta'^2 dt: s + h/2 (v0^2 + v1^2), gg = h/2 [s]."""
    return s + gg * (v0 * v0 + v1 * v1)


@nb.njit(inline="always", **JIT)
def _trapezoid_close(gg, sum_sq, v0, vn):  # type: ignore[no-untyped-def]
    """Trapezoid of theta'^2 dt over a window from the sum of theta'^2 at its substep ends:
    h/2 (v0^2 + 2 (v1^2 + ... + v(n-1)^2) + vn^2) = h/2 (2 sum_1..n vk^2 + v0^2 - vn^2)."""
    return gg * ((2.0 * sum_sq + v0 * v0) - vn * vn)


@nb.njit(inline="always", **JIT)
def _record(rec, b, k, rec_start, rec_every, y, th, vy, vt, D, hub):  # type: ignore[no-untyped-def]
    """Sample after substep k (counted from 1) into ``rec[b]`` if k is a recorded substep."""
    n_rec = rec.shape[1]
    if k >= rec_start and n_rec > 0:
        jr = k - rec_start
        if jr % rec_every == 0:
            jr //= rec_every
            if jr < n_rec:
                rec[b, jr, R_Y] = y
                rec[b, jr, R_THETA] = th
                rec[b, jr, R_YDOT] = vy
                rec[b, jr, R_THETADOT] = vt
                rec[b, jr, R_DELTA] = D
                rec[b, jr, R_HUB] = hub


@nb.njit(inline="always", **JIT)
def _window(s, wk, mo, L, h, n_sub, k, branchless, theta_limit, y_limit, rec, b, rec_start,
            rec_every):  # type: ignore[no-untyped-def]
    """One window of one element: ``n_sub`` substeps, bounds checked after each.

    Parameters
    ----------
    s : tuple of 7 floats
        y [m], theta [rad], y' [m/s], theta' [rad/s], Delta [m], y'' [m/s^2],
        theta'' [rad/s^2] at the window start (accelerations from
        :func:`~.newmark._equilibrium`).
    wk, mo : the element's step maps, at ``wk[mo + r * BK]``.
    L : float
        Caster length [m] (hub acceleration).
    h : float
        Substep [s].
    n_sub, k : int
        Substeps in the window, substeps done before it (fail index base).
    branchless : bool
        Form of the region selection (:func:`~.newmark._substep`).
    theta_limit, y_limit : float
        Bounds [rad], [m].
    rec, b, rec_start, rec_every
        Samples after substep ``rec_start + j rec_every`` (counted from 1 by ``k``) go to
        ``rec[b, j]``; a ``rec`` of zero samples records nothing.

    Returns
    -------
    state : tuple of 7 floats
        The last good state and accelerations.
    stats : tuple of 5 floats
        Window statistics up to the last good substep (``STAT_NAMES``).
    k : int
        Substeps done, this window included.
    fail : int
        Index of the failing substep (-1: none): the substep is not taken.
    """
    y, th, vy, vt, D, ay, at = s
    bb = 0.25 * h * h  # Newmark beta h^2
    gg = 0.5 * h  # Newmark gamma h
    s_y = 0.0
    s_t = 0.0
    s_D = 0.0
    s_a = 0.0
    s_int = 0.0
    fail = -1
    for _ in range(n_sub):
        y1, th1, vy1, vt1, D1, ay1, at1 = _substep(y, th, vy, vt, D, ay, at, wk, mo, h, bb, gg, branchless)
        if not _ok(y1, th1, theta_limit, y_limit):
            fail = k
            break
        s_int = _trapezoid_add(s_int, gg, vt, vt1)
        y = y1
        th = th1
        vy = vy1
        vt = vt1
        D = D1
        ay = ay1
        at = at1
        k += 1
        hub = hub_accel(ay, at, L)
        s_y, s_t, s_D, s_a = _maxima(s_y, s_t, s_D, s_a, y, th, D, hub)
        _record(rec, b, k, rec_start, rec_every, y, th, vy, vt, D, hub)
    return (y, th, vy, vt, D, ay, at), (s_y, s_t, s_D, s_a, s_int), k, fail


@nb.njit(**JIT)
def _integrate_element(
    b, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
    theta_limit, y_limit, wk,
):  # type: ignore[no-untyped-def]
    """Element-major driver: all windows of element b (latency-bound, records samples).

    ``wk`` is a work array of ``_WK_LEN`` floats (only slot 0 of the map rows is used; it
    is written before it is read), passed in so a caller stepping often allocates nothing.
    """
    c = _coef_tuple(coef[b], 0, 1)
    L = c[C_L]
    mo = _W_MAP * BK
    y = x[b, X_Y]
    th = x[b, X_THETA]
    vy = x[b, X_YDOT]
    vt = x[b, X_THETADOT]
    D = x[b, X_DELTA]
    ay = 0.0
    at = 0.0
    fail_step[b] = -1
    k = 0  # substeps completed in this call
    for w in range(V.shape[1]):
        # Accelerations re-derived from equilibrium with this window's V and C_Sh.
        ay, at = _equilibrium(c, V[b, w], csh[b, w], y, th, vy, vt, D)
        _maps_into(c, V[b, w], csh[b, w], h, wk, mo)
        st, sw, k, fail = _window((y, th, vy, vt, D, ay, at), wk, mo, L, h, n_sub, k, False, theta_limit,
                                  y_limit, rec, b, rec_start, rec_every)
        y, th, vy, vt, D, ay, at = st
        s_y, s_t, s_D, s_a, s_int = sw
        stats[b, w, S_Y] = s_y
        stats[b, w, S_THETA] = s_t
        stats[b, w, S_DELTA] = s_D
        stats[b, w, S_HUB] = s_a
        stats[b, w, S_THETADOT_SQ] = s_int
        if fail >= 0:
            fail_step[b] = fail
            break
    x[b, X_Y] = y
    x[b, X_THETA] = th
    x[b, X_YDOT] = vy
    x[b, X_THETADOT] = vt
    x[b, X_DELTA] = D
    acc_out[b, A_Y] = ay
    acc_out[b, A_THETA] = at


@nb.njit(inline="always", **JIT)
def _lane_load(wk, j):  # type: ignore[no-untyped-def]
    """Slot j's lane: state, accelerations, window statistics (rows 0-11)."""
    return (wk[j], wk[BK + j], wk[2 * BK + j], wk[3 * BK + j], wk[4 * BK + j], wk[5 * BK + j], wk[6 * BK + j],
            wk[7 * BK + j], wk[8 * BK + j], wk[9 * BK + j], wk[10 * BK + j], wk[11 * BK + j])


@nb.njit(inline="always", **JIT)
def _lane_store(wk, j, ln):  # type: ignore[no-untyped-def]
    for r in range(_N_LANE):
        wk[r * BK + j] = ln[r]


@nb.njit(inline="always", **JIT)
def _lane_substep(ln, wk, j, h, bb, gg):  # type: ignore[no-untyped-def]
    """One branch-free substep of slot j and its window statistics (see :func:`_lane_load`).

    The theta'^2 row accumulates the sum of theta'^2 over the substep ends; the window's
    trapezoidal integral follows from it and the end points after the window
    (:func:`_trapezoid_close`).

    No bounds check here: a slot that leaves the bounds keeps integrating (its lanes are
    independent of the others).  :func:`_window_failed` finds it after the window from
    the maxima of |y| and |theta| and the end state, and :func:`_replay_window` then
    recomputes that window up to its first failing substep.
    """
    y, th, vy, vt, D, ay, at, s_y, s_t, s_D, s_a, s_i = ln
    y1, th1, vy1, vt1, D1, ay1, at1 = _substep(y, th, vy, vt, D, ay, at, wk, _W_MAP * BK + j, h, bb, gg, True)
    s_y, s_t, s_D, s_a = _maxima(s_y, s_t, s_D, s_a, y1, th1, D1, hub_accel(ay1, at1, wk[(_W_MAP + _M_L) * BK + j]))
    return y1, th1, vy1, vt1, D1, ay1, at1, s_y, s_t, s_D, s_a, s_i + vt1 * vt1


@nb.njit(inline="always", **JIT)
def _window_failed(wk, j, theta_limit, y_limit):  # type: ignore[no-untyped-def]
    """Slot j left the bounds, or its state became non-finite, somewhere in the window.

    Exact, not a heuristic: a substep end beyond a bound raises the window maximum of
    |y| or |theta| past it; and a non-finite value never becomes finite again (y1 and
    theta1 contain y and theta, and a non-finite value anywhere in the state reaches y1 or
    theta1 in the same substep, see :func:`~.newmark._ok`), so it shows in the end state,
    even where the maxima skip NaN.
    """
    return not ((wk[(_W_STATS + S_THETA) * BK + j] <= theta_limit) & (wk[(_W_STATS + S_Y) * BK + j] <= y_limit)
                & _ok(wk[X_Y * BK + j], wk[X_THETA * BK + j], theta_limit, y_limit))


@nb.njit(**JIT)
def _replay_window(wk, j, k0, n_sub, h, theta_limit, y_limit):  # type: ignore[no-untyped-def]
    """Slot j's window again, by the element driver's window routine (:func:`_window`),
    from its saved start state: stops at the first failing substep, with the last good
    state, the statistics up to it and the failing substep index (-1 if the replay finds
    none: the vector pass's verdict is re-derived; they agree but for round-off)."""
    o = _W_XS0 * BK + j
    s0 = (wk[o], wk[o + BK], wk[o + 2 * BK], wk[o + 3 * BK], wk[o + 4 * BK], wk[o + 5 * BK], wk[o + 6 * BK])
    no_rec = np.empty((1, 0, N_REC))
    st, sw, _, fail = _window(s0, wk, _W_MAP * BK + j, wk[(_W_MAP + _M_L) * BK + j], h, n_sub, k0, True,
                              theta_limit, y_limit, no_rec, 0, 1, 1)
    for r in range(_N_LSTATE):
        wk[r * BK + j] = st[r]
    for r in range(N_STATS):
        wk[(_W_STATS + r) * BK + j] = sw[r]
    wk[_W_FAIL * BK + j] = float(fail)


@nb.njit(**JIT)
def _integrate_block(lo, hi, x, coef, V, csh, h, n_sub, stats, acc_out, fail_step, theta_limit, y_limit,
                     wk):  # type: ignore[no-untyped-def]
    """Block-major driver: elements lo..hi-1 (at most BK) advanced together, substep by substep.

    ``wk`` is a work array of ``_WK_LEN`` floats, private to this call (its contents on
    entry do not matter: every row is written before it is read), best 64-byte aligned
    (:func:`shimmy_env.physics.windows._block_work`); callers running blocks in threads
    give each block its own.

    The inner loop runs over a fixed BK slots (unused slots are dead: they repeat element
    lo and are never written out) of one work array with compile-time row stride, and is
    branch-free, so LLVM vectorises it over elements: throughput-bound instead of
    latency-bound.  It records no samples.  The substep arithmetic is
    :func:`~.newmark._substep`'s, so the result equals the element-major driver's to
    round-off (~1e-15 relative: the compiler may contract multiply-adds differently in the
    vectorised loop), with failures at the same substep.  Failures are rare (the episode
    or run ends), so the vector loop carries no per-substep bounds check: after each
    window, :func:`_window_failed` finds the slots that failed in it, and their window is
    replayed (:func:`_replay_window`), which stops at the first failing substep; slots
    dead before the window are reset to their frozen state.  Work rows: the module's
    ``_W_*`` layout.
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
    for c in range(N_STATE):
        if full:
            for j in range(BK):
                wk[c * BK + j] = x[np.uint64(lo + j), c]
        else:
            for j in range(BK):
                wk[c * BK + j] = x[np.uint64(lo + j if j < n else lo), c]
    for c in range(N_COEF):
        if full:
            for j in range(BK):
                wk[(_W_COEF + c) * BK + j] = coef[np.uint64(lo + j), c]
        else:
            for j in range(BK):
                wk[(_W_COEF + c) * BK + j] = coef[np.uint64(lo + j if j < n else lo), c]
    for j in range(BK):
        wk[_W_FAIL * BK + j] = -1.0 if j < n else 0.0  # (dead slots count as failed)
    n_win = V.shape[1]
    for w in range(n_win):
        for j in range(BK):
            b = np.uint64(lo + j if j < n else lo)
            wk[_W_V * BK + j] = V[b, w]
            wk[_W_CSH * BK + j] = csh[b, w]
        # per-window set-up of all slots: equilibrium accelerations and step maps
        # (branch-free, constant trip count: vectorised over the slots)
        for j in range(BK):
            cj = _coef_tuple(wk, _W_COEF * BK + j, BK)
            Vj = wk[_W_V * BK + j]
            cs = wk[_W_CSH * BK + j]
            ay, at = _equilibrium(cj, Vj, cs, wk[X_Y * BK + j], wk[X_THETA * BK + j], wk[X_YDOT * BK + j],
                                  wk[X_THETADOT * BK + j], wk[X_DELTA * BK + j])
            alive = wk[_W_FAIL * BK + j] < 0.0  # a failed element keeps its last good accelerations
            wk[_L_AY * BK + j] = ay if alive else wk[_L_AY * BK + j]
            wk[_L_AT * BK + j] = at if alive else wk[_L_AT * BK + j]
            _maps_into(cj, Vj, cs, h, wk, _W_MAP * BK + j)
        # window-start state (for the replay / restore) and zeroed statistics; flat loops,
        # as LLVM fully unrolls a 64-trip copy into scalar moves
        for i in range(_N_LSTATE * BK):
            wk[_W_XS0 * BK + i] = wk[i]
        for i in range(_W_STATS * BK, _N_LANE * BK):
            wk[i] = 0.0
        # One substep per pass over the slots.  (Two per pass, which keeps a slot in
        # registers between them, measured 12-25 % slower: the longer dependency chain per
        # iteration and the register pressure cost more than the halved memory traffic.)
        for _k in range(n_sub):
            for j in range(BK):
                _lane_store(wk, j, _lane_substep(_lane_load(wk, j), wk, j, h, bb, gg))
        o = (_W_STATS + S_THETADOT_SQ) * BK
        for j in range(BK):
            v0 = wk[(_W_XS0 + X_THETADOT) * BK + j]
            vn = wk[X_THETADOT * BK + j]
            wk[o + j] = _trapezoid_close(gg, wk[o + j], v0, vn)
        k0 = w * n_sub
        for j in range(BK):
            if wk[_W_FAIL * BK + j] >= 0.0:  # dead before this window: back to its frozen state
                for r in range(_N_LSTATE):
                    wk[r * BK + j] = wk[(_W_XS0 + r) * BK + j]
                for r in range(_W_STATS, _N_LANE):
                    wk[r * BK + j] = 0.0
            elif _window_failed(wk, j, theta_limit, y_limit):  # failed in this window: replay it
                _replay_window(wk, j, k0, n_sub, h, theta_limit, y_limit)
        for c in range(N_STATS):
            for j in range(n):
                stats[np.uint64(lo + j), w, c] = wk[(_W_STATS + c) * BK + j]
    for c in range(N_STATE):
        for j in range(n):
            x[np.uint64(lo + j), c] = wk[c * BK + j]
    for j in range(n):
        b = np.uint64(lo + j)
        acc_out[b, A_Y] = wk[_L_AY * BK + j]
        acc_out[b, A_THETA] = wk[_L_AT * BK + j]
        fail_step[b] = int(wk[_W_FAIL * BK + j])


@nb.njit(parallel=True, **JIT)
def _run_blocks(x, coef, V, csh, h, n_sub, stats, acc_out, fail_step, theta_limit, y_limit, wk):  # type: ignore[no-untyped-def]
    """Blocks of BK elements in threads; wk is (n_blocks, _WK_LEN)."""
    B = x.shape[0]
    nblk = (B + BK - 1) // BK
    for ib in nb.prange(nblk):
        _prefer_wide_vectors()  # (the loop body is compiled as its own function)
        lo = ib * BK
        hi = min(B, lo + BK)
        _integrate_block(lo, hi, x, coef, V, csh, h, n_sub, stats, acc_out, fail_step, theta_limit, y_limit,
                         wk[ib])


@nb.njit(**JIT)
def _run_blocks_serial(x, coef, V, csh, h, n_sub, stats, acc_out, fail_step, theta_limit, y_limit, wk):  # type: ignore[no-untyped-def]
    """:func:`_run_blocks` on the calling thread (the thread policy asked for one thread)."""
    B = x.shape[0]
    for ib in range((B + BK - 1) // BK):
        lo = ib * BK
        _integrate_block(lo, min(B, lo + BK), x, coef, V, csh, h, n_sub, stats, acc_out, fail_step,
                         theta_limit, y_limit, wk[ib])


@nb.njit(**JIT)
def _run_serial(x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
                theta_limit, y_limit, wk):  # type: ignore[no-untyped-def]
    """The element driver over all elements, on the calling thread."""
    for b in range(x.shape[0]):
        _integrate_element(b, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats,
                           acc_out, fail_step, theta_limit, y_limit, wk)


@nb.njit(parallel=True, **JIT)
def _run_parallel(x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
                  theta_limit, y_limit, wk):  # type: ignore[no-untyped-def]
    """The element driver, elements in threads."""
    for b in nb.prange(x.shape[0]):
        wk_b = np.empty_like(wk)  # one per element: the iterations run on different threads
        _integrate_element(b, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats,
                           acc_out, fail_step, theta_limit, y_limit, wk_b)


@nb.njit(**JIT)
def _equilibrium_batch(x, coef, V, csh, out):  # type: ignore[no-untyped-def]
    """Equilibrium accelerations (eqs. 1-2) of every element into out (B, N_ACC)."""
    for b in range(x.shape[0]):
        out[b, A_Y], out[b, A_THETA] = _equilibrium(_coef_tuple(coef[b], 0, 1), V[b], csh[b], x[b, X_Y],
                                                    x[b, X_THETA], x[b, X_YDOT], x[b, X_THETADOT], x[b, X_DELTA])
