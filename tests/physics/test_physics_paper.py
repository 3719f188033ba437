"""The paper's free-play results and the model's properties.

Expected numbers: docs/physics.md, section "Reading of the paper: results to reproduce", and
docs/physics.md, section "Properties of the model".

Baseline: theta_fp = 5e-4 rad, C_Sh = 50 N m s/rad, the paper's initial condition, 20 s runs,
metrics over the last 1 s (``steady_state()``).  Also: homogeneity in theta_fp (exact
scaling), and failure handling / input validation of the simulation front ends.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from shimmy_env.physics import KMH, NLGParams, paper_initial_state, simulate, simulate_batch, sweep

FP = 5e-4
G = 9.80665
P = NLGParams(theta_fp=FP, C_Sh=50.0)
LCO_SPEEDS = np.arange(65.0, 176.0, 5.0)  # 65 ... 175 km/h
SPEEDS = np.r_[60.0, LCO_SPEEDS, 180.0]


@pytest.fixture(scope="module")
def scan():
    """One batched 20-s sweep over 60, 65, ..., 175, 180 km/h."""
    s = sweep(P, SPEEDS * KMH, t_end=20.0)
    assert s.classification.shape == (SPEEDS.size, 1, 1)
    return s


def _at(s, v_kmh: float, name: str):
    i = int(np.flatnonzero(np.isclose(s.speeds_kmh, v_kmh))[0])
    return getattr(s, name)[i, 0, 0]


def test_scan_runs_20_s(scan) -> None:
    assert scan.t_end >= 20.0 and scan.t_end < 20.1


def test_60_kmh_decays(scan) -> None:
    # below the steering-free critical speed (63.3 km/h) the response dies out inside the gap
    assert _at(scan, 60.0, "classification") == "decay"
    assert _at(scan, 60.0, "theta_amplitude_rad") < 0.1 * FP
    # and it keeps shrinking: envelope over [19, 20] s well below the one over [14, 15] s
    r = simulate(P, 60 * KMH, 20.0)
    env = r.batch.window_stats[0, :, 1]
    t = r.batch.window_t
    late = env[(t > 19.0) & (t <= 20.0)].max()
    mid = env[(t > 14.0) & (t <= 15.0)].max()
    assert late < 0.2 * mid, (late, mid)


@pytest.mark.parametrize("v_kmh", LCO_SPEEDS)
def test_small_lco_65_to_175(scan, v_kmh: float) -> None:
    assert _at(scan, v_kmh, "classification") == "lco"
    ratio = _at(scan, v_kmh, "theta_amplitude_rad") / FP
    assert 1.0 <= ratio <= 1.3, ratio  # theta ~ 1.1 theta_fp: just outside the gap
    assert _at(scan, v_kmh, "hub_accel_peak_g") < 0.5


def test_180_kmh_large_lco(scan) -> None:
    """The paper's 'divergence above 175 km/h' is the jump to the large limit cycle
    (docs/physics.md, section "Bounded below the linear critical speed")."""
    assert _at(scan, 180.0, "classification") == "lco"
    ratio = _at(scan, 180.0, "theta_amplitude_rad") / FP
    assert ratio > 2.0, ratio
    assert ratio < 4.0, ratio  # bounded: theta ~ 2.7 theta_fp
    assert _at(scan, 180.0, "hub_accel_peak_g") > 10 * _at(scan, 175.0, "hub_accel_peak_g")


def test_lco_at_65_kmh_is_the_steering_free_torsional_mode(scan) -> None:
    # docs/physics.md: the LCO at 65 km/h oscillates at ~10.65 Hz (10.68 Hz nominal)
    assert _at(scan, 65.0, "frequency_hz") == pytest.approx(10.65, abs=0.1)


def test_peak_hub_acceleration_150_kmh() -> None:
    m = simulate(P, 150 * KMH, 20.0).steady_state()
    assert m.classification == "lco"
    assert m.hub_accel_peak_g == pytest.approx(0.125, rel=0.01)


def test_peak_hub_acceleration_150_kmh_large_free_play() -> None:
    m = simulate(P.replace(theta_fp=5e-3), 150 * KMH, 20.0).steady_state()
    assert m.classification == "lco"
    assert m.hub_accel_peak_g == pytest.approx(1.25, rel=0.01)


def test_stronger_damper_suppresses_lco_at_150_kmh() -> None:
    r = simulate(P.replace(C_Sh=150.0), 150 * KMH, 20.0)
    m = r.steady_state()
    assert m.classification == "decay"
    assert m.hub_accel_peak_g < 1e-3  # paper: 0.12 g -> 0.001 g
    assert m.theta_amplitude_rad < 1e-3 * FP
    # docs/physics.md: the envelope passes 0.001 g near t ~ 3 s
    hub_g = r.batch.window_stats[0, :, 3] / G
    t_cross = r.batch.window_t[np.argmax(hub_g < 1e-3)]
    assert 2.0 < t_cross < 4.0, t_cross


def test_two_limit_cycles_coexist_at_170_kmh() -> None:
    """Between ~158 and 178 km/h the paper IC lands on the small LCO and a 10x larger IC on
    the large one (docs/physics.md, section "Two coexisting limit cycles")."""
    x0 = paper_initial_state(P)
    b = simulate_batch(P, [170 * KMH, 170 * KMH], 20.0, initial_state=np.stack([x0, 10 * x0]))
    small, large = (m.theta_amplitude_rad / FP for m in b.steady_state())
    assert 1.0 < small < 1.3, small
    assert large > 2.0, large


def _linear_system(p: NLGParams, V: float) -> tuple[np.ndarray, np.ndarray]:
    """Steering-locked linear state matrix (eqs. 1-5, written out here) and the column
    through which a steering moment u enters: x' = A x + b u."""
    I = p.I_cg + p.m * p.L_cg**2  # noqa: E741
    w_s = math.sqrt(p.K_S / p.m)
    K_t, C_S, C_t = I * (p.Omega * w_s) ** 2, 2 * p.Cbar_S * p.m * w_s, 2 * p.Cbar_theta * I * p.Omega * w_s
    FN = np.array([0.0, p.C_Delta * V, p.C_Delta, p.C_Delta * p.L, p.K_Delta])
    rows = np.vstack([-(np.array([p.K_S, 0, C_S, 0, 0]) + FN),
                      -(np.array([0, K_t, 0, C_t + p.C_Sh, 0]) + p.L * FN)])
    M = np.array([[p.m, p.m * p.L_cg], [p.m * p.L_cg, I]])
    A = np.zeros((5, 5))
    A[0, 2] = A[1, 3] = 1.0
    A[2:4] = np.linalg.solve(M, rows)
    A[4] = [0.0, V, 1.0, p.L, 0.0]
    b = np.zeros(5)
    b[2:4] = np.linalg.solve(M, [0.0, 1.0])
    return A, b


@pytest.mark.parametrize("v_kmh", [200.0, 240.0, 260.0])
def test_no_divergence_below_linear_critical_speed(v_kmh: float) -> None:
    """docs/physics.md, section "Bounded below the linear critical speed":
    M_theta = K_theta theta - K_theta sat(theta), |sat| <= theta_fp, so
    theta(t) = theta_lin(t) + int_0^t g(s) u(t - s) ds with g the theta impulse response of
    the (stable) linear system and |u| <= K_theta theta_fp.  Hence, independently of the
    integrator, |theta(t)| <= |theta_lin(t)| + K_theta theta_fp ||g||_1."""
    r = simulate(P, v_kmh * KMH, 20.0, theta_limit=0.1)
    assert not r.failed
    m = r.steady_state()
    assert m.classification == "lco"
    A, b = _linear_system(P, v_kmh * KMH)
    lam, vec = np.linalg.eig(A)
    assert lam.real.max() < 0
    # ||g||_1 by the trapezoid on a fine grid (170 points per 29.6-Hz cycle) to 40 e-folds
    s = np.arange(0.0, 40.0 / -lam.real.max(), 2e-4)
    w = np.linalg.solve(vec, b) * vec[1]
    g = np.abs((w[:, None] * np.exp(np.outer(lam, s))).sum(axis=0).real)
    g_l1 = 2e-4 * (g.sum() - 0.5 * g[0])
    K_t = (P.I_cg + P.m * P.L_cg**2) * (P.Omega * math.sqrt(P.K_S / P.m)) ** 2
    late = r.t >= r.t[-1] - 1.0
    theta_lin = ((np.linalg.solve(vec, r.state[0]) * vec[1])[:, None] * np.exp(np.outer(lam, r.t[late]))).sum(0).real
    bound = np.abs(theta_lin).max() + K_t * FP * g_l1
    assert np.abs(r.theta[late]).max() <= 1.001 * bound, (np.abs(r.theta[late]).max() / FP, bound / FP)
    assert np.abs(r.theta[late]).max() > 2 * FP  # the large limit cycle, not a decay


def test_large_lco_grows_with_speed() -> None:
    b = simulate_batch(P, np.array([185.0, 200.0, 220.0, 240.0]) * KMH, 20.0)
    amp = np.array([m.theta_amplitude_rad for m in b.steady_state()]) / FP
    assert not b.failed.any() and np.all(np.diff(amp) > 0), amp
    assert amp[0] > 2.0


# ========================================================================== homogeneity
@pytest.mark.parametrize("v_kmh", [60.0, 150.0, 180.0])
@pytest.mark.parametrize("c", [10.0, 0.37])
def test_homogeneity_in_free_play(v_kmh: float, c: float) -> None:
    """Scaling theta_fp and the IC by c scales every response by c (docs/physics.md, section
    "Homogeneity in the free play")."""
    r1 = simulate(P, v_kmh * KMH, 5.0)
    rc = simulate(P.replace(theta_fp=c * FP), v_kmh * KMH, 5.0, initial_state=c * paper_initial_state(P))
    np.testing.assert_array_equal(rc.t, r1.t)
    for name in ("y", "theta", "Delta", "hub_accel", "y_dot", "theta_dot"):
        a, b = getattr(rc, name), c * getattr(r1, name)
        err = np.abs(a - b).max() / np.abs(b).max()
        assert err < 1e-9, (name, err)
    # scaling only the free play (not the IC) is a different response: the check has teeth
    rfp = simulate(P.replace(theta_fp=c * FP), v_kmh * KMH, 5.0, initial_state=paper_initial_state(P))
    assert np.abs(rfp.y * c - c * r1.y).max() / np.abs(c * r1.y).max() > 1e-3


# ====================================================================== failure handling
def test_run_above_linear_critical_speed_fails_cleanly() -> None:
    limit = 0.01
    r = simulate(P, 300 * KMH, 20.0, theta_limit=limit)
    assert r.batch.linear_growth_rate[0] > 0
    assert r.failed
    assert r.t[-1] < 20.0  # stopped early
    for name in ("t", "y", "theta", "y_dot", "theta_dot", "Delta", "hub_accel", "C_Sh", "V"):
        arr = getattr(r, name)
        assert arr.size == r.t.size and np.all(np.isfinite(arr)), name
    assert np.abs(r.theta).max() <= limit
    assert np.abs(r.theta).max() > 0.5 * limit  # it got there by growing
    assert np.all(np.isfinite(r.batch.final_state))
    np.testing.assert_array_equal(r.batch.final_state[0], r.state[-1])
    assert np.all(np.isfinite(r.batch.window_stats))
    assert r.steady_state().classification == "diverge"
    # in a batch the failing run stops and the others go on
    b = simulate_batch(P, np.array([150.0, 300.0]) * KMH, 20.0, theta_limit=limit)
    assert list(b.failed) == [False, True]
    assert np.all(np.isfinite(b.final_state)) and np.all(np.isfinite(b.window_stats))
    before = b.tail_t / b.dt <= b.fail_step[1]
    assert np.all(np.isfinite(b.tail[0])) and np.all(np.isfinite(b.tail[1][before]))
    assert [m.classification for m in b.steady_state()] == ["lco", "diverge"]


def test_linear_model_above_critical_speed_fails_too() -> None:
    r = simulate(NLGParams(), 300 * KMH, 20.0, theta_limit=0.01)
    assert r.failed and np.all(np.isfinite(r.state)) and np.all(np.isfinite(r.hub_accel))


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        (dict(t_end=-1.0), "-1"),
        (dict(t_end=0.0), "t_end"),
        (dict(t_end=math.nan), "nan"),
        (dict(V=math.nan), "nan"),
        (dict(V=-10.0), "-10"),
        (dict(initial_state=np.zeros(4)), "initial_state"),
        (dict(initial_state=np.zeros((2, 5))), "initial_state"),
        (dict(initial_state=[0.0, 0.0, math.nan, 0.0, 0.0]), "nan"),
        (dict(C_Sh=-5.0), "-5"),
        (dict(dtau=0.0), "dtau"),
    ],
)
def test_simulate_rejects_bad_inputs(kwargs: dict, needle: str) -> None:
    args = dict(V=150 * KMH, t_end=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError) as e:
        simulate(P, **args)  # type: ignore[arg-type]
    assert needle in str(e.value), str(e.value)


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        (dict(t_end=-1.0), "-1"),
        (dict(V=[10.0, math.nan]), "nan"),
        (dict(initial_state=np.zeros(4)), "initial_state"),
        (dict(theta_fp=-1e-3), "theta_fp"),
        (dict(C_Sh=[-1.0, 2.0]), "C_Sh"),
    ],
)
def test_simulate_batch_rejects_bad_inputs(kwargs: dict, needle: str) -> None:
    args = dict(V=[10.0, 20.0], t_end=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError) as e:
        simulate_batch(P, **args)  # type: ignore[arg-type]
    assert needle in str(e.value), str(e.value)
