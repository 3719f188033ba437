"""The driver of the Newmark-beta step over windows and batches: the block driver.

The step itself is :mod:`.newmark`'s.  A *window* is ``n_sub`` substeps with constant
forward speed V and damper C_Sh; a call advances a batch of B elements over W windows
(:func:`shimmy_env.physics.run_windows`).  There is one driver, :func:`_integrate_block`:
it advances up to BK = 64 elements ("slots") of a work array together, one substep of
every slot per pass (:func:`_block_pass`: branch-free with a compile-time row stride, so
LLVM vectorises it over the slots; throughput-bound).  The pass runs over the occupied
chunks of ``_VL`` = 8 slots (one 512-bit vector of float64), so a batch of one element
costs one chunk, not a block.  Larger batches are several blocks, on the calling thread
or in threads (:func:`_run_blocks_serial`, :func:`_run_blocks`).

One answer per element
----------------------
Every number an element gets comes from the same compiled instructions, whatever its
batch, block, slot, thread, and whether samples are recorded:

* the state, accelerations and window statistics of every substep come from
  :func:`_block_pass`, the one compiled loop that integrates: its innermost loop is the
  8 slots of a chunk, vectorised, so every slot of every chunk runs the same vector
  instructions (the per-slot arithmetic of a vectorised loop does not depend on the slot,
  the chunk count or the other slots' values);
* recorded samples (``rec``) are copied out of the work rows between passes (the pass
  stores each substep's hub acceleration in a row for this), so recording changes no
  arithmetic: a recorded run's final state, statistics and failures equal the same run
  unrecorded, bit for bit, and its last good sample is its final state;
* a slot that failed in a window is found after the window (:func:`_window_failed`) and
  the window is *replayed* by the same :func:`_block_pass`, one substep at a time, from
  the saved window-start lanes (:func:`_replay_window`): the replay retraces the failed
  slot's path exactly and stops it at its first failing substep, with that path's last
  good state and the statistics up to it.

History (issue #26): a scalar *element driver* (one element through all its windows,
bounds checked after every substep) ran recorded runs, and its window routine was the
failure replay.  Its scalar code equalled the vector pass only to round-off (~1e-15
relative: the compiler contracts multiply-adds into FMAs differently in scalar and
vectorised code, and its region search and trapezoid differed in form), which on-off
control amplifies into different episodes; the replay's last good state differed from
the pass's path in 29 of 210 failing elements of a test batch.  It was dropped, not made
identical.  Its cost, measured against it (medians of 5 interleaved A/B repeats,
``benchmarks/bench_physics.py --ab MAIN --ab-recorded``; B/A < 1: the block driver is
faster): one recorded ``simulate`` of 20 s 1.15 (1.06-1.21) end to end, its kernel alone
about 3x slower (one 8-slot chunk, latency-bound, against the scalar element); recorded
batches faster, ``simulate_batch`` of 8 / 64 / 200 runs 0.37 / 0.18 / 0.24 and the
Fig. 7 ``sweep`` (345 runs of 20 s) 0.20; the env step unchanged or faster (1 and 8
envs 0.85, 64 to 1024 envs 0.93-1.01).

The window statistics' theta'^2 integral is the trapezoidal rule in its cheapest form: a
running sum of theta'^2 over the substep ends (one multiply-add per substep, in the pass)
closed by the end correction after the window (:func:`_trapezoid_close`); a slot that
fails at a window's first substep integrated nothing there (0).

Failure handling: a non-finite value, or |theta| or |y| beyond the given (finite, > 0)
limits at a substep end, stops that batch element, keeps its last good state and reports
the substep index in ``fail_step`` (``-1`` means it ran to the end).  No NaN is written
to the state; the samples after the failing substep are NaN.  The pass carries no
per-substep bounds check (failures are rare: the episode or run ends); the slots that
failed in a window are found exactly, from the window maxima of |y| and |theta| and the
end state (:func:`_window_failed`), and their window is replayed.

Kernel outputs per window (``stats[b, w, :]``, ``STAT_NAMES``): max |y|, max |theta|,
max |Delta|, max |hub acceleration| over the window's substep ends, and the integral of
theta'^2 dt (trapezoidal) over the window, from which dissipated damper energy
C_Sh * int theta'^2 follows.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .jit import JIT, _never_inline, _prefer_wide_vectors
from .layout import (
    A_THETA,
    A_Y,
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
#: Hub acceleration at the slot's last substep end (written by the pass, read by the recording).
_W_HUB = _N_LANE
#: Failing substep of the slot (-1: alive; dead slots of a partial block 0).
_W_FAIL = _W_HUB + 1
#: The slot's coefficients (``COEF_NAMES``), then V and C_Sh of the current window.
_W_COEF = _W_FAIL + 1
_W_V = _W_COEF + N_COEF
_W_CSH = _W_V + 1
#: The slot's step maps (:mod:`.newmark`).
_W_MAP = _W_CSH + 1
#: The slot's lane state (7 rows) at the start of the current window.
_W_XS0 = _W_MAP + N_MAP
#: 1.0 if the slot failed in the current window (found by :func:`_window_failed`), else 0.0.
_W_HIT = _W_XS0 + _N_LSTATE
#: The replay's lanes (12 rows each): before its current substep, and at the window's end
#: (for a failed slot: its last good lane).
_W_PREV = _W_HIT + 1
_W_END = _W_PREV + _N_LANE
#: Slots of a chunk of the pass (:func:`_block_pass`): one 512-bit vector of float64.
_VL = 8
assert BK % _VL == 0
#: Floats of one block's work array.
_WK_LEN = (_W_END + _N_LANE) * BK


@nb.njit(inline="always", **JIT)
def _maxima(s_y, s_t, s_D, s_a, y, th, D, hub):  # type: ignore[no-untyped-def]
    """Window maxima of |y|, |theta|, |Delta|, |hub acceleration| updated with a substep end.

    ``m if m > s else s`` keeps the old maximum if m is NaN (the pass does not stop at a
    non-finite state).
    """
    m_y = abs(y)
    m_t = abs(th)
    m_D = abs(D)
    m_a = abs(hub)
    return (m_y if m_y > s_y else s_y, m_t if m_t > s_t else s_t, m_D if m_D > s_D else s_D,
            m_a if m_a > s_a else s_a)


@nb.njit(inline="always", **JIT)
def _trapezoid_close(gg, sum_sq, v0, vn):  # type: ignore[no-untyped-def]
    """Trapezoid of theta'^2 dt over a window from the sum of theta'^2 at its substep ends:
    h/2 (v0^2 + 2 (v1^2 + ... + v(n-1)^2) + vn^2) = h/2 (2 sum_1..n vk^2 + v0^2 - vn^2)."""
    return gg * ((2.0 * sum_sq + v0 * v0) - vn * vn)


@nb.njit(inline="always", **JIT)
def _lane_load(wk, j):  # type: ignore[no-untyped-def]
    """Slot j's lane: state, accelerations, window statistics (rows 0-11)."""
    return (wk[j], wk[BK + j], wk[2 * BK + j], wk[3 * BK + j], wk[4 * BK + j], wk[5 * BK + j], wk[6 * BK + j],
            wk[7 * BK + j], wk[8 * BK + j], wk[9 * BK + j], wk[10 * BK + j], wk[11 * BK + j])


@nb.njit(inline="always", **JIT)
def _lane_store(wk, j, ln):  # type: ignore[no-untyped-def]
    """Slot j's lane and hub acceleration (rows 0-12) from :func:`_lane_substep`'s tuple."""
    for r in range(_N_LANE + 1):
        wk[r * BK + j] = ln[r]


@nb.njit(inline="always", **JIT)
def _lane_substep(ln, wk, j, h, bb, gg):  # type: ignore[no-untyped-def]
    """One branch-free substep of slot j and its window statistics (see :func:`_lane_load`);
    returns the new lane and the hub acceleration at the substep end.

    The theta'^2 row accumulates the sum of theta'^2 over the substep ends; the window's
    trapezoidal integral follows from it and the end points after the window
    (:func:`_trapezoid_close`).

    No bounds check here: a slot that leaves the bounds keeps integrating (its lanes are
    independent of the others).  :func:`_window_failed` finds it after the window from
    the maxima of |y| and |theta| and the end state, and :func:`_replay_window` then
    retraces that window up to its first failing substep.
    """
    y, th, vy, vt, D, ay, at, s_y, s_t, s_D, s_a, s_i = ln
    y1, th1, vy1, vt1, D1, ay1, at1 = _substep(y, th, vy, vt, D, ay, at, wk, _W_MAP * BK + j, h, bb, gg)
    hub = hub_accel(ay1, at1, wk[(_W_MAP + _M_L) * BK + j])
    s_y, s_t, s_D, s_a = _maxima(s_y, s_t, s_D, s_a, y1, th1, D1, hub)
    return y1, th1, vy1, vt1, D1, ay1, at1, s_y, s_t, s_D, s_a, s_i + vt1 * vt1, hub


@nb.njit(**JIT)
def _block_pass(wk, n, n_chunks, h, bb, gg):  # type: ignore[no-untyped-def]
    """n substeps of slots 0 .. n_chunks * _VL - 1 of a block's work array, one substep of
    all of them per pass.

    The one compiled loop that integrates: the window loop and the failure replay both
    call it, with the same argument types, and it is never inlined (``noinline``), so both
    run this one machine code.  The innermost loop runs over the ``_VL`` slots of a chunk,
    a compile-time trip count with compile-time row stride, branch-free: LLVM vectorises
    it over the slots (one 512-bit body, no scalar float operation), so that every slot of
    every chunk runs the same vector instructions, whatever the number of chunks (a block
    of n elements passes ceil(n / _VL) chunks: one element costs one chunk, not a block).
    (Two substeps per pass, which keeps a slot in registers between them, measured
    12-25 % slower: the longer dependency chain per iteration and the register pressure
    cost more than the halved memory traffic.)
    """
    _prefer_wide_vectors()
    _never_inline()
    for _k in range(n):
        for c in range(n_chunks):
            for i in range(_VL):
                j = c * _VL + i
                _lane_store(wk, j, _lane_substep(_lane_load(wk, j), wk, j, h, bb, gg))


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
def _replay_window(wk, k0, n_sub, n_chunks, h, bb, gg, theta_limit, y_limit):  # type: ignore[no-untyped-def]
    """The window again for the slots marked in the ``_W_HIT`` row, stopping each at its
    first failing substep.

    The end-of-window lanes of every slot are saved (``_W_END``); the lanes go back to the
    window start (``_W_XS0``, statistics zeroed) and :func:`_block_pass` retraces the
    window one substep at a time, the bounds (:func:`~.newmark._ok`) of the marked slots
    checked after each.  At a marked slot's first failing substep its lane before that
    substep (``_W_PREV``) replaces its saved end lane and the substep index k0 + i goes to
    ``_W_FAIL``; after the last marked slot is found the saved lanes are restored.  The
    pass being the window pass itself, the replay's path is the window's, bit for bit (a
    marked slot is therefore always found; one that were not would keep its end lane).
    """
    lane = _N_LANE * BK
    for i in range(lane):
        wk[_W_END * BK + i] = wk[i]
    for i in range(_N_LSTATE * BK):
        wk[i] = wk[_W_XS0 * BK + i]
    for i in range(_W_STATS * BK, lane):
        wk[i] = 0.0
    one = np.int64(1)  # (typed int64, not a literal 1: the window loop's compiled pass, not a copy for n = 1)
    left = 0
    for j in range(BK):
        if wk[_W_HIT * BK + j] > 0.0:
            left += 1
    for i in range(n_sub):
        if left == 0:
            break
        for r in range(lane):
            wk[_W_PREV * BK + r] = wk[r]
        _block_pass(wk, one, n_chunks, h, bb, gg)
        for j in range(BK):
            if wk[_W_HIT * BK + j] > 0.0 and wk[_W_FAIL * BK + j] < 0.0 \
                    and not _ok(wk[X_Y * BK + j], wk[X_THETA * BK + j], theta_limit, y_limit):
                wk[_W_FAIL * BK + j] = float(k0 + i)
                for r in range(_N_LANE):
                    wk[(_W_END + r) * BK + j] = wk[(_W_PREV + r) * BK + j]
                left -= 1
    for i in range(lane):
        wk[i] = wk[_W_END * BK + i]


@nb.njit(inline="always", **JIT)
def _next_record(k, rec_start, rec_every, n_rec):  # type: ignore[no-untyped-def]
    """(substep, sample index) of the first recorded substep after substep k (both counted
    from 1 within the call); sample index n_rec if there is none."""
    if n_rec == 0:
        return 0, n_rec
    if k < rec_start:
        jr = 0
    else:
        jr = (k - rec_start) // rec_every + 1
    return rec_start + jr * rec_every, jr


@nb.njit(inline="always", **JIT)
def _record_rows(wk, lo, n, rec, jr):  # type: ignore[no-untyped-def]
    """Sample jr of elements lo..lo+n-1 from the work rows (NaN for a slot failed before
    the window: its lane holds a frozen state's retrace)."""
    for j in range(n):
        b = np.uint64(lo + j)
        if wk[_W_FAIL * BK + j] < 0.0:
            rec[b, jr, R_Y] = wk[X_Y * BK + j]
            rec[b, jr, R_THETA] = wk[X_THETA * BK + j]
            rec[b, jr, R_YDOT] = wk[X_YDOT * BK + j]
            rec[b, jr, R_THETADOT] = wk[X_THETADOT * BK + j]
            rec[b, jr, R_DELTA] = wk[X_DELTA * BK + j]
            rec[b, jr, R_HUB] = wk[_W_HUB * BK + j]
        else:
            for c in range(N_REC):
                rec[b, jr, c] = np.nan


@nb.njit(**JIT)
def _integrate_block(lo, hi, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
                     theta_limit, y_limit, wk):  # type: ignore[no-untyped-def]
    """Elements lo..hi-1 (at most BK) advanced together over all windows, substep by substep.

    ``wk`` is a work array of ``_WK_LEN`` floats, private to this call (its contents on
    entry do not matter: every row is written before it is read), best 64-byte aligned
    (:func:`shimmy_env.physics.windows._block_work`); callers running blocks in threads
    give each block its own.

    Per window: the set-up of every slot (equilibrium accelerations
    :func:`~.newmark._equilibrium`, step maps :func:`~.newmark._maps_into`), then
    :func:`_block_pass` up to each recorded substep in turn (samples ``rec[b, j]`` after
    substep ``rec_start + j rec_every``, counted from 1 within the call; a ``rec`` of zero
    samples records nothing and makes one pass call per window), the slots that failed in
    the window found (:func:`_window_failed`) and replayed (:func:`_replay_window`), the
    trapezoid closed, slots dead before the window reset to their frozen state.  Unused
    slots of a partial block repeat element lo, are dead from the start and are never
    written out.  Work rows: the module's ``_W_*`` layout.
    """
    _prefer_wide_vectors()
    n = hi - lo
    bb = 0.25 * h * h
    gg = 0.5 * h
    full = n == BK
    n_chunks = (n + _VL - 1) // _VL
    n_rec = rec.shape[1]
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
        k0 = w * n_sub  # substeps done before this window
        kw = 0
        while kw < n_sub:  # the pass, in pieces that end at the recorded substeps
            k_rec, jr = _next_record(k0 + kw, rec_start, rec_every, n_rec)
            m = n_sub - kw
            if jr < n_rec and k_rec - k0 - kw <= m:
                m = k_rec - k0 - kw
            else:
                jr = n_rec
            _block_pass(wk, m, n_chunks, h, bb, gg)
            kw += m
            if jr < n_rec:
                _record_rows(wk, lo, n, rec, jr)
        any_hit = False
        for j in range(BK):  # (slots dead before the window are not looked at)
            hit = (wk[_W_FAIL * BK + j] < 0.0) and _window_failed(wk, j, theta_limit, y_limit)
            wk[_W_HIT * BK + j] = 1.0 if hit else 0.0
            any_hit |= hit
        if any_hit:
            _replay_window(wk, k0, n_sub, n_chunks, h, bb, gg, theta_limit, y_limit)
        o = (_W_STATS + S_THETADOT_SQ) * BK
        for j in range(BK):
            v0 = wk[(_W_XS0 + X_THETADOT) * BK + j]
            vn = wk[X_THETADOT * BK + j]
            wk[o + j] = _trapezoid_close(gg, wk[o + j], v0, vn)
        for j in range(BK):
            if wk[_W_HIT * BK + j] > 0.0:  # failed in this window (replayed)
                f = wk[_W_FAIL * BK + j]
                if f == float(k0):  # at its first substep: nothing integrated
                    wk[o + j] = 0.0
                if (j < n) & (f >= 0.0) & (n_rec > 0):  # its samples after the failure
                    k_rec, jr = _next_record(int(f), rec_start, rec_every, n_rec)
                    while (jr < n_rec) & (k_rec <= k0 + n_sub):
                        for c in range(N_REC):
                            rec[np.uint64(lo + j), jr, c] = np.nan
                        k_rec += rec_every
                        jr += 1
            elif wk[_W_FAIL * BK + j] >= 0.0:  # dead before this window: back to its frozen state
                for r in range(_N_LSTATE):
                    wk[r * BK + j] = wk[(_W_XS0 + r) * BK + j]
                for r in range(_W_STATS, _N_LANE):
                    wk[r * BK + j] = 0.0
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
def _run_blocks(x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step, theta_limit,
                y_limit, wk):  # type: ignore[no-untyped-def]
    """Blocks of BK elements in threads; wk is (n_blocks, _WK_LEN)."""
    B = x.shape[0]
    nblk = (B + BK - 1) // BK
    for ib in nb.prange(nblk):
        _prefer_wide_vectors()  # (the loop body is compiled as its own function)
        lo = ib * BK
        hi = min(B, lo + BK)
        _integrate_block(lo, hi, x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
                         theta_limit, y_limit, wk[ib])


@nb.njit(**JIT)
def _run_blocks_serial(x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats, acc_out, fail_step,
                       theta_limit, y_limit, wk):  # type: ignore[no-untyped-def]
    """:func:`_run_blocks` on the calling thread (the thread policy asked for one thread)."""
    B = x.shape[0]
    for ib in range((B + BK - 1) // BK):
        lo = ib * BK
        _integrate_block(lo, min(B, lo + BK), x, coef, V, csh, h, n_sub, rec_start, rec_every, rec, stats,
                         acc_out, fail_step, theta_limit, y_limit, wk[ib])


@nb.njit(**JIT)
def _equilibrium_batch(x, coef, V, csh, out):  # type: ignore[no-untyped-def]
    """Equilibrium accelerations (eqs. 1-2) of every element into out (B, N_ACC)."""
    for b in range(x.shape[0]):
        out[b, A_Y], out[b, A_THETA] = _equilibrium(_coef_tuple(coef[b], 0, 1), V[b], csh[b], x[b, X_Y],
                                                    x[b, X_THETA], x[b, X_YDOT], x[b, X_THETADOT], x[b, X_DELTA])

