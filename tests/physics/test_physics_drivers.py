"""Named columns, the one hub-acceleration formula, the drivers' agreement, the failure
replay and the thread policy (issue #10 layout of the physics)."""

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


def test_block_driver_on_one_element_replays_its_failure_like_the_element_driver() -> None:
    """The block driver's failure replay is the element driver's window routine: for an
    element that fails it gives the same failing substep, last good state and statistics
    of the failing window (to round-off: the windows before it ran in the vector pass)."""
    from shimmy_env.physics.drivers import _run_blocks_serial
    from shimmy_env.physics.windows import _block_work

    x0, coef, Vw, Cw = _case(12, 10, seed=5)
    ref = _run(x0, coef, Vw, Cw, 31, parallel=False)
    assert np.count_nonzero(ref[3] >= 0) >= 3
    for b in range(12):
        x = x0[b:b + 1].copy()
        stats = np.zeros((1, 10, len(STAT_NAMES)))
        acc = np.zeros((1, 2))
        fail = np.zeros(1, dtype=np.int64)
        _run_blocks_serial(x, coef[b:b + 1], Vw[b:b + 1], Cw[b:b + 1], 6.4e-5, 31, stats, acc, fail, 0.03, 0.02,
                           _block_work(1))
        assert fail[0] == ref[3][b]
        w_end = 10 if fail[0] < 0 else fail[0] // 31 + 1
        assert _rel(x[0], ref[0][b]) < 1e-12 and _rel(stats[0, :w_end], ref[1][b, :w_end]) < 1e-12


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
    """With one thread, a large unrecorded batch still takes the (vectorised) block driver:
    the element driver's results to round-off, failures at the same substep."""
    B = BLOCK_MIN_BATCH + 3
    x0, coef, Vw, Cw = _case(B, 6)
    ref = _run(x0, coef, Vw, Cw, 32, parallel=False)
    threads.set_num_threads(1)
    got = _run(x0, coef, Vw, Cw, 32)
    assert 0 < np.count_nonzero(ref[3] >= 0) < B
    np.testing.assert_array_equal(got[3], ref[3])
    assert _rel(got[0], ref[0]) < 1e-12 and _rel(got[2], ref[2]) < 1e-12


# ------------------------------------------------- one episode, one answer (issue #26)
#: Batch sizes on both sides of every threshold of the driver choice (PARALLEL_MIN_BATCH;
#: BLOCK_MIN_BATCH, the threaded block driver's; before issue #26 smaller unrecorded batches
#: ran the element driver) and with a partial last block.
_SIZES = sorted({1, ph.PARALLEL_MIN_BATCH - 1, ph.PARALLEL_MIN_BATCH, BLOCK_MIN_BATCH - 1, BLOCK_MIN_BATCH,
                 BLOCK_MIN_BATCH + ph.windows.BK + 8})
_ONOFF_WINDOWS, _ONOFF_NSUB, _ONOFF_H = 400, 16, 1.25e-4  # 400 control periods of 2 ms


def _onoff_episodes(B: int, how: str) -> tuple[np.ndarray, ...]:
    """Episodes 0..B-1 of a chaotic on-off feedback (C_Sh = 200 while |theta'| > 2e-3 rad/s,
    else 0, decided on the float64 state every 2 ms window) in one batch of B, stepped by
    ``bind_windows`` (the env's path) or ``run_windows``; returns the final states, every
    window's statistics, the accelerations, the failing substep of each window and the
    number of switches of the damper."""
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
    all_stats = np.zeros((B, _ONOFF_WINDOWS, len(STAT_NAMES)))
    all_fail = np.zeros((B, _ONOFF_WINDOWS), dtype=np.int64)
    switches = np.zeros(B, dtype=np.int64)
    for w in range(_ONOFF_WINDOWS):
        new = np.where(np.abs(x[:, STATE_INDEX["theta_dot"]]) > 2e-3, 200.0, 0.0)
        switches += (new != c[:, 0]) & (w > 0)
        c[:, 0] = new
        if step is not None:
            step()
        else:
            run_windows(x, coef, V, c, _ONOFF_H, _ONOFF_NSUB, stats=stats, acc_out=acc, fail_step=fail, **lim)
        all_stats[:, w] = stats[:, 0]
        all_fail[:, w] = fail
    return x, all_stats, acc, all_fail, switches


@pytest.mark.parametrize("n_threads", [None, 1, 2])
@pytest.mark.parametrize("how", ["bind", "run"])
def test_an_onoff_episode_is_bit_identical_whatever_its_batch_and_threads(policy: None, how: str,
                                                                          n_threads: int | None) -> None:
    """One episode, one answer: the float64 state, accelerations, window statistics and
    failures of every episode after 400 on-off windows are the same bit for bit in batches
    on both sides of every driver threshold (element driver serial and threaded, block
    driver with full and partial blocks) and for any thread count.  (The on-off law turns a
    last-bit difference into a different switching sequence within a few hundred windows.)"""
    threads.set_num_threads(n_threads)
    ref = _onoff_episodes(_SIZES[-1], how)
    assert ref[4].mean() > 20  # a chattering law: many switches per episode
    assert 0 < np.count_nonzero((ref[3] >= 0).any(axis=1)) < _SIZES[-1]  # some episodes fail (the replay)
    for B in _SIZES[:-1]:
        got = _onoff_episodes(B, how)
        for name, g, r in zip(("state", "stats", "acc", "fail", "switches"), got, ref):
            np.testing.assert_array_equal(g, r[:B], err_msg=f"{name}, B = {B}, {how}, threads {n_threads}")


def test_unrecorded_calls_of_any_size_run_the_block_driver(policy: None) -> None:
    """The driver choice behind "one answer": every unrecorded call, however small, runs the
    block driver (threaded from BLOCK_MIN_BATCH by default, or with 1 thread serially);
    recording, or ``parallel=False``, runs the element driver."""
    from shimmy_env.physics import drivers
    from shimmy_env.physics.windows import _driver

    for B in _SIZES:
        assert _driver(B, False, None)[:2] == ((drivers._run_blocks if B >= BLOCK_MIN_BATCH
                                                 else drivers._run_blocks_serial), True)
        assert _driver(B, True, None)[1] is False and _driver(B, False, False)[:2] == (drivers._run_serial, False)
    threads.set_num_threads(1)
    assert all(_driver(B, False, None)[:2] == (drivers._run_blocks_serial, True) for B in _SIZES)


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
        loc = drivers._run_serial._cache._impl.locator
    except AttributeError:  # pragma: no cover - numba internals changed
        pytest.skip("numba's cache internals changed")
    assert type(loc).__name__.startswith("Physics")
    assert loc.get_source_stamp()[1] == jit._kernel_sources_stamp()
