"""Periodic orbits (limit cycles) of the piecewise-linear free-play model, by exact shooting.

This module computes limit-cycle oscillations (LCOs) of paper eqs. (1)-(5) at constant speed V
and damper C_Sh from the **exact solution of the ODE** (matrix exponentials per free-play
region, switching times by root finding), not from the Newmark-beta map of
:mod:`..simulation`.  Newmark at the paper's dtau = 0.01 agrees with it to ~1e-3 or better: the
simulator's steady max |theta| lies within 1e-5 (small LCO) and 5e-4 (large LCO) of the
branches at C_Sh = 50 (tested to 0.5 % in ``tests/validation/test_brute.py``).

Model in first-order form
-------------------------
State ``x = [y, theta, y', theta', Delta]`` (Delta is first order: the tire is massless).
In each free-play region the field is affine, ``x' = A_r x + b_r``:

=========  ==================  ============  =====================================
region r   condition           A_r           b_r
=========  ==================  ============  =====================================
``-1``     theta < -theta_fp   A_out         -a_K theta_fp   (a_K: see below)
``0``      |theta| <= theta_fp A_gap         0
``+1``     theta > theta_fp    A_out         +a_K theta_fp
=========  ==================  ============  =====================================

``A_out = state_matrix(params, V)`` (with K_theta), ``A_gap`` the steering-free matrix
(K_theta = 0) and ``a_K = (A_gap - A_out)[:, 1]`` (the theta column of -M^-1 K_theta, after
inverting the mass matrix).  The dead zone of eq. (3) is continuous, so the field is
continuous across theta = +-theta_fp: the saltation matrices at the switchings are the
identity and the monodromy matrix is the product of the per-region transition matrices
``expm(A_r tau_r)``.

Homogeneity: dividing the state by theta_fp removes theta_fp from the equations (the
affine terms are proportional to it).  Every orbit is computed with theta_fp = 1 in units of
``x / theta_fp``; one diagram in theta / theta_fp serves every free play.

Shooting formulation
--------------------
The section is the switching surface theta = +theta_fp crossed upward (theta' > 0): the
unknowns are the section state x0 (its theta fixed to theta_fp by a phase condition) and the
period T.  Newton solves ``phi_T(x0) - x0 = 0, theta0 = theta_fp`` (the bordered form of the
Poincare return map's fixed-point problem) with the exact Jacobian
``[[M - I, f(phi_T(x0))], [e_theta, 0]]``, M the monodromy.  The speed derivative
d phi_T / dV is exact too (Van Loan block exponential of the affine augmented field).

Floquet multipliers are the eigenvalues of M; one is the trivial 1 along the flow, the
orbit is stable iff the other four lie inside the unit circle.

Symbols: ``fp`` = theta_fp [rad]; ``T`` period [s]; ``mu`` Floquet multipliers [-];
``r`` region index.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm
from scipy.optimize import brentq

from ..analysis import G0
from ..layout import STATE_INDEX
from ..model import state_matrix
from ..params import NLGParams

__all__ = ["PWLSystem", "Orbit", "OrbitSolveError", "Shooting", "FlowResult", "pwl_system", "flow", "shooting",
           "solve_orbit", "make_orbit", "orbit_from_guess", "orbit_measures", "describing_function",
           "split_multipliers"]

_THETA, _Y_DOT, _THETA_DOT = STATE_INDEX["theta"], STATE_INDEX["y_dot"], STATE_INDEX["theta_dot"]
_N = 5
_MAX_SEGMENTS = 400
# Block layout of the augmented segment maps (:func:`_segment_maps`): the state x (rows and
# columns ``_X``), the affine input 1 (column ``_ONE``), and, with the V-derivative, a
# second copy of both after ``_AUG`` (Van Loan: the top-right block is d expm / dV).
_X = slice(0, _N)
_ONE = _N
_AUG = _N + 1
_DX = slice(_AUG, _AUG + _N)
_DONE = _AUG + _N
# Unknowns of the shooting problem and of the continuation, X = (x0, T, V): the section
# state (``UX``), the period (``UT``), the speed (``UV``); rows of F / J: the return
# condition (``UX``) and the phase condition theta0 = theta_fp (row ``UT``).
UX = slice(0, _N)
UT = _N
UV = _N + 1


class OrbitSolveError(RuntimeError):
    """Newton on the return map did not converge."""


@dataclass(frozen=True)
class PWLSystem:
    """The three affine fields of the free-play model at one (V, C_Sh), in units of theta_fp.

    Attributes
    ----------
    A : tuple of 3 ndarray (5, 5)
        State matrices of regions -1, 0, +1 [1/s] (index r + 1).
    b : tuple of 3 ndarray (5,)
        Affine terms (theta_fp = 1) [1/s].
    dA_dV : ndarray (5, 5)
        Derivative of A_gap and A_out with respect to V (the same) [1/m].
    V, C_Sh, L : float
        Speed [m/s], damper [N m s/rad], caster [m].
    h_sample : float
        Sampling step of the switching search [s] (1/48 of the shortest modal period).
    fp : float
        Free play in the state's units: 1 (units of theta_fp, the default everywhere) or
        theta_fp [rad] for a solve directly in SI.
    """

    A: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
    b: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
    dA_dV: NDArray[np.float64]
    V: float
    C_Sh: float
    L: float
    h_sample: float
    fp: float
    eq: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
    lam: tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128]]
    vec: tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128]]
    vinv: tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128]]

    def field(self, x: NDArray[np.float64], r: int) -> NDArray[np.float64]:
        """x' = A_r x + b_r [units of theta_fp / s]."""
        return self.A[r + 1] @ x + self.b[r + 1]

    def theta(self, r: int, c: NDArray[np.complex128], t: NDArray[np.float64]) -> NDArray[np.float64]:
        """theta(t) in region r from modal coordinates c of (x - x_eq) (vectorised in t)."""
        k = r + 1
        return self.eq[k][_THETA] + (np.exp(np.outer(t, self.lam[k])) @ (self.vec[k][_THETA] * c)).real

    def modal(self, r: int, x: NDArray[np.float64]) -> NDArray[np.complex128]:
        """Modal coordinates of x - x_eq in region r."""
        return self.vinv[r + 1] @ (x - self.eq[r + 1])

    def states(self, r: int, c: NDArray[np.complex128], t: NDArray[np.float64]) -> NDArray[np.float64]:
        """States (len(t), 5) in region r from modal coordinates c."""
        k = r + 1
        return self.eq[k] + ((np.exp(np.outer(t, self.lam[k])) * c) @ self.vec[k].T).real


def pwl_system(params: NLGParams, V: float, C_Sh: float | None = None, *, theta_fp: float = 1.0) -> PWLSystem:
    """Build the affine fields of the three free-play regions at speed ``V`` [m/s].

    Parameters
    ----------
    params : NLGParams
        Parameters (``theta_fp`` unused: units of theta_fp).
    V : float
        Forward speed [m/s], > 0.
    C_Sh : float, optional
        Damper [N m s/rad]; default ``params.C_Sh``.
    theta_fp : float
        Free play in the state's units (default 1: states in units of theta_fp; pass the
        free play in rad to work in SI).
    """
    c_sh = params.C_Sh if C_Sh is None else float(C_Sh)
    V = float(V)
    A0_out, A0_gap, dA = _base_matrices(params, c_sh)
    A_out = A0_out + V * dA  # state_matrix is affine in V (eq. 5 and the C_Delta V theta force)
    A_gap = A0_gap + V * dA
    a_K = (A_gap - A_out)[:, _THETA] * float(theta_fp)
    As = (A_out, A_gap, A_out)
    bs = (-a_K, np.zeros(_N), a_K)
    eig = {}
    for k in (0, 1):  # regions -1 and +1 share A_out
        lam, vec = np.linalg.eig(As[k])
        eig[k] = (lam.astype(np.complex128), vec.astype(np.complex128), np.linalg.inv(vec).astype(np.complex128))
    e_m = np.asarray(-np.linalg.solve(A_out, bs[0]), dtype=np.float64)  # equilibria x* = -A^-1 b
    eqs = (e_m, np.zeros(_N), -e_m)
    wmax = max(float(np.abs(eig[k][0]).max()) for k in (0, 1))
    o, g = eig[0], eig[1]
    return PWLSystem(As, bs, dA, V, c_sh, params.L, 2 * math.pi / wmax / 48.0, float(theta_fp), eqs,
                     (o[0], g[0], o[0]), (o[1], g[1], o[1]), (o[2], g[2], o[2]))


@functools.lru_cache(maxsize=64)
def _base_matrices(params: NLGParams, c_sh: float) -> tuple[NDArray[np.float64], ...]:
    """(A_out at V = 0, A_gap at V = 0, dA/dV) from :func:`..model.state_matrix` (cached per damper)."""
    A0_out = state_matrix(params, 0.0, C_Sh=c_sh)
    A0_gap = state_matrix(params, 0.0, C_Sh=c_sh, steering_free=True)
    dA = state_matrix(params, 1.0, C_Sh=c_sh) - A0_out
    for A in (A0_out, A0_gap, dA):
        A.setflags(write=False)
    return A0_out, A0_gap, dA


def _region(x: NDArray[np.float64], fp: float) -> int:
    th, thd = x[_THETA], x[_THETA_DOT]
    if th > fp or (th == fp and thd > 0):
        return 1
    if th < -fp or (th == -fp and thd < 0):
        return -1
    return 0


def _exit_fn(r: int, theta: NDArray[np.float64] | float, fp: float) -> NDArray[np.float64] | float:
    """< 0 inside region r, >= 0 once it is left."""
    if r == 0:
        return np.abs(theta) - fp
    return fp - theta if r == 1 else theta + fp


def _exit_time(sys_: PWLSystem, r: int, x: NDArray[np.float64], t_max: float) -> float:
    """First time in (0, t_max] at which the orbit from x leaves region r (inf if none)."""
    c = sys_.modal(r, x)
    h = sys_.h_sample
    t0 = 0.0
    n_chunk = 256
    while t0 < t_max:
        n = min(n_chunk, int(math.ceil((t_max - t0) / h)))
        ts: NDArray[np.float64] = t0 + h * np.arange(1, n + 1, dtype=np.float64)
        ts[-1] = min(ts[-1], t_max)
        g = _exit_fn(r, sys_.theta(r, c, ts), sys_.fp)
        hit = np.flatnonzero(g >= 0.0)
        if hit.size:
            k = int(hit[0])
            lo = ts[k - 1] if k > 0 else t0
            if k == 0 and t0 == 0.0:
                lo = 1e-12 * h
                if _exit_fn(r, float(sys_.theta(r, c, np.array([lo]))[0]), sys_.fp) >= 0.0:
                    return 0.0  # on the boundary moving out (grazing): leaves at once

            def gf(t: float) -> float:
                return float(_exit_fn(r, float(sys_.theta(r, c, np.array([t]))[0]), sys_.fp))

            g_lo, hi = gf(lo), float(ts[k])
            g_hi = gf(hi)
            tiny = 1e-9 * sys_.fp  # the vectorised and the scalar evaluation may round apart at a touch
            if not g_hi >= 0.0:
                if abs(g_hi) < tiny:
                    return hi
                raise OrbitSolveError(f"switching search lost the bracket (non-finite state?) at t = {hi:g} s")
            if not g_lo < 0.0:
                if abs(g_lo) < tiny:
                    return lo
                raise OrbitSolveError(f"switching search lost the bracket (non-finite state?) at t = {lo:g} s")
            return float(brentq(gf, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps))
        t0 = float(ts[-1])
    return math.inf


def _next_region(r: int, x: NDArray[np.float64]) -> int:
    if r != 0:
        return 0
    return 1 if x[_THETA] > 0 else -1


@dataclass(frozen=True)
class Segment:
    """One region's piece of a trajectory: region r, start time [s], duration [s], start state."""

    r: int
    t0: float
    tau: float
    x0: NDArray[np.float64]


def _segment_maps(sys_: PWLSystem, r: int, tau: float, with_dv: bool) -> NDArray[np.float64]:
    """expm of the augmented affine field over tau: (12, 12) with the V-derivative block, or (6, 6)."""
    k = r + 1
    Ah = np.zeros((_AUG, _AUG))
    Ah[_X, _X] = sys_.A[k]
    Ah[_X, _ONE] = sys_.b[k]
    if not with_dv:
        return np.asarray(expm(Ah * tau))
    dAh = np.zeros((_AUG, _AUG))
    dAh[_X, _X] = sys_.dA_dV
    big = np.zeros((2 * _AUG, 2 * _AUG))
    big[:_AUG, :_AUG] = Ah
    big[:_AUG, _AUG:] = dAh
    big[_AUG:, _AUG:] = Ah
    return np.asarray(expm(big * tau))


@dataclass(frozen=True)
class FlowResult:
    """The exact flow over a fixed time: end state, monodromy, d/dV, segments, last region."""

    x_end: NDArray[np.float64]
    M: NDArray[np.float64]
    dx_dV: NDArray[np.float64]
    segments: tuple[Segment, ...]
    r_end: int


def flow(sys_: PWLSystem, x0: NDArray[np.float64], T: float, *, with_dv: bool = True) -> FlowResult:
    """Exact solution of the piecewise-affine ODE from ``x0`` over time ``T`` [s].

    Parameters
    ----------
    sys_ : PWLSystem
    x0 : ndarray (5,)
        Start state in units of theta_fp.
    T : float
        Duration [s], >= 0.
    with_dv : bool
        Also compute d x(T) / dV (exact; Van Loan block exponential).

    Returns
    -------
    FlowResult
        ``M = d x(T) / d x0`` is the product of the per-region exponentials (identity
        saltation: the field is continuous at the switchings).
    """
    x = np.array(x0, dtype=float)
    r = _region(x, sys_.fp)
    M = np.eye(_N)
    dxdv = np.zeros(_N)
    t = 0.0
    segs: list[Segment] = []
    while t < T:
        if len(segs) > _MAX_SEGMENTS:
            raise OrbitSolveError(f"more than {_MAX_SEGMENTS} free-play switchings in T = {T:g} s")
        rem = T - t
        t_exit = _exit_time(sys_, r, x, rem)
        exited = t_exit <= rem
        tau = t_exit if exited else rem
        E = _segment_maps(sys_, r, tau, with_dv)
        Phi = E[_X, _X]
        segs.append(Segment(r, t, tau, x.copy()))
        if with_dv:
            dxdv = Phi @ dxdv + E[_X, _DX] @ x + E[_X, _DONE]
        x = Phi @ x + E[_X, _ONE]
        M = Phi @ M
        t += tau
        if exited:
            r = _next_region(r, x)
    return FlowResult(x, M, dxdv, tuple(segs), r)


@dataclass(frozen=True)
class Orbit:
    """A periodic orbit at one (V, C_Sh), in units of theta_fp.

    Attributes
    ----------
    V : float
        Speed [m/s].
    C_Sh : float
        Damper [N m s/rad].
    x0 : ndarray (5,)
        Section state (theta = theta_fp, theta' > 0) [state / theta_fp, SI otherwise].
    period : float
        Period T [s].
    multipliers : ndarray (4,) of complex
        Nontrivial Floquet multipliers, by decreasing modulus [-].
    trivial_multiplier : complex
        The multiplier closest to 1 (the flow direction).
    theta_amplitude_rel : float
        max theta / theta_fp over the orbit [-].
    hub_accel_g_per_rad : float
        max |y'' + L theta''| over the orbit per unit theta_fp [g/rad].
    newton_iterations : int
    """

    V: float
    C_Sh: float
    x0: NDArray[np.float64]
    period: float
    multipliers: NDArray[np.complex128]
    trivial_multiplier: complex
    theta_amplitude_rel: float
    hub_accel_g_per_rad: float
    newton_iterations: int

    @property
    def frequency_hz(self) -> float:
        """1 / period [Hz]."""
        return 1.0 / self.period

    @property
    def stable(self) -> bool:
        """All nontrivial Floquet multipliers inside the unit circle."""
        return bool(np.all(np.abs(self.multipliers) < 1.0))

    def scaled_state(self, theta_fp: float) -> NDArray[np.float64]:
        """The section state in SI units for free play ``theta_fp`` [rad]."""
        return self.x0 * theta_fp


def split_multipliers(M: NDArray[np.float64], f0: NDArray[np.float64]
                      ) -> tuple[NDArray[np.complex128], complex]:
    """Floquet multipliers: (the four nontrivial ones by decreasing modulus, the trivial one).

    The trivial multiplier (1 along the flow) is the eigenvalue whose eigenvector is most
    nearly parallel to the field ``f0`` at the section point (M f0 = f0), not simply the one
    closest to 1: at a fold a second multiplier approaches 1 too.
    """
    mu, vec = np.linalg.eig(M)
    mu = mu.astype(np.complex128)
    fn = f0 / max(float(np.linalg.norm(f0)), 1e-300)
    par = np.abs(vec.conj().T @ fn) / np.maximum(np.linalg.norm(vec, axis=0), 1e-300)
    k = int(np.argmax(par - 1e-3 * np.abs(mu - 1.0)))
    rest = np.delete(mu, k)
    return rest[np.argsort(-np.abs(rest))], complex(mu[k])


def orbit_measures(sys_: PWLSystem, fr: FlowResult, n_per_seg: int = 64
                   ) -> tuple[float, float, float, NDArray[np.float64]]:
    """(max |theta|, max |hub accel.| / G0, theta_max + theta_min, max |x_i|) over the orbit ``fr``.

    In units of theta_fp: [-], [g/rad], [-] (0 for a symmetric orbit; sampled), state units.
    The extremum of |theta| is refined to the root
    of theta' (Brent), the hub acceleration y'' + L theta'' is taken from the exact field
    on ~64 samples per modal period.
    """
    th_max, hub_max, hi, lo = 0.0, 0.0, -math.inf, math.inf
    xabs = np.zeros(_N)
    for s in fr.segments:
        if s.tau <= 0:
            continue
        n = max(8, int(math.ceil(n_per_seg * s.tau / (48 * sys_.h_sample))) + 8)
        ts = np.linspace(0.0, s.tau, n)
        c = sys_.modal(s.r, s.x0)
        X = sys_.states(s.r, c, ts)
        D = X @ sys_.A[s.r + 1].T + sys_.b[s.r + 1]
        hi, lo = max(hi, float(X[:, _THETA].max())), min(lo, float(X[:, _THETA].min()))
        xabs = np.maximum(xabs, np.abs(X).max(axis=0))
        th = np.abs(X[:, _THETA])
        i = int(np.argmax(th))
        if th[i] > th_max:
            th_max = float(th[i])
            if 0 < i < n - 1 and D[i - 1, _THETA] * D[i + 1, _THETA] < 0:
                def thd(t: float, r: int = s.r, cc: NDArray[np.complex128] = c) -> float:
                    return float(sys_.field(sys_.states(r, cc, np.array([t]))[0], r)[_THETA])

                tm = brentq(thd, ts[i - 1], ts[i + 1], xtol=1e-14)
                th_max = max(th_max, abs(float(sys_.states(s.r, c, np.array([tm]))[0, _THETA])))
        hub = np.abs(D[:, _Y_DOT] + sys_.L * D[:, _THETA_DOT])  # y'' + L theta''
        hub_max = max(hub_max, float(hub.max()))
    return th_max, hub_max / G0, hi + lo, xabs


@dataclass(frozen=True)
class Shooting:
    """Residual and exact Jacobian of the shooting equations at one (x0, T, V).

    Attributes
    ----------
    F : ndarray (6,)
        ``[phi_t(x0) -/+ x0, theta0 - 1]`` with t = T (full period) or T/2 (symmetric orbit,
        ``phi_{T/2}(x0) + x0``).
    J : ndarray (6, 7)
        d F / d (x0, T, V).
    flow : FlowResult
        The flow over t.
    monodromy : ndarray (5, 5)
        Full-period monodromy (M_half^2 for a symmetric orbit: the field is odd, so the
        second half's transition matrix equals the first's).
    """

    F: NDArray[np.float64]
    J: NDArray[np.float64]
    flow: FlowResult
    monodromy: NDArray[np.float64]


def shooting(sys_: PWLSystem, x0: NDArray[np.float64], T: float, *, symmetric: bool = True,
             with_dv: bool = False) -> Shooting:
    """Evaluate the shooting equations and their exact Jacobian.

    Parameters
    ----------
    sys_ : PWLSystem
    x0 : ndarray (5,)
        Section state, units of theta_fp.
    T : float
        Period [s].
    symmetric : bool
        Look for an odd-symmetric orbit (x(T/2) = -x0: the field is odd, f(-x) = -f(x)),
        integrating half a period; else the full period (x(T) = x0).
    with_dv : bool
        Fill the speed column of ``J`` (else zeros).
    """
    half = 0.5 if symmetric else 1.0
    sign = 1.0 if symmetric else -1.0
    fr = flow(sys_, x0, half * T, with_dv=with_dv)
    F = np.r_[fr.x_end + sign * x0, x0[_THETA] - sys_.fp]
    J = np.zeros((_N + 1, _N + 2))
    J[UX, UX] = fr.M + sign * np.eye(_N)
    J[UX, UT] = half * sys_.field(fr.x_end, fr.r_end)
    J[UX, UV] = fr.dx_dV
    J[UT, _THETA] = 1.0
    Mfull = fr.M @ fr.M if symmetric else fr.M
    return Shooting(F, J, fr, Mfull)


def _newton(sys_: PWLSystem, x0: NDArray[np.float64], T: float, tol: float, max_iter: int, symmetric: bool
            ) -> tuple[NDArray[np.float64], float, Shooting, int]:
    x, T = np.array(x0, float), float(T)
    scale = max(sys_.fp, float(np.abs(x).max()))
    for it in range(1, max_iter + 1):
        sh = shooting(sys_, x, T, symmetric=symmetric)
        d = np.linalg.solve(sh.J[:, :UV], -sh.F)
        x = x + d[UX]
        T = T + d[UT]
        if not (math.isfinite(T) and T > 0):
            raise OrbitSolveError(f"Newton left the admissible periods (T = {T:g} s)")
        if np.abs(d[UX]).max() <= tol * scale and abs(d[UT]) <= tol * T:
            return x, T, shooting(sys_, x, T, symmetric=symmetric), it
    raise OrbitSolveError(f"Newton did not converge in {max_iter} iterations at V = {sys_.V:g} m/s")


def make_orbit(sys_: PWLSystem, x0: NDArray[np.float64], T: float, sh: Shooting, iters: int) -> Orbit:
    """Assemble an :class:`Orbit` from a converged section state, period and shooting result."""
    mu, triv = split_multipliers(sh.monodromy, sys_.field(x0, _region(x0, sys_.fp)))
    th, hub, _, _ = orbit_measures(sys_, sh.flow)
    return Orbit(sys_.V, sys_.C_Sh, np.asarray(x0, float) / sys_.fp, float(T), mu, triv, th / sys_.fp,
                 hub / sys_.fp, iters)


def solve_orbit(params: NLGParams, V: float, x0: NDArray[np.float64], T: float, *, C_Sh: float | None = None,
                symmetric: bool = True, theta_fp: float = 1.0, tol: float = 1e-11, max_iter: int = 30) -> Orbit:
    """Newton shooting for the periodic orbit near a guess.

    Parameters
    ----------
    params : NLGParams
    V : float
        Speed [m/s].
    x0 : ndarray (5,)
        Guess of the section state, units of theta_fp (theta near 1, theta' > 0).
    T : float
        Guess of the period [s].
    C_Sh : float, optional
        Damper [N m s/rad]; default ``params.C_Sh``.
    symmetric : bool
        Solve for an odd-symmetric orbit over half a period (see :func:`shooting`).
    theta_fp : float
        Free play in the units of ``x0`` (default 1: units of theta_fp; the free play in rad
        solves in SI).  The returned :class:`Orbit` is in units of theta_fp either way.
    tol : float
        Relative Newton step tolerance.

    Raises
    ------
    OrbitSolveError
        If Newton fails.
    """
    sys_ = pwl_system(params, V, C_Sh, theta_fp=theta_fp)
    x, T, sh, it = _newton(sys_, x0, T, tol, max_iter, symmetric)
    return make_orbit(sys_, x, T, sh, it)


def describing_function(amp_rel: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Single-harmonic describing function of the dead zone, N(A) / K_theta [-].

    ``N(A) = K_theta (1 - (2/pi)(asin(fp/A) + (fp/A) sqrt(1 - (fp/A)^2)))`` for A > fp, 0
    otherwise; ``amp_rel`` = A / theta_fp.
    """
    a = np.asarray(amp_rel, dtype=float)
    u = np.clip(1.0 / np.maximum(a, 1.0), 0.0, 1.0)
    return np.where(a > 1.0, 1.0 - (2.0 / math.pi) * (np.arcsin(u) + u * np.sqrt(1.0 - u * u)), 0.0)


def orbit_from_guess(params: NLGParams, V: float, amp_rel: float, *, C_Sh: float | None = None,
                     symmetric: bool = True) -> Orbit:
    """Periodic orbit at V from a single-harmonic guess of amplitude ``amp_rel`` theta_fp.

    The guess is the least-damped oscillatory mode of the describing-function equivalent
    linear system (K_theta -> N(A)), scaled to theta amplitude ``amp_rel`` and phased so
    that theta = theta_fp, theta' > 0 at t = 0; Newton then converges on the exact orbit.
    """
    c_sh = params.C_Sh if C_Sh is None else float(C_Sh)
    sys_ = pwl_system(params, V, c_sh)
    n = float(describing_function(amp_rel))
    A_eq = sys_.A[1] + n * (sys_.A[2] - sys_.A[1])
    lam, vec = np.linalg.eig(A_eq)
    osc = np.flatnonzero(lam.imag > 1e-6)
    k = int(osc[np.argmax(lam.real[osc])])
    w = float(lam[k].imag)
    v = vec[:, k] / vec[_THETA, k]  # theta component 1 (complex)
    # x(t) = amp Re(v e^{i(w t + p)}), theta = amp cos(w t + p): theta = 1 rising at t = 0
    p = -math.acos(min(1.0, 1.0 / amp_rel))
    x0 = (amp_rel * v * np.exp(1j * p)).real
    return solve_orbit(params, V, x0, 2 * math.pi / w, C_Sh=c_sh, symmetric=symmetric)
