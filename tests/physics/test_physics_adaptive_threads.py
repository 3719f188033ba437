"""The automatic thread policy of a bound stepper (``bind_windows``): it times the threaded
driver against the serial one and runs the faster, with the same results either way."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from shimmy_env.physics import BLOCK_MIN_BATCH, KMH, STAT_NAMES, NLGParams, bind_windows, pack_coefficients, threads
from shimmy_env.physics import windows as win


@pytest.fixture
def automatic() -> Iterator[None]:
    saved = threads._env
    threads._env = None
    threads.set_num_threads(None)
    yield
    threads._env = saved
    threads.set_num_threads(None)


def _buffers(B: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(5)
    p = NLGParams()
    coef = pack_coefficients([p.replace(theta_fp=f) for f in rng.choice([5e-4, 2e-3], size=B)])
    x = np.zeros((B, 5))
    x[:, 3] = rng.uniform(-3.0, 3.0, size=B)  # swivel-rate kicks
    return {"x": x, "coef": coef, "V": np.full((B, 1), 150 * KMH), "c_sh": np.full((B, 1), 50.0),
            "stats": np.zeros((B, 1, len(STAT_NAMES))), "acc_out": np.zeros((B, 2)),
            "fail_step": np.zeros(B, dtype=np.int64)}


def _stepper(buf: dict[str, np.ndarray]) -> object:
    return bind_windows(buf["x"], buf["coef"], buf["V"], buf["c_sh"], 6.4e-5, 31, stats=buf["stats"],
                        acc_out=buf["acc_out"], fail_step=buf["fail_step"])


def test_automatic_stepper_gives_the_serial_results(automatic: None) -> None:
    B = BLOCK_MIN_BATCH + 5
    auto_buf, serial_buf = _buffers(B), _buffers(B)
    auto = _stepper(auto_buf)
    assert isinstance(auto, win._AdaptiveStep)
    threads.set_num_threads(1)
    serial = _stepper(serial_buf)
    assert not isinstance(serial, win._AdaptiveStep)
    for _ in range(60):  # warm-up, then both drivers in use
        auto()  # type: ignore[operator]
        serial()  # type: ignore[operator]
        np.testing.assert_array_equal(auto_buf["x"], serial_buf["x"])
        np.testing.assert_array_equal(auto_buf["stats"], serial_buf["stats"])
    assert auto._calls == 60 and min(auto._mean) > 0.0  # type: ignore[attr-defined]  # both drivers timed


def test_small_batches_and_explicit_thread_counts_bind_a_plain_driver(automatic: None) -> None:
    assert not isinstance(_stepper(_buffers(8)), win._AdaptiveStep)  # below both thresholds: serial
    threads.set_num_threads(2)
    assert not isinstance(_stepper(_buffers(BLOCK_MIN_BATCH)), win._AdaptiveStep)


class _FakeClock:
    """perf_counter stand-in: each fake driver call advances it by that driver's cost."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _fake(monkeypatch: pytest.MonkeyPatch, cost: dict[str, float], calls: list[str]) -> win._AdaptiveStep:
    clock = _FakeClock()
    monkeypatch.setattr(win, "perf_counter", clock)

    def driver(name: str) -> object:
        def run(*_args: object) -> None:
            calls.append(name)
            clock.t += cost[name]
        return run

    return win._AdaptiveStep(driver("threaded"), driver("serial"), (), None)


def test_policy_follows_the_faster_driver_and_backs_off_its_probes(monkeypatch: pytest.MonkeyPatch) -> None:
    cost = {"threaded": 1.0, "serial": 1.6}  # free cores: threads win
    calls: list[str] = []
    step = _fake(monkeypatch, cost, calls)
    for _ in range(400):
        step()
    assert step.threaded
    tail = calls[-300:]
    assert 0 < tail.count("serial") <= 300 // win._AdaptiveStep._GAP_MIN  # probes only, rarer and rarer
    # another process takes a core: threaded calls stall, the stepper moves to serial ...
    cost["threaded"] = 8.0
    calls.clear()
    for _ in range(3000):
        step()
    assert not step.threaded
    # ... at once (a few calls), and probes the slow driver rarely: reaction and probes together
    # cost under 2 % of the serial run
    n_slow = calls.count("threaded")
    assert n_slow >= 2
    assert n_slow * (cost["threaded"] - cost["serial"]) < 0.02 * 3000 * cost["serial"]
    # the core is free again: a probe notices and it returns to threads
    cost["threaded"] = 1.0
    for _ in range(2 * win._AdaptiveStep._GAP_MAX + 10):
        step()
    assert step.threaded
