"""Pseudo-arclength continuation of limit cycles in V, folds, and the coexistence zone.

The orbits are those of :mod:`.shooting` (exact solution of the piecewise-linear ODE, units
of theta_fp).  Unknowns ``X = (x0[5], T, V)``: section state (theta = theta_fp, theta' > 0),
period [s] and speed [m/s].  Each step predicts along the unit tangent (in a metric scaled by
the current amplitude, so the large branch is followed in roughly logarithmic steps toward
the linear critical speed) and corrects with Newton on the shooting equations plus the
arclength hyperplane, with the exact Jacobian of :func:`.shooting.shooting`.

Two families are followed (the field is odd, f(-x) = -f(x)):

* the **symmetric** branch (x(T/2) = -x0), born at the steering-free critical speed with
  theta_max / theta_fp -> 1.  At C_Sh = 50: stable to 63.68 km/h, unstable (one real
  multiplier > 1, symmetry breaking) to the pitchfork at 110.38 km/h, stable to the upper fold
  at 178.95 km/h, unstable back to the lower fold at 158.24 km/h, then the large stable branch
  (lateral mode, ~29.6 Hz) that grows without bound toward the linear critical speed 266.65;
* the **asymmetric** pair (theta touches one side of the free play only; mirror images),
  between the two pitchforks: unstable 63.90-77.18 km/h (a multiplier through -1: period
  doubling; the simulator's attractor there is a period-doubled orbit, not continued here),
  stable 77.18-111.62 km/h (fold), unstable back to the pitchfork at 110.38 km/h.  The
  simulator's small LCO at 78-110 km/h is this orbit.

If the symmetric branch reaches the linear critical speed without turning (C_Sh >~ 88), the
large branch is a separate curve; it is found from a large-amplitude orbit near the linear
critical speed and continued down through its fold.

Folds are where dV/ds changes sign; they are refined by Brent's method on the arclength
of the step that crossed (the root of the tangent's V component).  A smooth fold has a
multiplier at +1 (checked); a turning point without one is a *corner* where the orbit grazes a
free-play edge (the map is only piecewise smooth there) and is reported apart.  Stability
changes that are not folds (pitchforks, period doublings) are refined on max |mu| = 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..analysis import critical_speed
from ..params import KMH, NLGParams
from .shooting import (
    _THETA_DOT,
    UT,
    UV,
    UX,
    Orbit,
    OrbitSolveError,
    PWLSystem,
    Shooting,
    flow,
    orbit_from_guess,
    orbit_measures,
    pwl_system,
    shooting,
    solve_orbit,
    split_multipliers,
)

__all__ = ["BranchPoint", "Branch", "Diagram", "continue_branch", "lco_diagram", "orbit_on_branch"]

_V = UV
#: The continuation toward the branch start stops at theta_max / theta_fp < 1 + _GRAZE (the
#: section theta = theta_fp degenerates there: the orbit only grazes the free-play edge).
_GRAZE = 1e-3
#: A refined turning point is a smooth fold if a nontrivial multiplier is within this of +1.
_FOLD_MU_TOL = 1e-3


@dataclass(frozen=True)
class BranchPoint:
    """One converged orbit on a branch (units of theta_fp)."""

    X: NDArray[np.float64]
    tangent: NDArray[np.float64]
    amp: float
    hub: float
    asym: float
    multipliers: NDArray[np.complex128]
    s: float
    xscale: NDArray[np.float64]
    event: str = ""
    kind: str = ""

    @property
    def V(self) -> float:
        """Speed [m/s]."""
        return float(self.X[_V])

    @property
    def stable(self) -> bool:
        """All nontrivial multipliers inside the unit circle."""
        return bool(np.all(np.abs(self.multipliers) < 1.0))


@dataclass(frozen=True)
class Branch:
    """A piece of a limit-cycle branch of one stability (SI and km/h, theta in theta_fp).

    Attributes
    ----------
    V : ndarray
        Speeds [m/s], in arclength order.
    theta_amplitude_rel : ndarray
        max |theta| / theta_fp over the orbit [-].
    hub_accel_g_per_rad : ndarray
        Peak hub lateral acceleration y'' + L theta'' per unit theta_fp [g/rad]
        (multiply by theta_fp [rad] for g).
    frequency_hz : ndarray
        1 / period [Hz].
    multipliers : ndarray (n, 4) of complex
        Nontrivial Floquet multipliers [-].
    stable : bool
        Every orbit of the piece is stable (inner points; the end points may be the
        fold / pitchfork points shared with the neighbouring piece).
    symmetric : bool
        Odd-symmetric orbits (theta touches both sides of the free play); else the
        asymmetric pair (one of the two mirror images).
    C_Sh : float
        Damper [N m s/rad].
    section_states : ndarray (n, 5)
        Section states x0 / theta_fp (theta = theta_fp, theta' > 0) [SI / rad].
    periods_s : ndarray (n,)
        Periods [s].
    """

    V: NDArray[np.float64]
    theta_amplitude_rel: NDArray[np.float64]
    hub_accel_g_per_rad: NDArray[np.float64]
    frequency_hz: NDArray[np.float64]
    multipliers: NDArray[np.complex128]
    stable: bool
    symmetric: bool
    C_Sh: float
    section_states: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 5)))
    periods_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @property
    def speeds_kmh(self) -> NDArray[np.float64]:
        """Speeds [km/h]."""
        return self.V / KMH

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form (the CLI's ``branches`` entries)."""
        return {"stable": self.stable, "symmetric": self.symmetric,
                "speeds_kmh": self.speeds_kmh.tolist(),
                "theta_amplitude_rel": self.theta_amplitude_rel.tolist(),
                "hub_accel_g_per_rad": self.hub_accel_g_per_rad.tolist(),
                "frequency_hz": self.frequency_hz.tolist(),
                "max_abs_multiplier": np.abs(self.multipliers).max(axis=1).tolist()}


@dataclass(frozen=True)
class Diagram:
    """The limit-cycle diagram at one C_Sh.

    Attributes
    ----------
    C_Sh : float
        Damper [N m s/rad].
    branches : tuple of Branch
        Stable / unstable pieces (split at folds and stability changes).
    folds_kmh : tuple of float
        Fold speeds of the symmetric branch [km/h], in arclength order.
    pitchfork_kmh : tuple of float
        Stability changes of the symmetric branch that are not folds (symmetry breaking) [km/h].
    start_kmh, end_kmh : float
        Steering-free and linear critical speeds [km/h]: the branch's birth (amplitude
        theta_fp) and the asymptote of the large branch.
    stop_reason : str
        Why the symmetric continuation stopped.
    """

    C_Sh: float
    branches: tuple[Branch, ...]
    folds_kmh: tuple[float, ...]
    pitchfork_kmh: tuple[float, ...]
    start_kmh: float
    end_kmh: float
    stop_reason: str
    n_points: int = 0
    extra: dict[str, float] = field(default_factory=dict)
    lower_folds_kmh: tuple[float, ...] = ()
    upper_folds_kmh: tuple[float, ...] = ()
    small_fold_kmh: float = math.nan
    large_fold_kmh: float = math.nan

    @property
    def coexistence_kmh(self) -> tuple[float, float] | None:
        """Speed range [km/h] where the large LCO coexists with a smaller attractor, or None.

        From the large branch's fold (``large_fold_kmh``: where it turns back, the lower
        fold of the S) to the small branch's fold (``small_fold_kmh``: the first upper fold
        along the branch from its start) if there is one, else to the linear critical speed
        (the small branch then reaches it; above it the large orbits no longer exist).  If
        the large fold lies below the steering-free critical speed, the other attractor
        there is the rest state.
        """
        if not math.isfinite(self.large_fold_kmh):
            return None
        hi = self.small_fold_kmh if math.isfinite(self.small_fold_kmh) else self.end_kmh
        return (self.large_fold_kmh, min(hi, self.end_kmh))


class _Cont:
    """Predictor-corrector machinery for one (params, C_Sh, symmetry)."""

    def __init__(self, params: NLGParams, C_Sh: float, symmetric: bool, tol: float = 1e-10) -> None:
        self.p, self.c, self.sym, self.tol = params, float(C_Sh), symmetric, tol

    def eval(self, X: NDArray[np.float64], with_dv: bool = True) -> tuple[PWLSystem, Shooting]:
        sys_ = pwl_system(self.p, float(X[_V]), self.c)
        return sys_, shooting(sys_, X[UX], float(X[UT]), symmetric=self.sym, with_dv=with_dv)

    def sigma(self, X: NDArray[np.float64], xscale: NDArray[np.float64]) -> NDArray[np.float64]:
        """Component scales of the arclength metric: each state's max |x_i| over the orbit, T, 10 km/h."""
        return np.r_[np.maximum(xscale, 1e-6 * float(xscale.max())), float(X[UT]), 10.0 * KMH]

    def correct(self, Xp: NDArray[np.float64], t: NDArray[np.float64], wt: NDArray[np.float64],
                max_iter: int = 8) -> tuple[NDArray[np.float64], int]:
        X = Xp.copy()
        for it in range(1, max_iter + 1):
            _, sh = self.eval(X)
            G = np.r_[sh.F, float((t * wt) @ (X - Xp))]
            JJ = np.vstack([sh.J, t * wt])
            d = np.linalg.solve(JJ, -G)
            X = X + d
            if not (X[UT] > 0 and X[_V] > 0 and np.all(np.isfinite(X))):
                raise OrbitSolveError("corrector left the admissible region")
            if np.max(np.abs(d) * np.sqrt(wt)) < self.tol:
                return X, it
        raise OrbitSolveError("corrector did not converge")

    def point(self, X: NDArray[np.float64], t_prev: NDArray[np.float64] | None, wt: NDArray[np.float64],
              s: float) -> BranchPoint:
        sys_, sh = self.eval(X)
        if t_prev is None:
            sc = 1.0 / np.sqrt(wt)
            _, _, vt = np.linalg.svd(sh.J * sc)
            tan = vt[-1] * sc
        else:
            tan = np.linalg.solve(np.vstack([sh.J, t_prev * wt]), np.r_[np.zeros(6), 1.0])
        amp, hub, asym, xscale = orbit_measures(sys_, sh.flow)
        mu, _ = split_multipliers(sh.monodromy, sys_.field(X[UX], 1 if X[_THETA_DOT] > 0 else 0))
        if self.sym:
            asym = 0.0
        tan = tan / math.sqrt(float((tan * tan) @ wt))
        return BranchPoint(X.copy(), tan, amp, hub, asym, mu, s, xscale)


def continue_branch(params: NLGParams, C_Sh: float, X0: NDArray[np.float64], direction: int, *,
                    symmetric: bool = True, ds0: float = 0.02, ds_min: float = 1e-5, ds_max: float = 0.25,
                    amp_cap: float = 1e3, v_max: float = math.inf, max_steps: int = 3000,
                    trace: list[tuple[float, int, float]] | None = None
                    ) -> tuple[list[BranchPoint], list[BranchPoint], list[BranchPoint], str]:
    """Follow a branch from the converged orbit ``X0`` in the direction of V given by ``direction``.

    Parameters
    ----------
    params : NLGParams
    C_Sh : float
        Damper [N m s/rad].
    X0 : ndarray (7,)
        Converged ``(x0, T, V)`` (units of theta_fp; s; m/s).
    direction : {+1, -1}
        Initial sense of V.
    symmetric : bool
        Follow symmetric orbits (half-period shooting) or full-period ones.
    ds0, ds_min, ds_max : float
        Initial, smallest and largest arclength step in the scaled metric [-] (0.1 ~ 10 %
        amplitude or 1 km/h).
    amp_cap : float
        Stop when max |theta| / theta_fp exceeds it.
    v_max : float
        Stop when V exceeds it [m/s] (the linear critical speed).
    max_steps : int
        Largest number of accepted steps.
    trace : list, optional
        Receives ``(ds, newton_iterations, cos(tangent angle))`` of every attempted step.

    Returns
    -------
    points, folds, changes, stop_reason
        Accepted points in arclength order, the refined fold points, the refined
        stability changes that are not folds, and why it stopped.
    """
    cont = _Cont(params, C_Sh, symmetric)
    p0 = cont.point(np.asarray(X0, float), None, np.ones(7), 0.0)
    wt0 = cont.sigma(p0.X, p0.xscale) ** -2.0
    p0 = cont.point(p0.X, None, wt0, 0.0)
    if p0.tangent[_V] * direction < 0:
        p0 = _flip(p0, 0.0)
    pts: list[BranchPoint] = [p0]
    folds: list[BranchPoint] = []
    changes: list[BranchPoint] = []
    ds, s = ds0, 0.0
    reason = "max_steps"
    for _ in range(max_steps):
        cur = pts[-1]
        wt = cont.sigma(cur.X, cur.xscale) ** -2.0
        cur = _with_tangent(cur, cur.tangent / math.sqrt(float((cur.tangent * cur.tangent) @ wt)))
        pts[-1] = cur
        try:
            Xp = cur.X + ds * cur.tangent
            X, it = cont.correct(Xp, cur.tangent, wt)
            new = cont.point(X, cur.tangent, wt, s + ds)
            cosang = float((new.tangent * cur.tangent) @ wt)
            if trace is not None:
                trace.append((ds, it, cosang))
            if cosang < 0.97:
                raise OrbitSolveError("tangent turned too fast")
        except (OrbitSolveError, np.linalg.LinAlgError, ValueError):
            ds *= 0.3
            if ds < ds_min:
                reason = "step_failed"
                break
            continue
        if new.stable != cur.stable and new.tangent[_V] * cur.tangent[_V] > 0 and min(new.amp, cur.amp) > 1.0 + _GRAZE:
            try:
                changes.append(_refine(cont, cur, ds, wt, "stability"))
            except (OrbitSolveError, ValueError, np.linalg.LinAlgError):
                changes.append(new)
        s += ds
        if new.tangent[_V] * cur.tangent[_V] < 0 and min(new.amp, cur.amp) > 1.0 + _GRAZE:
            try:
                folds.append(_refine(cont, cur, ds, wt))
            except (OrbitSolveError, ValueError, np.linalg.LinAlgError):  # keep the nearer end point
                folds.append(min((cur, new), key=lambda q: abs(float(q.tangent[_V]))))
        pts.append(new)
        if new.amp > amp_cap:
            reason = "amplitude_cap"
            break
        if new.V > v_max:
            reason = "linear_critical_speed"
            break
        if new.amp < 1.0 + _GRAZE:
            reason = "grazing_start"  # the branch start: theta_max -> theta_fp at the steering-free V_cr
            break
        if not symmetric and (abs(new.asym) < 1e-3 * new.amp or new.asym * p0.asym <= 0):
            reason = "became_symmetric"  # reached the symmetric branch (pitchfork)
            break
        ds = min(ds_max, ds * 1.4) if it <= 3 else (ds * 0.6 if it >= 6 else ds)
    return pts, folds, changes, reason


def _refine(cont: _Cont, cur: BranchPoint, ds: float, wt: NDArray[np.float64], what: str = "fold") -> BranchPoint:
    """Refine an event inside the step of length ``ds`` from ``cur`` by Brent's method on the arclength.

    ``what = "fold"``: root of the tangent's V component; ``"stability"``: root of
    max |mu| - 1 (a stability change that is not a fold, e.g. a pitchfork).
    """
    cache: dict[float, BranchPoint] = {}

    def val(pt: BranchPoint) -> float:
        if what == "fold":
            return float(pt.tangent[_V])
        return float(np.abs(pt.multipliers).max()) - 1.0

    def g(sig: float) -> float:
        if sig == 0.0:
            return val(cur)
        X, _ = cont.correct(cur.X + sig * cur.tangent, cur.tangent, wt)
        pt = cont.point(X, cur.tangent, wt, cur.s + sig)
        cache[sig] = pt
        return val(pt)

    sig = brentq(g, 0.0, ds, xtol=1e-9 * ds, rtol=1e-12)
    if sig not in cache:
        g(sig)
    return cache[sig]


def _start_orbit(params: NLGParams, C_Sh: float, V: float, symmetric: bool, want_asym: bool = False
                 ) -> NDArray[np.float64] | None:
    for a in (1.05, 1.1, 1.02, 1.2, 1.5):
        try:
            o = orbit_from_guess(params, V, a, C_Sh=C_Sh, symmetric=symmetric)
        except (OrbitSolveError, np.linalg.LinAlgError, ValueError):
            continue
        if o.theta_amplitude_rel <= 1.0 + 1e-6:
            continue
        if want_asym:
            fr = flow(pwl_system(params, V, C_Sh), o.x0, o.period, with_dv=False)
            if any(seg.r == -1 for seg in fr.segments):
                continue  # touches both sides: not the asymmetric orbit
        return np.r_[o.x0, o.period, V]
    return None


def _pieces(pts: list[BranchPoint], cuts: set[int], C_Sh: float, symmetric: bool) -> list[Branch]:
    """Split a point list at the indices ``cuts`` (shared end points) into Branch pieces."""
    out: list[Branch] = []
    bounds = [0, *sorted(cuts), len(pts) - 1]
    for i0, i1 in zip(bounds[:-1], bounds[1:]):
        if i1 <= i0:
            continue
        seg = pts[i0:i1 + 1]
        if len(seg) <= 3 and abs(seg[-1].V - seg[0].V) < 0.05 * KMH:
            continue  # a sliver between two events at a junction (pitchfork / fold on top of each other)
        inner = seg[1:-1] if len(seg) > 2 else seg
        stable = sum(p.stable for p in inner) * 2 > len(inner)
        out.append(Branch(
            V=np.array([p.V for p in seg]), theta_amplitude_rel=np.array([p.amp for p in seg]),
            hub_accel_g_per_rad=np.array([p.hub for p in seg]),
            frequency_hz=np.array([1.0 / p.X[UT] for p in seg]),
            multipliers=np.array([p.multipliers for p in seg]), stable=bool(stable),
            symmetric=symmetric, C_Sh=C_Sh, section_states=np.array([p.X[UX] for p in seg]),
            periods_s=np.array([p.X[UT] for p in seg])))
    return out


def lco_diagram(params: NLGParams, C_Sh: float | None = None, *, amp_cap: float = 1e3,
                asymmetric: bool = True) -> Diagram:
    """All limit-cycle branches at one damper value: continuation from near the branch start.

    Parameters
    ----------
    params : NLGParams
        Parameters (theta_fp unused: results in units of theta_fp).
    C_Sh : float, optional
        Damper [N m s/rad]; default ``params.C_Sh``.
    amp_cap : float
        Stop the large branch at this max |theta| / theta_fp.
    asymmetric : bool
        Also follow the asymmetric pair.

    Returns
    -------
    Diagram
    """
    c_sh = params.C_Sh if C_Sh is None else float(C_Sh)
    v_sf = critical_speed(params, C_Sh=c_sh, steering_free=True).speed_mps
    v_lin = critical_speed(params, C_Sh=c_sh).speed_mps
    if not (v_sf < v_lin):
        return Diagram(c_sh, (), (), (), v_sf / KMH, v_lin / KMH, "no_free_play_zone")
    X0 = None
    for frac in (0.3, 0.2, 0.1, 0.45, 0.05):
        X0 = _start_orbit(params, c_sh, v_sf + frac * (v_lin - v_sf), True)
        if X0 is not None:
            break
    if X0 is None:
        return Diagram(c_sh, (), (), (), v_sf / KMH, v_lin / KMH, "no_start_orbit")
    allp, folds, changes, (_, reason) = _two_way(params, c_sh, X0, True, amp_cap, v_lin)
    small_fold, large_fold = _s_folds(folds)
    branches = _pieces(allp, _cuts(allp), c_sh, True)
    n_pts = len(allp)
    if reason != "amplitude_cap":
        # the large branch did not come out of the small one: start it near the linear V_cr
        try:
            o = orbit_from_guess(params, 0.99 * v_lin, 30.0, C_Sh=c_sh)
            big, bfolds, bchanges, (r_dn, _) = _two_way(params, c_sh, np.r_[o.x0, o.period, o.V], True,
                                                        amp_cap, v_lin)
        except (OrbitSolveError, np.linalg.LinAlgError, ValueError):
            big = []
        if big and r_dn == "grazing_start":  # the same branch, traced whole this time: use it alone
            allp, folds, changes, reason = big, bfolds, bchanges, "amplitude_cap"
            small_fold, large_fold = _s_folds(folds)
            branches = _pieces(allp, _cuts(allp), c_sh, True)
            n_pts = len(allp)
        elif big:
            branches += _pieces(big, _cuts(big), c_sh, True)
            lows = [f for f in bfolds if f.kind == "lower"]
            if lows:
                large_fold = min(lows, key=lambda p: p.V)
            folds = sorted(folds + bfolds, key=lambda p: p.V)
            changes += bchanges
            n_pts += len(big)
            allp = allp + big
    pitch = tuple(c.V / KMH for c in changes)
    extra: dict[str, float] = {}
    for i, q in enumerate(sorted((q for q in allp if q.event == "corner"), key=lambda q: q.V)):
        extra[f"corner_{i}_kmh"] = q.V / KMH  # turning points without a unit multiplier (grazing)
    if asymmetric and len(pitch) >= 2:
        Xa = None
        v0, v1 = pitch[0] * KMH, pitch[1] * KMH
        for frac in (0.5, 0.3, 0.7, 0.15, 0.4, 0.6, 0.85):
            Xa = _start_orbit(params, c_sh, v0 + frac * (v1 - v0), False, want_asym=True)
            if Xa is not None:
                break
        if Xa is not None:
            aall, afolds, achanges, _ = _two_way(params, c_sh, Xa, False, amp_cap, v_lin)  # noqa: F841
            branches += _pieces(aall, _cuts(aall), c_sh, False)
            n_pts += len(aall)
            afolds = [f for f in afolds if min(abs(f.V / KMH - v) for v in pitch) > 0.01]  # not the junction
            for i, f in enumerate(afolds):
                extra[f"asymmetric_fold_{i}_kmh"] = f.V / KMH
            for i, f in enumerate(achanges):
                extra[f"asymmetric_stability_change_{i}_kmh"] = f.V / KMH
    lower = [f.V / KMH for f in folds if f.kind == "lower"]
    upper = [f.V / KMH for f in folds if f.kind == "upper"]
    return Diagram(c_sh, tuple(branches), tuple(sorted(f.V / KMH for f in folds)), pitch, v_sf / KMH,
                   v_lin / KMH, reason, n_points=n_pts, extra=extra, lower_folds_kmh=tuple(sorted(lower)),
                   upper_folds_kmh=tuple(sorted(upper)),
                   small_fold_kmh=small_fold.V / KMH if small_fold is not None else math.nan,
                   large_fold_kmh=large_fold.V / KMH if large_fold is not None else math.nan)


def _two_way(params: NLGParams, c_sh: float, X0: NDArray[np.float64], symmetric: bool, amp_cap: float,
             v_lin: float) -> tuple[list[BranchPoint], list[BranchPoint], list[BranchPoint], tuple[str, str]]:
    """Continue from X0 both ways; one point list in arclength order with events marked.

    Returns the points, the smooth folds, the stability changes and the stop reasons
    (decreasing-V end, increasing-V end).
    """
    down, f_dn, c_dn, r_dn = continue_branch(params, c_sh, X0, -1, symmetric=symmetric, amp_cap=amp_cap,
                                             v_max=v_lin)
    up, f_up, c_up, r_up = continue_branch(params, c_sh, X0, +1, symmetric=symmetric, amp_cap=amp_cap,
                                             v_max=v_lin)
    pts = [_flip(p, -p.s) for p in reversed(down)] + up[1:]
    folds = [_flip(f, -f.s) for f in f_dn] + f_up
    changes = [_flip(f, -f.s) for f in c_dn] + c_up
    allp = sorted(pts + [_mark(f, "fold") for f in folds] + [_mark(c, "stability") for c in changes],
                  key=lambda p: p.s)
    out_folds = []
    for i, p in enumerate(allp):
        if p.event == "fold":
            nb = [allp[j].V for j in (i - 1, i + 1) if 0 <= j < len(allp)]
            kind = "lower" if nb and min(nb) > p.V else ("upper" if nb and max(nb) < p.V else "fold")
            # a smooth fold (saddle-node) has a multiplier at +1; a turn without one is a corner of
            # the branch where the orbit grazes a free-play edge (nonsmooth): not counted as a fold
            event = "fold" if float(np.min(np.abs(p.multipliers - 1.0))) < _FOLD_MU_TOL else "corner"
            allp[i] = p = BranchPoint(p.X, p.tangent, p.amp, p.hub, p.asym, p.multipliers, p.s, p.xscale,
                                      event, kind)
            if event == "fold":
                out_folds.append(p)
    return allp, out_folds, [p for p in allp if p.event == "stability"], (r_dn, r_up)


def _s_folds(folds: list[BranchPoint]) -> tuple[BranchPoint | None, BranchPoint | None]:
    """The S's fold pair: the first upper fold along the branch (the small LCO ends) and the next
    lower fold after it (the large LCO begins); ``folds`` in arclength order from the start."""
    small = next((f for f in folds if f.kind == "upper"), None)
    large = next((f for f in folds if f.kind == "lower" and small is not None and f.s > small.s), None)
    return small, large


def _cuts(pts: list[BranchPoint]) -> set[int]:
    """Indices where a branch is split into pieces: folds and stability changes (not corners)."""
    return {i for i, p in enumerate(pts) if p.event in ("fold", "stability")}


def _mark(p: BranchPoint, event: str) -> BranchPoint:
    return BranchPoint(p.X, p.tangent, p.amp, p.hub, p.asym, p.multipliers, p.s, p.xscale, event)


def _with_tangent(p: BranchPoint, t: NDArray[np.float64]) -> BranchPoint:
    return BranchPoint(p.X, t, p.amp, p.hub, p.asym, p.multipliers, p.s, p.xscale)


def _flip(p: BranchPoint, s: float) -> BranchPoint:
    return BranchPoint(p.X, -p.tangent, p.amp, p.hub, p.asym, p.multipliers, s, p.xscale)


def orbit_on_branch(params: NLGParams, branch: Branch, V: float) -> Orbit:
    """The exact orbit of ``branch`` at speed ``V`` [m/s] (Newton from the nearest branch point).

    Raises :class:`.shooting.OrbitSolveError` if Newton fails (e.g. V outside the piece).
    """
    i = int(np.argmin(np.abs(branch.V - V)))
    return solve_orbit(params, V, branch.section_states[i], float(branch.periods_s[i]), C_Sh=branch.C_Sh,
                       symmetric=branch.symmetric)
