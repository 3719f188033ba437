"""The physics against oracles that share no code with the implementation.

The oracle model below is written from docs/physics.md, section "Reading of the paper: the
equations" (eqs. 1-5) and docs/physics.md, section "Reading of the paper: the parameters"
(reading of Table 1) using only the raw fields of ``NLGParams``; it does not call
``model.state_matrix``, ``model.derivative`` or the derived properties of ``NLGParams``.

Checks
------
* the state matrix, the RHS and the hub acceleration of the implementation equal the oracle's;
* linear critical speeds (eigenvalues of the oracle matrix) equal the values of
  docs/physics.md, section "Critical speeds" and ``critical_speed``;
* linear case: the integrator against the exact solution ``expm(A t) x0`` (a-priori error
  bound), its order, and the exact trapezoidal map it must equal to round-off;
* nonlinear case: the integrator against (a) an independent implicit-trapezoid stepper
  (round-off) and (b) ``solve_ivp`` (DOP853, rtol 1e-11) restarted at every free-play
  crossing, and the measured convergence order;
* the batched kernel, the serial/threaded block driver and the window/chunk split give the same
  numbers as single runs.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from shimmy_env.physics import (
    NLGParams,
    critical_speed,
    derivative,
    eigen_analysis,
    pack_coefficients,
    paper_initial_state,
    run_windows,
    simulate,
    simulate_batch,
    state_matrix,
)

KPH = 1.0 / 3.6  # km/h -> m/s (own constant)


# ============================================================================ oracle model
def oracle_coeffs(p: NLGParams) -> dict[str, float]:
    """Dimensional coefficients from the raw Table-1 fields (docs/physics.md, section "Reading of
    the paper: the parameters")."""
    I = p.I_cg + p.m * p.L_cg**2  # noqa: E741 - inertia about the swivel axis
    w_s = math.sqrt(p.K_S / p.m)
    w_t = p.Omega * w_s
    if p.damping == "ratio":
        C_S = 2.0 * p.Cbar_S * p.m * w_s
        C_t = 2.0 * p.Cbar_theta * I * w_t
    else:  # literal eq.-6 normalisation
        C_S = p.Cbar_S * p.m * w_s
        C_t = p.Cbar_theta * p.m * p.L**2 * w_s
    return dict(m=p.m, I=I, L=p.L, Lcg=p.L_cg, KS=p.K_S, CS=C_S, Kt=I * w_t**2, Ct=C_t,
                KD=p.K_Delta, CD=p.C_Delta, fp=p.theta_fp, ws=w_s, CSh=p.C_Sh)


def affine_system(c: dict[str, float], V: float, C_Sh: float, K_eff: float, M0: float):
    """x' = A x + f for x = [y, theta, y', theta', Delta] with M_theta = K_eff theta + M0.

    Each equation is written as a row of coefficients on x:
      F_N = K_D Delta + C_D (V theta + y' + L theta')                      (eqs. 4-5)
      m y'' + m L_cg theta'' = -(K_S y + C_S y' + F_N)                     (eq. 1)
      m L_cg y'' + I theta'' = -((C_t + C_Sh) theta' + M_theta + L F_N)    (eq. 2)
      Delta' = V theta + y' + L theta'                                     (eq. 5)
    """
    L = c["L"]
    FN = np.array([0.0, c["CD"] * V, c["CD"], c["CD"] * L, c["KD"]])
    row1 = -(np.array([c["KS"], 0.0, c["CS"], 0.0, 0.0]) + FN)
    row2 = -(np.array([0.0, K_eff, 0.0, c["Ct"] + C_Sh, 0.0]) + L * FN)
    mass = np.array([[c["m"], c["m"] * c["Lcg"]], [c["m"] * c["Lcg"], c["I"]]])
    A = np.zeros((5, 5))
    A[0, 2] = 1.0
    A[1, 3] = 1.0
    A[2:4] = np.linalg.solve(mass, np.vstack([row1, row2]))
    A[4] = [0.0, V, 1.0, L, 0.0]
    f = np.zeros(5)
    f[2:4] = np.linalg.solve(mass, np.array([0.0, -M0]))
    return A, f


def oracle_A(p: NLGParams, V: float, C_Sh: float | None = None, steering_free: bool = False):
    c = oracle_coeffs(p)
    return affine_system(c, V, c["CSh"] if C_Sh is None else C_Sh, 0.0 if steering_free else c["Kt"], 0.0)[0]


def region_system(c: dict[str, float], V: float, C_Sh: float, region: int):
    """Affine system inside the gap (region 0) or outside it (region +-1), eq. 3."""
    if region == 0:
        return affine_system(c, V, C_Sh, 0.0, 0.0)
    return affine_system(c, V, C_Sh, c["Kt"], -region * c["Kt"] * c["fp"])


def region_of(theta: float, fp: float) -> int:
    return 1 if theta > fp else (-1 if theta < -fp else 0)


def oracle_rhs(c: dict[str, float], V: float, C_Sh: float, x: np.ndarray) -> np.ndarray:
    A, f = region_system(c, V, C_Sh, region_of(x[1], c["fp"]))
    return A @ x + f


def oracle_ic(p: NLGParams) -> np.ndarray:
    """dy/dtau = 0.02 (ybar = y/L), dtheta/dtau = -0.02, tau = omega_s t."""
    w_s = math.sqrt(p.K_S / p.m)
    return np.array([0.0, 0.0, 0.02 * p.L * w_s, -0.02 * w_s, 0.0])


def oracle_critical_kmh(p: NLGParams, C_Sh: float, steering_free: bool = False) -> float:
    def g(v_kmh: float) -> float:
        return float(np.linalg.eigvals(oracle_A(p, v_kmh * KPH, C_Sh, steering_free)).real.max())

    grid = np.arange(1.0, 1500.0, 1.0)
    assert g(grid[0]) < 0.0
    vals = np.array([g(v) for v in grid])
    i = int(np.argmax(vals >= 0.0))
    assert vals[i] >= 0.0, "no crossing found"
    return brentq(g, grid[i - 1], grid[i], xtol=1e-7)


# ============================================================== matrices, RHS, eigenvalues
SPEEDS_KMH = [0.0, 10.0, 63.3, 150.0, 266.6, 350.0]


@pytest.mark.parametrize("damping", ["ratio", "literal"])
@pytest.mark.parametrize("steering_free", [False, True])
@pytest.mark.parametrize("C_Sh", [0.0, 50.0, 200.0])
def test_state_matrix_equals_oracle(damping: str, steering_free: bool, C_Sh: float) -> None:
    p = NLGParams(damping=damping, theta_fp=5e-4)  # type: ignore[arg-type]
    for v in SPEEDS_KMH:
        A_ref = oracle_A(p, v * KPH, C_Sh, steering_free)
        A = state_matrix(p, v * KPH, C_Sh=C_Sh, steering_free=steering_free)
        np.testing.assert_allclose(A, A_ref, rtol=1e-12, atol=1e-12 * np.abs(A_ref).max())


@settings(max_examples=60, deadline=None)
@given(
    m=st.floats(1.0, 100.0), I_cg=st.floats(0.01, 2.0), L=st.floats(0.01, 0.5),
    L_cg=st.floats(0.0, 0.2), K_S=st.floats(1e4, 1e7), Omega=st.floats(0.0, 5.0),
    Cbar_S=st.floats(0.0, 0.2), Cbar_theta=st.floats(0.0, 0.2), C_Sh=st.floats(0.0, 500.0),
    K_Delta=st.floats(1e4, 1e7), C_Delta=st.floats(0.0, 2000.0), V=st.floats(0.0, 150.0),
    damping=st.sampled_from(["ratio", "literal"]),
)
def test_state_matrix_equals_oracle_random_params(V: float, **kw) -> None:  # type: ignore[no-untyped-def]
    p = NLGParams(**kw)
    A_ref = oracle_A(p, V)
    np.testing.assert_allclose(state_matrix(p, V), A_ref, rtol=1e-10, atol=1e-10 * np.abs(A_ref).max())


def test_derivative_and_hub_acceleration_equal_oracle() -> None:
    from shimmy_env.physics import hub_acceleration

    rng = np.random.default_rng(1)
    for fp in (0.0, 5e-4, 2e-3):
        p = NLGParams(theta_fp=fp, C_Sh=80.0)
        c = oracle_coeffs(p)
        for _ in range(40):
            x = rng.normal(size=5) * np.array([1e-4, 2e-3, 0.1, 2.0, 1e-4])
            V = rng.uniform(0.0, 100.0)
            ref = oracle_rhs(c, V, 80.0, x)
            np.testing.assert_allclose(derivative(x, p, V), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
            hub = ref[2] + p.L * ref[3]
            assert hub_acceleration(x, p, V) == pytest.approx(hub, rel=1e-11, abs=1e-11 * np.abs(ref[2:4]).max())
    # inside the gap the restoring moment vanishes: the RHS does not depend on theta's K_theta
    p = NLGParams(theta_fp=1e-3)
    x = np.array([0.0, 0.9e-3, 0.0, 0.0, 0.0])
    assert derivative(x, p, 0.0)[3] == pytest.approx(0.0, abs=1e-15)
    x[1] = 1.5e-3  # outside: M_theta = K_theta (theta - fp)
    c = oracle_coeffs(p)
    assert derivative(x, p, 0.0)[2:4] == pytest.approx(
        np.linalg.solve([[c["m"], c["m"] * c["Lcg"]], [c["m"] * c["Lcg"], c["I"]]], [0.0, -c["Kt"] * 0.5e-3]),
        rel=1e-12)


# docs/physics.md, section "Critical speeds": (C_Sh, linear, steering-free) critical speeds [km/h]
CRITICAL = [(50.0, 266.65, 63.31), (100.0, 288.21, 134.64), (150.0, 318.30, 224.58), (200.0, 355.87, 337.37)]


@pytest.mark.parametrize("C_Sh,v_lin,v_free", CRITICAL)
def test_linear_critical_speeds(C_Sh: float, v_lin: float, v_free: float) -> None:
    p = NLGParams()
    o_lin = oracle_critical_kmh(p, C_Sh)
    o_free = oracle_critical_kmh(p, C_Sh, steering_free=True)
    assert o_lin == pytest.approx(v_lin, abs=0.3)
    assert o_free == pytest.approx(v_free, abs=0.3)
    # the library's bisection agrees with the oracle
    api = critical_speed(p, C_Sh=C_Sh)
    api_free = critical_speed(p, C_Sh=C_Sh, steering_free=True)
    assert api.speed_kmh == pytest.approx(o_lin, abs=0.01)
    assert api_free.speed_kmh == pytest.approx(o_free, abs=0.01)
    assert api.speed_mps == pytest.approx(api.speed_kmh * KPH, rel=1e-12)
    assert not api.steering_free and api_free.steering_free
    # just below / above: stable / unstable (independent eigenvalues)
    for vc, free in ((o_lin, False), (o_free, True)):
        assert np.linalg.eigvals(oracle_A(p, (vc - 0.5) * KPH, C_Sh, free)).real.max() < 0
        assert np.linalg.eigvals(oracle_A(p, (vc + 0.5) * KPH, C_Sh, free)).real.max() > 0


def test_critical_mode_is_lateral_near_29_6_hz_and_eigenvalues_match() -> None:
    p = NLGParams()
    vc = oracle_critical_kmh(p, 50.0)
    lam = np.linalg.eigvals(oracle_A(p, vc * KPH))
    crit = lam[np.argmax(lam.real)]
    assert abs(crit.real) < 1e-6 * abs(crit)
    assert abs(crit.imag) / (2 * math.pi) == pytest.approx(29.6, abs=0.1)
    assert critical_speed(p).frequency_hz == pytest.approx(abs(crit.imag) / (2 * math.pi), abs=0.01)
    for v in (50.0, 200.0, 300.0):
        ref = np.sort_complex(np.linalg.eigvals(oracle_A(p, v * KPH)))
        got = np.sort_complex(eigen_analysis(p, v * KPH).eigenvalues)
        np.testing.assert_allclose(got, ref, rtol=1e-9)
        assert eigen_analysis(p, v * KPH).stable == (v < vc)


def test_literal_damping_switch_critical_speeds() -> None:
    p = NLGParams(damping="literal")
    assert oracle_critical_kmh(p, 50.0) == pytest.approx(235.0, abs=0.5)
    assert oracle_critical_kmh(p, 50.0, steering_free=True) == pytest.approx(56.6, abs=0.5)
    assert critical_speed(p).speed_kmh == pytest.approx(235.0, abs=0.5)
    assert critical_speed(p, steering_free=True).speed_kmh == pytest.approx(56.6, abs=0.5)


def test_sign_flip_destabilises_every_speed() -> None:
    """Flipping V in eq. 5 makes the system unstable at every speed, so the oracle's sign
    convention is the stabilising (physical) one (docs/physics.md, section "Reading of the paper: the equations")."""
    p = NLGParams()
    c = oracle_coeffs(p)
    for v in (20.0, 100.0, 200.0):
        A, _ = affine_system(c, v * KPH, 50.0, c["Kt"], 0.0)
        A_flip, _ = affine_system(c, -v * KPH, 50.0, c["Kt"], 0.0)
        assert np.linalg.eigvals(A).real.max() < 0 < np.linalg.eigvals(A_flip).real.max()


# ============================================================================= linear case
def _linear_errors(p: NLGParams, V: float, dtau: float, t_max: float, n_check: int = 800):
    """Max error per state component (relative to its max |x|) of simulate against expm."""
    r = simulate(p, V, t_max, dtau=dtau)
    x0 = oracle_ic(p)
    np.testing.assert_allclose(r.state[0], x0, rtol=1e-15)
    A = oracle_A(p, V)
    idx = np.unique(np.linspace(0, np.searchsorted(r.t, t_max, side="right") - 1, n_check).astype(int))
    exact = np.array([sla.expm(A * t) @ x0 for t in r.t[idx]])
    err = np.abs(r.state[idx] - exact).max(axis=0) / np.abs(exact).max(axis=0)
    hub = exact @ A[2] + p.L * (exact @ A[3])
    err_hub = np.abs(r.hub_accel[idx] - hub).max() / np.abs(hub).max()
    # A-priori estimate: the scheme is the trapezoidal rule on x' = A x, whose per-step
    # amplification (1 + z/2)/(1 - z/2) = exp(z - z^3/12 + O(z^5)), z = lambda h; so mode k
    # carries the error exp(lambda t) (exp(-lambda^3 h^2 t / 12) - 1) ~ lambda^3 h^2 t / 12.
    lam, Vec = np.linalg.eig(A)
    coef = np.linalg.solve(Vec, x0)
    h = r.dt
    t = r.t[idx]
    modal = np.exp(np.outer(lam, t)) * (lam**3)[:, None] * h**2 / 12 * t  # (mode, time)
    est = np.abs(((Vec * coef) @ modal).real).max(axis=1) / np.abs(exact).max(axis=0)
    hub_row = A[2] + p.L * A[3]  # the hub acceleration is linear in x as well
    est_hub = np.abs(((hub_row @ Vec) * coef) @ modal).real.max() / np.abs(hub).max()
    return err, err_hub, est, est_hub


@pytest.mark.parametrize("v_kmh", [150.0, 270.0])  # below and above the linear V_cr
def test_linear_matches_matrix_exponential(v_kmh: float) -> None:
    p = NLGParams(theta_fp=0.0)
    err, err_hub, est, est_hub = _linear_errors(p, v_kmh * KPH, dtau=0.001, t_max=1.0)
    # Tolerance: the leading-order estimate (~2e-6 at 150 km/h, ~1.2e-5 at 270 km/h) with 10 %
    # for its O(h^4) remainder, plus round-off (~1e-13).  The lower bound shows that the
    # deviation from expm is the trapezoidal phase error and nothing else.
    assert np.all(err <= 1.1 * est + 1e-11), (err, est)
    assert np.all(err >= 0.9 * est), (err, est)
    assert err.max() < 2e-5
    assert 0.9 * est_hub <= err_hub <= 1.1 * est_hub + 1e-11, (err_hub, est_hub)


def test_linear_convergence_order_is_two() -> None:
    p = NLGParams(theta_fp=0.0)
    e1 = _linear_errors(p, 150 * KPH, dtau=0.01, t_max=1.0)[0]
    e2 = _linear_errors(p, 150 * KPH, dtau=0.005, t_max=1.0)[0]
    order = np.log2(e1 / e2)
    assert np.all((order > 1.9) & (order < 2.1)), order


def test_linear_step_is_exactly_the_trapezoidal_map() -> None:
    """Newmark (1/4, 1/2) for q plus the trapezoid for Delta is the trapezoidal rule on the
    5-state system, x_{n+1} = (I - hA/2)^{-1} (I + hA/2) x_n: equal to round-off."""
    p = NLGParams(theta_fp=0.0)
    for v in (150.0, 270.0):
        r = simulate(p, v * KPH, 1.0)
        A = oracle_A(p, v * KPH)
        h = r.dt
        T = np.linalg.solve(np.eye(5) - 0.5 * h * A, np.eye(5) + 0.5 * h * A)
        n = np.searchsorted(r.t, 1.0)
        X = np.empty((n, 5))
        X[0] = oracle_ic(p)
        for k in range(1, n):
            X[k] = T @ X[k - 1]
        err = np.abs(r.state[:n] - X).max(axis=0) / np.abs(X).max(axis=0)
        assert err.max() < 1e-10, err


# ========================================================================== nonlinear case
def oracle_trapezoid(c: dict[str, float], V: float, C_Sh: float, x0: np.ndarray, h: float, n: int) -> np.ndarray:
    """Implicit trapezoidal rule x1 = x0 + h/2 (f(x0) + f(x1)) on the piecewise-affine RHS,
    with f(x1) in x1's own free-play region (total equilibrium at the step end,
    docs/physics.md, section "The numerical scheme").  Each region's step is an exact linear
    solve; exactly one region must be consistent."""
    sysm = {r: region_system(c, V, C_Sh, r) for r in (-1, 0, 1)}
    lhs_inv = {r: np.linalg.inv(np.eye(5) - 0.5 * h * sysm[r][0]) for r in (-1, 0, 1)}
    X = np.empty((n + 1, 5))
    X[0] = x = np.array(x0, dtype=float)
    for k in range(n):
        A0, f0 = sysm[region_of(x[1], c["fp"])]
        rhs = x + 0.5 * h * (A0 @ x + f0)
        sols = [lhs_inv[r] @ (rhs + 0.5 * h * sysm[r][1]) for r in (-1, 0, 1)]
        ok = [s for r, s in zip((-1, 0, 1), sols) if region_of(s[1], c["fp"]) == r]
        assert len(ok) == 1, f"step {k}: {len(ok)} consistent regions"
        X[k + 1] = x = ok[0]
    return X


@pytest.mark.parametrize("v_kmh,fp,C_Sh,tol", [(150.0, 5e-4, 50.0, 1e-9), (123.0, 1e-3, 80.0, 1e-9),
                                               (180.0, 5e-4, 50.0, 1e-8)])
def test_nonlinear_step_equals_independent_trapezoid(v_kmh: float, fp: float, C_Sh: float, tol: float) -> None:
    p = NLGParams(theta_fp=fp, C_Sh=C_Sh)
    r = simulate(p, v_kmh * KPH, 1.0)
    X = oracle_trapezoid(oracle_coeffs(p), v_kmh * KPH, C_Sh, oracle_ic(p), r.dt, r.t.size - 1)
    assert np.abs(X[:, 1]).max() > 1.2 * fp  # the run crosses the gap edges
    err = np.abs(r.state - X).max(axis=0) / np.abs(X).max(axis=0)
    assert err.max() < tol, err  # round-off only (the large LCO at 180 km/h amplifies it most)


class PiecewiseReference:
    """solve_ivp (DOP853) restarted at every free-play crossing (theta = +-theta_fp).

    Each segment is also split at the extrema of theta (theta' = 0), so that theta is
    monotone inside every solver call: a shallow graze of a gap edge, which could fall
    between two solver steps and be missed by a sign-change event test, cannot be missed.
    """

    def __init__(self, p: NLGParams, V: float, t_end: float, rtol: float = 1e-11) -> None:
        c = oracle_coeffs(p)
        fp = c["fp"]
        x = oracle_ic(p)
        scale = np.array([1e-4, 1e-3, 0.1, 1.0, 1e-4])  # typical magnitudes of the states
        t = 0.0
        region = region_of(x[1], fp)
        ext_dir = 1.0 if x[3] < 0 else -1.0  # direction in which theta' crosses 0 next
        self.segments: list[tuple[float, float, object]] = []
        self.crossings = 0
        while t < t_end:
            A, f = region_system(c, V, c["CSh"], region)
            events = []
            if region >= 0:
                up = lambda t, x: x[1] - fp  # noqa: E731
                up.terminal, up.direction = True, (1.0 if region == 0 else -1.0)  # type: ignore[attr-defined]
                events.append(up)
            if region <= 0:
                dn = lambda t, x: x[1] + fp  # noqa: E731
                dn.terminal, dn.direction = True, (-1.0 if region == 0 else 1.0)  # type: ignore[attr-defined]
                events.append(dn)
            ext = lambda t, x: x[3]  # noqa: E731
            ext.terminal, ext.direction = True, ext_dir  # type: ignore[attr-defined]
            events.append(ext)
            sol = solve_ivp(lambda t, x, A=A, f=f: A @ x + f, (t, t_end), x, method="DOP853", rtol=rtol,
                            atol=1e-12 * scale, events=events, dense_output=True)
            assert sol.success, sol.message
            self.segments.append((t, float(sol.t[-1]), sol.sol))
            t = float(sol.t[-1])
            x = sol.y[:, -1].copy()
            if sol.status != 1:
                break
            if sol.t_events[-1].size:  # extremum of theta: split only
                ext_dir = -ext_dir
                x[3] = 0.0
            elif region == 0:  # left the gap
                region = 1 if sol.t_events[0].size else -1
                x[1] = region * fp
                self.crossings += 1
            else:  # entered the gap
                x[1] = region * fp
                region = 0
                self.crossings += 1

    def __call__(self, t: np.ndarray) -> np.ndarray:
        out = np.full((t.size, 5), np.nan)
        for t0, t1, s in self.segments:
            sel = (t >= t0) & (t <= t1)
            if sel.any():
                out[sel] = s(t[sel]).T  # type: ignore[operator]
        assert not np.isnan(out).any()
        return out


@functools.cache
def reference(v_kmh: float, fp: float, C_Sh: float, t_end: float) -> PiecewiseReference:
    return PiecewiseReference(NLGParams(theta_fp=fp, C_Sh=C_Sh), v_kmh * KPH, t_end)


def _nonlinear_error(v_kmh: float, fp: float, C_Sh: float, T: float, dtau: float):
    p = NLGParams(theta_fp=fp, C_Sh=C_Sh)
    r = simulate(p, v_kmh * KPH, T, dtau=dtau)
    sel = r.t <= T
    ref = reference(v_kmh, fp, C_Sh, T)
    X = ref(r.t[sel])
    err = np.abs(r.state[sel] - X).max(axis=0) / np.abs(X).max(axis=0)
    return err, r, X, sel, ref


# (speed, free play, damper, expected number of gap crossings in 2 s at least)
NONLINEAR_CASES = [(150.0, 5e-4, 50.0, 100), (97.0, 2e-3, 80.0, 2), (123.0, 1e-3, 80.0, 60)]


@pytest.mark.parametrize("v_kmh,fp,C_Sh,min_cross", NONLINEAR_CASES)
def test_nonlinear_matches_solve_ivp(v_kmh: float, fp: float, C_Sh: float, min_cross: int) -> None:
    err, r, X, sel, ref = _nonlinear_error(v_kmh, fp, C_Sh, 2.0, 0.01)
    assert ref.crossings >= min_cross
    assert np.abs(X[:, 1]).max() > fp  # the reference leaves the gap
    assert err[0] < 3e-3, err  # y(t), relative to max |y|  (docs/physics.md: ~3e-3)
    assert err[1] < 3e-3, err  # theta(t)
    assert err[4] < 3e-3, err  # Delta(t)
    # peak hub acceleration over the second second (a paper metric): within 1e-3
    c = oracle_coeffs(NLGParams(theta_fp=fp, C_Sh=C_Sh))
    late = r.t[sel] > 1.0
    hub_ref = np.array([(lambda d: d[2] + c["L"] * d[3])(oracle_rhs(c, v_kmh * KPH, C_Sh, x)) for x in X[late]])
    peak, peak_ref = np.abs(r.hub_accel[sel][late]).max(), np.abs(hub_ref).max()
    assert peak == pytest.approx(peak_ref, rel=1e-3)


@pytest.mark.parametrize("v_kmh,fp,C_Sh", [(150.0, 5e-4, 50.0), (123.0, 1e-3, 80.0)])
def test_nonlinear_convergence_order(v_kmh: float, fp: float, C_Sh: float) -> None:
    """Least-squares slope of log(error) against log(dtau) over dtau = 0.04 ... 0.0025.

    Pairwise ratios scatter (the local error of a step containing a gap crossing depends
    on where in the step the crossing falls), so the slope over five step sizes is used."""
    dtaus = np.array([0.04, 0.02, 0.01, 0.005, 0.0025])
    errs = np.array([_nonlinear_error(v_kmh, fp, C_Sh, 2.0, d)[0][0] for d in dtaus])
    assert np.all(np.diff(errs) < 0), errs
    slope = np.polyfit(np.log(dtaus), np.log(errs), 1)[0]
    assert 1.7 <= slope <= 2.3, (slope, errs)


# ============================================================ batching, drivers, windows
CONFIGS = [(60.0, 5e-4, 50.0), (97.0, 2e-3, 80.0), (150.0, 5e-4, 50.0), (179.0, 5e-4, 50.0),
           (230.0, 1e-3, 150.0)]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def test_batch_equals_single_runs() -> None:
    p = NLGParams()
    V = np.array([c[0] for c in CONFIGS]) * KPH
    fp = np.array([c[1] for c in CONFIGS])
    cs = np.array([c[2] for c in CONFIGS])
    b = simulate_batch(p, V, 3.0, C_Sh=cs, theta_fp=fp)
    assert b.final_state.shape == (5, 5) and not b.failed.any()
    for i in range(len(CONFIGS)):
        r = simulate(p.replace(theta_fp=fp[i], C_Sh=cs[i]), V[i], 3.0)
        assert r.t[-1] == pytest.approx(b.t_end, rel=1e-12)
        assert _rel(b.final_state[i], r.state[-1]) < 1e-12
        assert _rel(b.window_stats[i], r.batch.window_stats[0]) < 1e-12
        k = np.rint(b.tail_t / r.dt).astype(int)  # substep index of each batch tail sample
        np.testing.assert_array_equal(r.t[k], b.tail_t)
        assert _rel(b.tail[i, :, :5], r.state[k]) < 1e-12
        assert _rel(b.tail[i, :, 5], r.hub_accel[k]) < 1e-12
        ms, mb = r.steady_state(), b.steady_state()[i]
        assert ms.classification == mb.classification
        assert ms.theta_amplitude_rad == pytest.approx(mb.theta_amplitude_rad, rel=1e-12)
        assert ms.hub_accel_peak_g == pytest.approx(mb.hub_accel_peak_g, rel=1e-12)
    # per-run parameter sets give the same as per-run arrays
    b2 = simulate_batch([p.replace(theta_fp=f, C_Sh=c) for f, c in zip(fp, cs)], V, 3.0)
    assert _rel(b2.final_state, b.final_state) < 1e-12


@pytest.mark.parametrize("B", [5, 70])  # below / above the default parallel threshold
def test_serial_and_parallel_drivers_agree(B: int) -> None:
    rng = np.random.default_rng(7)
    p = NLGParams()
    fps = rng.choice([5e-4, 1e-3, 2e-3], size=B)
    coef = pack_coefficients([p.replace(theta_fp=f) for f in fps])
    W, n_sub, h = 20, 500, 1e-4
    Vw = np.ascontiguousarray(np.repeat(rng.uniform(50, 300, size=B)[:, None] * KPH, W, axis=1))
    Cw = np.ascontiguousarray(np.repeat(rng.uniform(30, 200, size=B)[:, None], W, axis=1))
    Vw[0] = 320 * KPH  # above the linear V_cr: this one fails (theta_limit below)
    Cw[0] = 50.0
    x0 = np.ascontiguousarray(np.tile(paper_initial_state(p), (B, 1)) * rng.uniform(0.5, 5, size=(B, 1)))
    out = {}
    for par in (False, True):
        x = x0.copy()
        rec = np.zeros((B, 50, 6))
        stats = np.zeros((B, W, 5))  # windows after a failure are not written: start from zeros
        _, acc, fail = run_windows(x, coef, Vw, Cw, h, n_sub, rec=rec, rec_start=100, rec_every=100,
                                   stats=stats, theta_limit=0.02, parallel=par)
        out[par] = (x, stats.copy(), acc.copy(), fail.copy(), rec)
    xs, ss, as_, fs, rs = out[False]
    assert fs[0] >= 0 and np.all(fs[1:] == -1)  # the failing element is caught, the rest run
    for got, ref in zip(out[True], out[False]):  # the same block routine on any thread: bit for bit
        np.testing.assert_array_equal(got, ref)
    assert np.all(np.isfinite(xs)) and abs(xs[0, 1]) <= 0.02
    n_good = (fs[0] - 100) // 100 + 1 if fs[0] >= 100 else 0  # samples (substeps 100, 200, ...) before the failure
    assert np.isfinite(rs[0, :n_good]).all() and np.isnan(rs[0, n_good:]).all() and np.isfinite(rs[1:]).all()


def test_window_length_does_not_change_the_solution() -> None:
    p = NLGParams()
    V = np.array([c[0] for c in CONFIGS]) * KPH
    fp = np.array([c[1] for c in CONFIGS])
    cs = np.array([c[2] for c in CONFIGS])
    runs = {ws: simulate_batch(p, V, 2.0, C_Sh=cs, theta_fp=fp, dt=1e-4, window_s=ws)
            for ws in (0.01, 0.05, 0.2, 1.0)}  # 100, 500, 2000, 10000 substeps per window
    ref = runs[0.01]
    for ws, b in runs.items():
        assert b.t_end == pytest.approx(2.0, rel=1e-12)
        assert _rel(b.final_state, ref.final_state) < 1e-12, ws
        assert _rel(b.tail, ref.tail) < 1e-12, ws
        # max |theta| over the last second, from the window statistics
        last = b.window_t > 1.0 + 1e-9
        last_ref = ref.window_t > 1.0 + 1e-9
        assert _rel(b.window_stats[:, last, 1].max(axis=1), ref.window_stats[:, last_ref, 1].max(axis=1)) < 1e-12
    # chunked runs (the progress-callback path splits the windows into chunks)
    calls: list[tuple[float, float]] = []
    chunked = simulate_batch(p, V, 2.0, C_Sh=cs, theta_fp=fp, dt=1e-4, window_s=0.01,
                             progress=lambda done, total: calls.append((done, total)))
    assert len(calls) > 10
    assert all(b[0] > a[0] for a, b in zip(calls, calls[1:]))
    assert calls[-1][0] == pytest.approx(calls[-1][1]) == pytest.approx(2.0)
    assert _rel(chunked.final_state, ref.final_state) < 1e-12
    assert _rel(chunked.window_stats, ref.window_stats) < 1e-12
    assert _rel(chunked.tail, ref.tail) < 1e-12


def test_hold_period_does_not_change_a_constant_input_run() -> None:
    p = NLGParams(theta_fp=5e-4)
    r1 = simulate(p, 150 * KPH, 2.0, dt=1e-4, hold_s=0.01)
    r2 = simulate(p, 150 * KPH, 2.0, dt=1e-4, hold_s=0.5)
    assert r1.t.size == r2.t.size == 20001
    assert _rel(r2.state, r1.state) < 1e-12
    assert _rel(r2.hub_accel, r1.hub_accel) < 1e-12


@pytest.mark.parametrize("n_sub", [31, 32])  # odd and even windows
def test_an_element_is_the_same_alone_and_in_a_batch(n_sub: int) -> None:
    """The block driver (vectorised over BK = 64 slots, bounds checked once per window and
    failed windows replayed) gives each element of a threaded batch with a partial last
    block the numbers of that element run alone (slot 0 of a partial block), bit for bit,
    failures at the same substep (odd and even ones)."""
    from shimmy_env.physics import BLOCK_MIN_BATCH

    rng = np.random.default_rng(11)
    p = NLGParams()
    B = BLOCK_MIN_BATCH + 7  # a partial last block
    fps = rng.choice([0.0, 5e-4, 1e-3, 1e-2], size=B)
    coef = pack_coefficients([p.replace(theta_fp=f) for f in fps])
    W = 12
    Vw = np.ascontiguousarray(rng.uniform(20, 340, size=(B, W)) * KPH)  # V and C_Sh change per window
    Cw = np.ascontiguousarray(rng.uniform(0, 200, size=(B, W)))
    x0 = np.ascontiguousarray(np.tile(paper_initial_state(p), (B, 1)) * rng.uniform(-40, 40, size=(B, 1)))
    x = x0.copy()
    stats = np.zeros((B, W, 5))
    _, acc, fail = run_windows(x, coef, Vw, Cw, 6.4e-5, n_sub, stats=stats, theta_limit=0.03, y_limit=0.02,
                               parallel=True)
    assert 0 < np.count_nonzero(fail >= 0) < B, "need failing and surviving elements"
    assert np.any(fail % 2 == 1) and np.any((fail >= 0) & (fail % 2 == 0)), "failures at odd and even substeps"
    for b in range(0, B, 9):
        xb = x0[b:b + 1].copy()
        sb = np.zeros((1, W, 5))
        _, ab, fb = run_windows(xb, coef[b:b + 1], Vw[b:b + 1], Cw[b:b + 1], 6.4e-5, n_sub, stats=sb,
                                theta_limit=0.03, y_limit=0.02)
        assert fb[0] == fail[b]
        np.testing.assert_array_equal(xb[0], x[b])
        np.testing.assert_array_equal(ab[0], acc[b])
        np.testing.assert_array_equal(sb[0], stats[b])


def test_block_driver_catches_an_excursion_inside_a_window() -> None:
    """The block driver checks the bounds once per window (from the window maxima and the
    end state).  An element that crosses theta_limit mid-window and is back inside by the
    window's end must still fail at the first substep beyond the bound, keeping the state
    before it: the oracle is the recorded trajectory without bounds, bit for bit."""
    from shimmy_env.physics import BLOCK_MIN_BATCH

    p = NLGParams(theta_fp=5e-4)
    B, n_sub, h = BLOCK_MIN_BATCH, 400, 1e-4
    coef = pack_coefficients([p] * B)
    Vw = np.full((B, 1), 150 * KPH)
    Cw = np.full((B, 1), 5.0)
    x0 = np.ascontiguousarray(np.tile(paper_initial_state(p, 20.0), (B, 1)))
    # the free trajectory of one element, every substep
    rec = np.zeros((1, n_sub, 6))
    run_windows(x0[:1].copy(), coef[:1], Vw[:1], Cw[:1], h, n_sub, rec=rec, rec_start=1, rec_every=1)
    th = np.abs(rec[0, :, 1])
    limit = 0.5 * (th.max() + th[-1])
    assert th.max() > 1.05 * th[-1], "need an excursion that is over by the window's end"
    k_fail = int(np.argmax(th > limit))  # first substep beyond the bound (0-based)
    assert 0 < k_fail < n_sub - 1
    for par in (True, False):  # threaded and serial
        x = x0.copy()
        _, _, fail = run_windows(x, coef, Vw, Cw, h, n_sub, theta_limit=limit, parallel=par)
        assert np.all(fail == k_fail), par
        np.testing.assert_array_equal(x, np.tile(rec[0, k_fail - 1, :5], (B, 1)))


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan, "x"])
def test_state_bounds_must_be_finite_and_positive(bad: object) -> None:
    p = NLGParams()
    x = np.ascontiguousarray(paper_initial_state(p)[None, :])
    args = (x, pack_coefficients([p]), np.full((1, 1), 30.0), np.full((1, 1), 50.0), 1e-4, 10)
    with pytest.raises(ValueError, match="theta_limit .* must be a finite number > 0"):
        run_windows(*args, theta_limit=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="y_limit .* must be a finite number > 0"):
        run_windows(*args, y_limit=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="theta_limit"):
        simulate_batch(p, np.array([30.0]), 0.01, theta_limit=bad)  # type: ignore[arg-type]


def test_block_work_rows_are_cache_line_aligned() -> None:
    from shimmy_env.physics.drivers import _WK_LEN as BLOCK_WORK_LEN  # (private work layout)
    from shimmy_env.physics.windows import _block_work as block_work

    for B, extra in ((1, 0), (130, 5), (1024, 1344)):
        wk = block_work(B, extra)
        assert wk.shape[0] == -(-B // 64) and wk.shape[1] >= BLOCK_WORK_LEN + extra
        assert wk.flags.c_contiguous and wk.ctypes.data % 64 == 0 and wk.strides[0] % 64 == 0
    with pytest.raises(ValueError, match="B = 0"):
        block_work(0)
