"""Exact periodic orbits of the free-play model: the solver itself (issue #13).

Checks: the per-region affine solution against a tight-tolerance ``solve_ivp``; a whole
orbit against ``solve_ivp`` restarted at every free-play crossing; the trivial Floquet
multiplier; homogeneity in theta_fp (solved directly in SI at two free plays); the branch
diagram at C_Sh = 50 (folds, start, end, S-shape stability) and the describing function.
Expected numbers: docs/physics.md, section "Reading of the paper: results to reproduce", and
docs/physics.md, section "Properties of the model".
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shimmy_env.physics import KMH, NLGParams, critical_speed
from shimmy_env.physics.lco.continuation import lco_diagram, orbit_on_branch
from shimmy_env.physics.lco.describing_function import df_branch
from shimmy_env.physics.lco.shooting import describing_function, flow, orbit_from_guess, pwl_system, solve_orbit

P = NLGParams()


@pytest.fixture(scope="module")
def diagram50():
    return lco_diagram(P, 50.0)


@pytest.fixture(scope="module")
def small150():
    return orbit_from_guess(P, 150 * KMH, 1.1)


def _pwl_rhs(sys_):
    def f(t, x):
        th = x[1]
        r = 1 if th > 1.0 else (-1 if th < -1.0 else 0)
        return sys_.field(x, r)

    return f


def test_affine_region_solution_matches_solve_ivp(small150) -> None:
    """Inside one region (no switching) the exponential solution is the exact affine solution."""
    sys_ = pwl_system(P, 150 * KMH)
    x0 = small150.x0
    fr = flow(sys_, x0, 1e-3)  # starts in region +1 (theta = fp rising) and stays there
    assert [s.r for s in fr.segments] == [1]
    sol = solve_ivp(lambda t, x: sys_.field(x, 1), (0, 1e-3), x0, rtol=1e-12, atol=1e-12, method="DOP853")
    np.testing.assert_allclose(fr.x_end, sol.y[:, -1], rtol=1e-9, atol=1e-9 * np.abs(x0).max())
    # the linear check: the gap region's solution is expm(A_gap t) x
    from scipy.linalg import expm

    xg = np.array([0.0, 0.2, 0.0, 10.0, 0.0])
    fr = flow(sys_, xg, 2e-3)
    assert [s.r for s in fr.segments] == [0]
    np.testing.assert_allclose(fr.x_end, expm(sys_.A[1] * 2e-3) @ xg, rtol=1e-12, atol=1e-12)


def test_orbit_is_periodic_under_solve_ivp_with_events(small150) -> None:
    """One period integrated by DOP853 (rtol 1e-12), restarted at every theta = +-fp crossing,
    returns to the section state."""
    sys_ = pwl_system(P, 150 * KMH)
    f = _pwl_rhs(sys_)
    x, t, T = small150.x0.copy(), 0.0, small150.period

    def hit_p(t, x):
        return x[1] - 1.0

    def hit_m(t, x):
        return x[1] + 1.0

    hit_p.terminal = hit_m.terminal = True  # type: ignore[attr-defined]
    n = 0
    while t < T - 1e-12 and n < 20:
        sol = solve_ivp(f, (t, T), x, rtol=1e-12, atol=1e-13, method="DOP853", events=(hit_p, hit_m))
        x, t = sol.y[:, -1], sol.t[-1]
        # step off the switching surface by a hair so the next event is the next crossing
        if t < T:
            dt = min(1e-9, T - t)
            x = x + dt * f(t, x)
            t += dt
        n += 1
    np.testing.assert_allclose(x, small150.x0, atol=1e-6 * np.abs(small150.x0).max())


def test_trivial_multiplier_and_stability(small150, diagram50) -> None:
    assert abs(small150.trivial_multiplier - 1.0) < 1e-8
    assert small150.stable and small150.multipliers.shape == (4,)
    # an unstable orbit: the middle branch of the S
    mid = next(b for b in diagram50.branches if b.symmetric and not b.stable and b.speeds_kmh.min() > 150)
    assert np.all(np.abs(mid.multipliers).max(axis=1)[1:-1] > 1.0)


def test_homogeneity_in_free_play(small150) -> None:
    """Solved directly in SI at theta_fp = 5e-4 and 5e-3: the scaled results agree to 1e-9."""
    res = []
    for fp in (5e-4, 5e-3):
        o = solve_orbit(P, 150 * KMH, small150.x0 * fp * (1 + 1e-3), small150.period * (1 + 1e-3), theta_fp=fp)
        res.append(o)
    a, b = res
    np.testing.assert_allclose(a.x0, b.x0, rtol=1e-9, atol=1e-9 * np.abs(a.x0).max())
    assert a.period == pytest.approx(b.period, rel=1e-9)
    assert a.theta_amplitude_rel == pytest.approx(b.theta_amplitude_rel, rel=1e-9)
    assert a.hub_accel_g_per_rad == pytest.approx(b.hub_accel_g_per_rad, rel=1e-9)
    np.testing.assert_allclose(a.multipliers, b.multipliers, atol=1e-9)
    # the paper's 150 km/h hub accelerations: 0.12 g at 5e-4, 1.25 g at 5e-3 (model 0.125 / 1.251 g)
    assert a.hub_accel_g_per_rad * 5e-4 == pytest.approx(0.125, abs=2e-3)
    assert b.hub_accel_g_per_rad * 5e-3 == pytest.approx(1.251, abs=2e-2)


def test_branch_diagram_c_sh_50(diagram50) -> None:
    d = diagram50
    v_sf = critical_speed(P, steering_free=True).speed_kmh
    v_lin = critical_speed(P).speed_kmh
    assert d.start_kmh == pytest.approx(v_sf) and d.end_kmh == pytest.approx(v_lin)
    assert d.start_kmh == pytest.approx(63.31, abs=0.01) and d.end_kmh == pytest.approx(266.65, abs=0.01)
    # the S: small stable up to the upper fold, unstable back to the lower fold, large stable
    assert d.upper_folds_kmh and d.lower_folds_kmh
    vu, vl = d.small_fold_kmh, d.large_fold_kmh
    assert d.folds_kmh == (vl, vu)
    assert 178.5 <= vu <= 179.5 and 157.5 <= vl <= 158.5  # brute force: 178.5 / 158.5
    assert d.coexistence_kmh == (vl, vu)
    sym = [b for b in d.branches if b.symmetric]
    big = max(sym, key=lambda b: b.theta_amplitude_rel.max())
    assert big.stable and big.theta_amplitude_rel.max() > 1e3 and big.speeds_kmh.max() < v_lin
    assert big.speeds_kmh.min() == pytest.approx(vl, abs=1e-6)
    # the symmetric branch is born at the steering-free V_cr with amplitude -> theta_fp
    first = min(sym, key=lambda b: b.speeds_kmh.min())
    assert first.speeds_kmh.min() - v_sf < 0.5 and first.theta_amplitude_rel.min() < 1.01
    # the large LCO at 180 km/h: 2.7 theta_fp, 3.4 g at 5e-4
    # (docs/physics.md, section "Bounded below the linear critical speed")
    i = np.argmin(abs(big.speeds_kmh - 180))
    assert big.theta_amplitude_rel[i] == pytest.approx(2.75, abs=0.05)
    assert big.hub_accel_g_per_rad[i] * 5e-4 == pytest.approx(3.43, abs=0.1)
    # stable pieces have every inner multiplier inside the unit circle, unstable ones one outside
    for b in d.branches:
        m = np.abs(b.multipliers).max(axis=1)[1:-1]
        assert np.all(m < 1.0) if b.stable else np.all(m > 1.0 - 1e-9)


def test_asymmetric_pair_below_the_pitchfork(diagram50) -> None:
    """The simulator's small LCO at 80-110 km/h touches one side of the free play only."""
    asym = [b for b in diagram50.branches if not b.symmetric and b.stable]
    assert asym
    b = max(asym, key=lambda b: len(b.V))
    o = orbit_on_branch(P, b, 100 * KMH)
    assert o.theta_amplitude_rel == pytest.approx(1.09949, abs=1e-4)  # simulator: 1.09948
    assert o.stable
    fr = flow(pwl_system(P, o.V), o.x0, o.period)
    assert {s.r for s in fr.segments} == {0, 1}  # never below -theta_fp


def test_describing_function() -> None:
    assert describing_function(1.0) == 0.0 and describing_function(0.5) == 0.0
    a = np.array([1.001, 1.1, 2.0, 10.0, 1e4])
    n = describing_function(a)
    assert np.all(np.diff(n) > 0) and 0 < n[0] < 1e-3 and n[-1] == pytest.approx(1.0, abs=2e-4)
    # (2/pi)(asin(u) + u sqrt(1-u^2)) at u = 1/2: the textbook value
    assert describing_function(2.0) == pytest.approx(1 - (2 / math.pi) * (math.pi / 6 + 0.5 * math.sqrt(0.75)))
    df = df_branch(P, 50.0, n_amp=150)
    assert df.speeds_kmh[0] == pytest.approx(63.31, abs=0.1)
    assert df.speeds_kmh[-1] == pytest.approx(266.65, abs=1.0)
    # the DF finds an S too, but its folds are far off (it ignores the non-sinusoidal theta)
    assert len(df.folds_kmh) == 2
    assert max(df.folds_kmh) < 170 and min(df.folds_kmh) < 130
