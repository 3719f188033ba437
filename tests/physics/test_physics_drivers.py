"""Named columns, the one hub-acceleration formula, the block driver's failure replay, one
answer per episode whatever the batch, threads and recording, and the thread policy
(issue #10 layout of the physics, issue #26)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import numba as nb
import numpy as np
import pytest

from shimmy_env import physics as ph
from shimmy_env.physics import (
    BLOCK_MIN_BATCH,
    COEF_INDEX,
    COEF_NAMES,
    KMH,
    REC_INDEX,
    REC_NAMES,
    STAT_INDEX,
    STAT_NAMES,
    STATE_INDEX,
    STATE_NAMES,
    NLGParams,
    bind_windows,
    hub_accel,
    hub_acceleration,
    pack_coefficients,
    paper_initial_state,
    run_windows,
    simulate,
    threads,
)

PHYSICS = Path(__file__).resolve().parents[2] / "shimmy_env" / "physics"


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


# ------------------------------------------------------------------------- named columns
@pytest.mark.parametrize("names, index", [(COEF_NAMES, COEF_INDEX), (STATE_NAMES, STATE_INDEX),
                                          (STAT_NAMES, STAT_INDEX), (REC_NAMES, REC_INDEX)])
def test_index_dicts_follow_the_names(names: tuple[str, ...], index: dict[str, int]) -> None:
    assert list(index) == list(names)
    assert [index[n] for n in names] == list(range(len(names)))


def test_packed_coefficients_by_name() -> None:
    p = NLGParams(theta_fp=7e-4, C_Sh=12.0)
    coef = pack_coefficients([p, p.replace(theta_fp=1e-3)])
    for name, col in COEF_INDEX.items():
        assert coef[0, col] == getattr(p, name), name
    assert coef[1, COEF_INDEX["theta_fp"]] == 1e-3
    free = pack_coefficients(p, steering_free=True)
    assert free[0, COEF_INDEX["K_theta"]] == 0.0 and free[0, COEF_INDEX["C_theta"]] == p.C_theta


def test_records_start_with_the_state() -> None:
    assert REC_NAMES[: len(STATE_NAMES)] == STATE_NAMES and REC_NAMES[-1] == "hub_accel"


def test_no_raw_coefficient_columns_in_physics() -> None:
    """Physics code names the packed-coefficient columns (``coef[:, 10]`` was the free play)."""
    pat = re.compile(r"coef\w*\[[^\]]*,\s*\d+\s*\]")
    hits = [f"{p.name}: {m.group(0)}" for p in PHYSICS.glob("*.py") for m in pat.finditer(p.read_text())]
    assert hits == []


# ------------------------------------------------------------------------ hub acceleration
def test_hub_accel_is_the_model_formula() -> None:
    @nb.njit
    def from_kernel(ay: float, at: float, L: float) -> float:
        return hub_accel(ay, at, L)

    assert from_kernel(1.5, -2.0, 0.25) == hub_accel(1.5, -2.0, 0.25) == 1.5 + 0.25 * -2.0


def test_recorded_hub_channel_is_hub_acceleration_of_the_recorded_state() -> None:
    """The recorded hub channel is y'' + L theta'' of the end-of-step equilibrium, i.e.
    :func:`hub_acceleration` (eqs. 1-5 on the state) of every recorded state; free-play
    crossings included."""
    p = NLGParams(theta_fp=5e-4, C_Sh=20.0)
    V = 150 * KMH
    r = simulate(p, V, 0.3, record_every=7)
    assert np.any(np.abs(r.theta) < p.theta_fp) and np.any(np.abs(r.theta) > p.theta_fp)
    ref = np.array([hub_acceleration(x, p, V) for x in r.state])
    assert _rel(r.hub_accel, ref) < 1e-9


def test_final_accelerations_give_the_last_recorded_hub() -> None:
    p = NLGParams(theta_fp=5e-4)
    coef = pack_coefficients(p)
    x = np.ascontiguousarray(paper_initial_state(p, 5.0)[None])
    W, n_sub = 3, 40
    rec = np.zeros((1, W * n_sub, len(REC_NAMES)))
    _, acc, _ = run_windows(x, coef, np.full((1, W), 100 * KMH), np.full((1, W), 30.0), 1e-4, n_sub, rec=rec)
    np.testing.assert_array_equal(rec[0, -1, : len(STATE_NAMES)], x[0])
    hub = ph.model._hub(acc[0, 0], acc[0, 1], p.L)
    assert rec[0, -1, REC_INDEX["hub_accel"]] == pytest.approx(hub, rel=1e-14)


# ------------------------------------------------------------------------------- drivers
def _case(B: int, W: int, seed: int = 3) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    p = NLGParams()
    coef = pack_coefficients([p.replace(theta_fp=f) for f in rng.choice([0.0, 5e-4, 2e-3], size=B)])
    Vw = np.ascontiguousarray(rng.uniform(20, 340, size=(B, W)) * KMH)
    Cw = np.ascontiguousarray(rng.uniform(0, 200, size=(B, W)))
    x0 = np.ascontiguousarray(np.tile(paper_initial_state(p), (B, 1)) * rng.uniform(-40, 40, size=(B, 1)))
    return x0, coef, Vw, Cw


def _run(x0: np.ndarray, coef: np.ndarray, Vw: np.ndarray, Cw: np.ndarray, n_sub: int,
         **kw: object) -> tuple[np.ndarray, ...]:
    x = x0.copy()
    stats = np.zeros((x.shape[0], Vw.shape[1], len(STAT_NAMES)))
    _, acc, fail = run_windows(x, coef, Vw, Cw, 6.4e-5, n_sub, stats=stats, theta_limit=0.03, y_limit=0.02,
                               **kw)  # type: ignore[arg-type]
    return x, stats, acc.copy(), fail.copy()


def test_bound_and_unbound_drivers_are_bit_identical() -> None:
    x0, coef, Vw, Cw = _case(1, 10)
    ref = _run(x0, coef, Vw, Cw, 31)  # one element, nothing recorded: the block driver
    x = x0.copy()
    stats = np.zeros_like(ref[1])
    acc = np.zeros((1, 2))
    fail = np.zeros(1, dtype=np.int64)
    bind_windows(x, coef, Vw, Cw, 6.4e-5, 31, stats=stats, acc_out=acc, fail_step=fail, theta_limit=0.03,
                 y_limit=0.02)()
    for a, b in zip((x, stats, acc, fail), ref):
        np.testing.assert_array_equal(a, b)


def _check_replay(x0: np.ndarray, coef: np.ndarray, Vw: np.ndarray, Cw: np.ndarray, n_sub: int,
                  theta_limit: float, y_limit: float) -> np.ndarray:
    """Run with the bounds and without (recorded every substep); assert that each failing
    element stopped at the first substep of its unbounded path beyond a bound, with that
    path's state before it, its samples up to it and NaN after, the unbounded run's
    statistics before the failing window and the maxima of its good substeps in it.
    Returns fail_step."""
    B, W = Vw.shape
    free = x0.copy()
    rec_free = np.zeros((B, W * n_sub, len(REC_NAMES)))
    free_stats = np.zeros((B, W, len(STAT_NAMES)))
    _, _, free_fail = run_windows(free, coef, Vw, Cw, 6.4e-5, n_sub, rec=rec_free, stats=free_stats,
                                  theta_limit=1.0, y_limit=1.0)
    assert np.all(free_fail < 0)
    x = x0.copy()
    rec = np.zeros_like(rec_free)
    stats = np.zeros_like(free_stats)
    _, _, fail = run_windows(x, coef, Vw, Cw, 6.4e-5, n_sub, rec=rec, stats=stats, theta_limit=theta_limit,
                             y_limit=y_limit)
    for b in range(B):
        out = (np.abs(rec_free[b, :, REC_INDEX["theta"]]) > theta_limit) \
            | (np.abs(rec_free[b, :, REC_INDEX["y"]]) > y_limit)
        if fail[b] < 0:
            assert not out.any()
            np.testing.assert_array_equal(x[b], free[b])
            np.testing.assert_array_equal(rec[b], rec_free[b])
            continue
        k = int(fail[b])
        assert k == int(np.argmax(out))  # the first substep end beyond a bound (0-based)
        np.testing.assert_array_equal(x[b], x0[b] if k == 0 else rec_free[b, k - 1, : len(STATE_NAMES)])
        np.testing.assert_array_equal(rec[b, :k], rec_free[b, :k])
        assert np.all(np.isnan(rec[b, k:]))
        wf = k // n_sub
        np.testing.assert_array_equal(stats[b, :wf], free_stats[b, :wf])
        good = rec_free[b, wf * n_sub:k]  # the failing window's good substep ends
        for name, col in (("y_absmax", "y"), ("theta_absmax", "theta"), ("Delta_absmax", "Delta"),
                          ("hub_accel_absmax", "hub_accel")):
            expect = np.abs(good[:, REC_INDEX[col]]).max() if good.size else 0.0
            assert stats[b, wf, STAT_INDEX[name]] == expect, (b, name)
        if k == wf * n_sub:  # failed at the window's first substep: nothing integrated
            assert stats[b, wf, STAT_INDEX["theta_dot_sq_int"]] == 0.0
    return fail


def test_failure_replay_retraces_the_path_of_the_window() -> None:
    """The failure replay runs the window pass itself again: a failing element stops at the
    first substep of its own unbounded path that leaves the bounds, with that path's state
    before it, bit for bit (a full block and a partial one; failures anywhere in a window,
    and at a window's first substep)."""
    n_sub = 31
    x0, coef, Vw, Cw = _case(70, 10, seed=5)
    fail = _check_replay(x0, coef, Vw, Cw, n_sub, 0.03, 0.02)
    assert 5 <= np.count_nonzero(fail >= 0) < 65 and np.any(fail % n_sub != 0)
    # a bound that element 3 first crosses at the first substep of a window (a new maximum
    # of |theta| there), the others wherever they cross it
    x0 = x0 * 0.1
    free = x0.copy()
    rec = np.zeros((70, 10 * n_sub, len(REC_NAMES)))
    run_windows(free, coef, Vw, Cw, 6.4e-5, n_sub, rec=rec, theta_limit=1.0, y_limit=1.0)
    th = np.abs(rec[3, :, REC_INDEX["theta"]])
    peak = np.maximum.accumulate(th)
    s = next(k for k in range(n_sub, th.size, n_sub) if th[k] > peak[k - 1])
    fail = _check_replay(x0, coef, Vw, Cw, n_sub, 0.5 * (peak[s - 1] + th[s]), 1.0)
    assert fail[3] == s and np.count_nonzero(fail >= 0) > 1


# ------------------------------------------------------------------------- thread policy
@pytest.fixture
def policy() -> Iterator[None]:
    yield
    threads.set_num_threads(None)


def test_thread_policy_default_is_by_batch_size(policy: None) -> None:
    if threads._env is not None:
        pytest.skip(f"{threads.ENV_VAR} is set")
    assert threads.plan(BLOCK_MIN_BATCH, BLOCK_MIN_BATCH) == (True, None)
    assert threads.plan(BLOCK_MIN_BATCH - 1, BLOCK_MIN_BATCH) == (False, None)
    assert threads.get_num_threads() == nb.get_num_threads()


def test_thread_policy_knob(policy: None) -> None:
    threads.set_num_threads(1)
    assert threads.plan(10_000, 1) == (False, None) and threads.get_num_threads() == 1
    threads.set_num_threads(10_000)
    threaded, n = threads.plan(10_000, 1)
    assert threaded and n == nb.config.NUMBA_NUM_THREADS == threads.get_num_threads()  # type: ignore[attr-defined]
    for bad in (0, -2, 1.5, "x"):
        with pytest.raises(ValueError, match="whole number of threads"):
            threads.set_num_threads(bad)  # type: ignore[arg-type]


def test_thread_count_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(threads.ENV_VAR, " 3 ")
    assert threads._from_env() == 3
    monkeypatch.setenv(threads.ENV_VAR, "")
    assert threads._from_env() is None
    monkeypatch.setenv(threads.ENV_VAR, "two")
    with pytest.raises(ValueError, match=threads.ENV_VAR):
        threads._from_env()


def test_serial_policy_runs_the_block_driver_on_the_calling_thread(policy: None) -> None:
    """With one thread, a large batch runs the same block routine on the calling thread:
    the threaded driver's results bit for bit, failures included."""
    B = BLOCK_MIN_BATCH + 3
    x0, coef, Vw, Cw = _case(B, 6)
    ref = _run(x0, coef, Vw, Cw, 32, parallel=True)
    threads.set_num_threads(1)
    got = _run(x0, coef, Vw, Cw, 32)
    assert 0 < np.count_nonzero(ref[3] >= 0) < B
    for g, r in zip(got, ref):
        np.testing.assert_array_equal(g, r)


# ------------------------------------------------- one episode, one answer (issue #26)
#: Batch sizes on both sides of a block (BK = 64 elements) and of the threaded driver's
#: threshold (BLOCK_MIN_BATCH), with partial last blocks.  (Before issue #26 smaller
#: unrecorded batches, and every recorded call, ran a scalar element driver.)
BK = ph.windows.BK
_SIZES = sorted({1, BK - 1, BK, BK + 1, BLOCK_MIN_BATCH - 1, BLOCK_MIN_BATCH, 200})
_ONOFF_WINDOWS, _ONOFF_NSUB, _ONOFF_H = 400, 16, 1.25e-4  # 400 control periods of 2 ms
#: How the episodes are stepped: ``bind_windows`` (the env's path), ``run_windows``
#: unrecorded, or recorded: (first recorded substep, interval) of each window's samples.
_HOW = {"bind": None, "run": None, "rec1": (1, 1), "rec5": (3, 5)}


def _onoff_episodes(B: int, how: str) -> dict[str, np.ndarray]:
    """Episodes 0..B-1 of a chaotic on-off feedback (C_Sh = 200 while |theta'| > 2e-3 rad/s,
    else 0, decided on the float64 state every 2 ms window) in one batch of B, stepped as
    ``how`` says (``_HOW``); returns the states after every window, every window's
    statistics, the final accelerations, the failing substep after every window, the number
    of switches of the damper and (recorded) every window's samples."""
    rng = np.random.default_rng(26)
    n = max(_SIZES)
    p = NLGParams()
    coef = pack_coefficients([p.replace(theta_fp=f) for f in rng.choice([5e-4, 1e-3, 5e-3], size=n)])[:B]
    x = np.ascontiguousarray((np.tile(paper_initial_state(p), (n, 1)) * rng.uniform(-20, 20, size=(n, 1)))[:B])
    V = np.ascontiguousarray((rng.uniform(60, 340, size=(n, 1)) * KMH)[:B])
    c = np.zeros((B, 1))
    stats = np.zeros((B, 1, len(STAT_NAMES)))
    acc = np.zeros((B, 2))
    fail = np.zeros(B, dtype=np.int64)
    lim = {"theta_limit": 0.035, "y_limit": 0.05}  # about a fifth of the episodes fail
    step = bind_windows(x, coef, V, c, _ONOFF_H, _ONOFF_NSUB, stats=stats, acc_out=acc, fail_step=fail, **lim) \
        if how == "bind" else None
    start_every = _HOW[how]
    n_rec = 0 if start_every is None else (_ONOFF_NSUB - start_every[0]) // start_every[1] + 1
    rec = np.zeros((B, n_rec, len(REC_NAMES)))
    out = {"state": np.zeros((B, _ONOFF_WINDOWS, len(STATE_NAMES))),
           "stats": np.zeros((B, _ONOFF_WINDOWS, len(STAT_NAMES))),
           "fail": np.zeros((B, _ONOFF_WINDOWS), dtype=np.int64), "switches": np.zeros(B, dtype=np.int64),
           "samples": np.zeros((B, _ONOFF_WINDOWS, n_rec, len(REC_NAMES)))}
    for w in range(_ONOFF_WINDOWS):
        new = np.where(np.abs(x[:, STATE_INDEX["theta_dot"]]) > 2e-3, 200.0, 0.0)
        out["switches"] += (new != c[:, 0]) & (w > 0)
        c[:, 0] = new
        if step is not None:
            step()
        elif start_every is None:
            run_windows(x, coef, V, c, _ONOFF_H, _ONOFF_NSUB, stats=stats, acc_out=acc, fail_step=fail, **lim)
        else:
            run_windows(x, coef, V, c, _ONOFF_H, _ONOFF_NSUB, rec=rec, rec_start=start_every[0],
                        rec_every=start_every[1], stats=stats, acc_out=acc, fail_step=fail, **lim)
            out["samples"][:, w] = rec
        out["state"][:, w] = x
        out["stats"][:, w] = stats[:, 0]
        out["fail"][:, w] = fail
    out["acc"] = acc.copy()
    return out


@pytest.mark.parametrize("how, n_threads", [("bind", None), ("bind", 1), ("bind", 2), ("run", None), ("run", 1),
                                             ("run", 2), ("rec1", None), ("rec5", 1), ("rec5", 2)])
def test_an_onoff_episode_is_bit_identical_whatever_its_batch_threads_and_recording(
        policy: None, how: str, n_threads: int | None) -> None:
    """One episode, one answer: the float64 state, accelerations, window statistics and
    failures of every episode after each of 400 on-off windows are the same bit for bit
    in batches on both sides of a block and of the threaded driver's threshold, for any
    thread count, and whether samples are recorded or not (the reference: the env's path,
    ``bind_windows``, in the largest batch).  Recorded samples are the same in every batch
    too.  (The on-off law turns a last-bit difference into a different switching sequence
    within a few hundred windows; before issue #26 recorded calls ran a scalar element
    driver, which differed.)"""
    threads.set_num_threads(n_threads)
    ref = _onoff_episodes(_SIZES[-1], "bind")
    assert ref["switches"].mean() > 20  # a chattering law: many switches per episode
    assert 0 < np.count_nonzero(ref["fail"][:, -1] >= 0) < _SIZES[-1]  # some episodes fail (the replay)
    big = _onoff_episodes(_SIZES[-1], how) if how != "bind" else ref
    for B in _SIZES:
        got = _onoff_episodes(B, how) if B < _SIZES[-1] else big
        for name in ("state", "stats", "acc", "fail", "switches"):
            np.testing.assert_array_equal(got[name], ref[name][:B], err_msg=f"{name}, B = {B}, {how}, "
                                                                             f"threads {n_threads}")
        np.testing.assert_array_equal(got["samples"], big["samples"][:B], err_msg=f"samples, B = {B}, {how}")


def test_recorded_samples_are_the_path_of_the_unrecorded_run() -> None:
    """Samples recorded every substep of the on-off episodes (one call per window): each
    window's last sample is the state after it (bit for bit) and its maxima are its
    samples'; in the window where an episode first fails, the samples up to the failing
    substep are finite, the last of them is the state the call returns, and the rest NaN."""
    got = _onoff_episodes(BK + 1, "rec1")
    failed = got["fail"] >= 0
    assert np.count_nonzero(failed.any(axis=1)) >= 3
    state_cols = slice(0, len(STATE_NAMES))
    for b in range(BK + 1):
        wf = int(np.argmax(failed[b])) if failed[b].any() else _ONOFF_WINDOWS  # first failing window
        smp = got["samples"][b]
        assert not np.isnan(smp[:wf]).any()
        np.testing.assert_array_equal(smp[:wf, -1, state_cols], got["state"][b, :wf])
        for name, col in (("y_absmax", "y"), ("theta_absmax", "theta"), ("hub_accel_absmax", "hub_accel")):
            np.testing.assert_array_equal(got["stats"][b, :wf, STAT_INDEX[name]],
                                          np.abs(smp[:wf, :, REC_INDEX[col]]).max(axis=1))
        if wf < _ONOFF_WINDOWS:
            k = int(got["fail"][b, wf])  # substeps of that window before the failing one
            assert not np.isnan(smp[wf, :k]).any() and np.isnan(smp[wf, k:]).all()
            last = smp[wf, k - 1, state_cols] if k else (got["state"][b, wf - 1] if wf else None)
            if last is not None:
                np.testing.assert_array_equal(got["state"][b, wf], last)


@pytest.mark.parametrize("case", ["contact_lco", "fails"])
def test_simulate_equals_the_same_run_unrecorded_in_any_batch(case: str) -> None:
    """``simulate`` (recorded every substep) gives the final state, window statistics and
    failing substep of the same windows run unrecorded, alone or as element 37 of a batch
    of 100 others, bit for bit: one long run in free-play contact (a limit cycle through
    the dead zone) and one that diverges (its last good state, fail_step and the statistics
    up to the failure)."""
    p = NLGParams(theta_fp=5e-4 if case == "contact_lco" else 1e-2)
    V, c_sh, t_end, lim = (150 * KMH, 50.0, 4.0, 0.5) if case == "contact_lco" else (330 * KMH, 5.0, 3.0, 0.03)
    r = simulate(p, V, t_end, C_Sh=c_sh, theta_limit=lim)
    assert r.failed == (case == "fails")
    if case == "contact_lco":
        assert np.any(np.abs(r.theta[-5000:]) < p.theta_fp) and np.any(np.abs(r.theta[-5000:]) > p.theta_fp)
    W, n_sub = r.batch.window_stats.shape[1], int(round(r.batch.window_t[0] / r.dt))
    rng = np.random.default_rng(37)
    B = 101
    others = rng.uniform(0.2, 3.0, size=(B, 1)) * paper_initial_state(p)
    x = np.ascontiguousarray(others)
    x[37] = paper_initial_state(p)
    coef = pack_coefficients([p] * B)
    Vw = np.ascontiguousarray(np.repeat(rng.uniform(50, 330, size=(B, 1)) * KMH, W, axis=1))
    Vw[37] = V
    Cw = np.full((B, W), c_sh)
    for sel in (slice(37, 38), slice(0, B)):
        xs = x[sel].copy()
        stats = np.zeros((xs.shape[0], W, len(STAT_NAMES)))
        _, _, fail = run_windows(xs, coef[sel], np.ascontiguousarray(Vw[sel]), np.ascontiguousarray(Cw[sel]),
                                 r.dt, n_sub, stats=stats, theta_limit=lim)
        i = 0 if xs.shape[0] == 1 else 37
        assert fail[i] == r.batch.fail_step[0]
        np.testing.assert_array_equal(xs[i], r.batch.final_state[0])
        np.testing.assert_array_equal(stats[i], r.batch.window_stats[0])
    np.testing.assert_array_equal(r.state[-1], r.batch.final_state[0])  # the last good sample


def test_every_call_runs_the_block_driver(policy: None) -> None:
    """The driver choice behind "one answer": every call, recorded or not, however small,
    runs the block driver, threaded from BLOCK_MIN_BATCH by default (or as ``parallel=``
    says), serially with 1 thread."""
    from shimmy_env.physics import drivers
    from shimmy_env.physics.windows import _driver

    for B in _SIZES:
        assert _driver(B, None)[0] is (drivers._run_blocks if B >= BLOCK_MIN_BATCH else drivers._run_blocks_serial)
        assert _driver(B, False)[0] is drivers._run_blocks_serial and _driver(B, True)[0] is drivers._run_blocks
    threads.set_num_threads(1)
    assert all(_driver(B, None)[0] is drivers._run_blocks_serial for B in _SIZES)


# ------------------------------------------------------------------------ kernel cache
def test_kernel_cache_is_stamped_with_every_kernel_source() -> None:
    """An edit of any file whose functions the cached kernels compile (e.g. newmark.py,
    inlined into drivers.py's kernels) invalidates every cached physics kernel."""
    from shimmy_env.physics import drivers, jit

    files = {p.relative_to(PHYSICS).as_posix(): p.read_text() for p in PHYSICS.rglob("*.py")}
    assert "lco/shooting.py" in files  # the scan sees the subpackages
    jitted = {name for name, text in files.items() if "njit" in text}
    assert jitted | {"model.py", "layout.py"} <= set(jit._KERNEL_SOURCES)
    try:
        loc = drivers._run_blocks_serial._cache._impl.locator
    except AttributeError:  # pragma: no cover - numba internals changed
        pytest.skip("numba's cache internals changed")
    assert type(loc).__name__.startswith("Physics")
    assert loc.get_source_stamp()[1] == jit._kernel_sources_stamp()
