"""Brute-force cross-checks of the continuation with the Newmark simulator.

* :func:`steady_amplitudes`: long constant-speed runs from the paper IC times a list of
  scales (a basin map over V x IC scale), steady max |theta| / theta_fp.
* :func:`fold_checks`: the continuation's fold speeds at C_Sh = 50 against the simulator:
  the small LCO exists at V_upper - 1 km/h and not at V_upper + 1 (small IC), the large one
  at V_lower + 1 and not at V_lower - 1 (large IC), plus the brute-force bracket of each
  fold on a finer speed grid.  ``shimmy-env validate`` reports it.

Near a fold the transient is slow (a saddle-node ghost), so the runs are long
(40 s: docs/physics.md, section "Two coexisting limit cycles").  The simulator is fast: all runs go in one
:func:`shimmy_env.physics.simulate_batch` call.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..physics import KMH, Diagram, NLGParams, lco_diagram, paper_initial_state, simulate_batch

__all__ = ["steady_amplitudes", "fold_checks", "attractor_threshold", "SMALL_IC", "LARGE_IC"]

#: IC scales (paper IC multiples) that land on the small and the large LCO
#: (docs/physics.md, section "Two coexisting limit cycles").
SMALL_IC, LARGE_IC = 0.01, 20.0


def steady_amplitudes(params: NLGParams, speeds_kmh: ArrayLike, ic_scales: ArrayLike, *,
                      C_Sh: float | None = None, t_end: float = 40.0, window_s: float = 2.0,
                      initial_states: ArrayLike | None = None) -> NDArray[np.float64]:
    """Steady max |theta| / theta_fp of simulator runs on the grid speeds x IC scales.

    Parameters
    ----------
    params : NLGParams
        Parameters, ``theta_fp > 0`` [rad].
    speeds_kmh : array_like (nV,)
        Speeds [km/h].
    ic_scales : array_like (nS,)
        Multiples of the paper IC (:func:`shimmy_env.physics.paper_initial_state`) [-].
    C_Sh : float, optional
        Damper [N m s/rad]; default ``params.C_Sh``.
    t_end : float
        Run length [s].
    window_s : float
        Final window of the max [s].
    initial_states : array_like (nV * nS, 5), optional
        Explicit initial states [SI] instead of the scaled paper IC (then ``ic_scales``
        only fixes the shape).

    Returns
    -------
    ndarray (nV, nS)
        max |theta| over the last ``window_s`` / theta_fp; inf for a run that left the
        state bounds.
    """
    if not params.theta_fp > 0:
        raise ValueError(f"theta_fp = {params.theta_fp!r} rad must be > 0 for limit cycles")
    Vk = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
    S = np.atleast_1d(np.asarray(ic_scales, dtype=float))
    VV, SS = np.meshgrid(Vk, S, indexing="ij")
    if initial_states is None:
        x0 = SS.ravel()[:, None] * paper_initial_state(params)[None]
    else:
        x0 = np.asarray(initial_states, dtype=float).reshape(VV.size, 5)
    c_sh = params.C_Sh if C_Sh is None else float(C_Sh)
    res = simulate_batch(params, VV.ravel() * KMH, t_end, C_Sh=c_sh, initial_state=x0, record_tail_s=0.0)
    amp = np.array([m.theta_amplitude_rad for m in res.steady_state(window_s)]) / params.theta_fp
    return amp.reshape(VV.shape)


def attractor_threshold(diagram: Diagram) -> float:
    """An amplitude ratio between the small and the large stable LCOs (geometric mean of the
    small branch's largest and the large branch's smallest stable amplitudes) [-]."""
    lo = min((float(b.theta_amplitude_rel.min()) for b in diagram.branches
              if b.stable and b.symmetric and b.theta_amplitude_rel.max() > 50), default=math.nan)
    hi = max((float(b.theta_amplitude_rel.max()) for b in diagram.branches
              if b.stable and b.theta_amplitude_rel.max() < lo), default=math.nan)
    return math.sqrt(lo * hi)


def fold_checks(params: NLGParams | None = None, *, C_Sh: float = 50.0, theta_fp: float = 5e-4,
                delta_kmh: float = 1.0, bracket_step_kmh: float = 0.25, bracket_half_kmh: float = 1.5,
                t_end: float = 40.0, diagram: Diagram | None = None) -> dict[str, Any]:
    """Continuation fold speeds vs brute-force simulation (for ``shimmy-env validate``).

    Parameters
    ----------
    params : NLGParams, optional
        Default the baseline with ``theta_fp``.
    C_Sh : float
        Damper [N m s/rad] (50: the paper's coexistence case).
    theta_fp : float
        Free play of the simulations [rad].
    delta_kmh : float
        Offset of the existence checks from each fold [km/h].
    bracket_step_kmh, bracket_half_kmh : float
        Step and half width of the brute-force bracket scan around each fold [km/h].
    t_end : float
        Length of every run [s].
    diagram : Diagram, optional
        A precomputed continuation diagram at this C_Sh.

    Returns
    -------
    dict
        ``folds_kmh`` (continuation), ``upper_fold_kmh``, ``lower_fold_kmh``, ``checks``
        (name -> {"speed_kmh", "ic_scale", "amplitude_rel", "expect", "passed"}),
        ``brute_force_bracket_kmh`` ({"upper": [last V with the small LCO, first V without],
        "lower": [last V without the large LCO, first V with]}), ``threshold_rel`` and
        ``passed``.
    """
    p = (params or NLGParams()).replace(theta_fp=theta_fp)
    d = diagram if diagram is not None else lco_diagram(p, C_Sh, asymmetric=False)
    if not (math.isfinite(d.small_fold_kmh) and math.isfinite(d.large_fold_kmh)):
        return {"folds_kmh": list(d.folds_kmh), "passed": False, "reason": "no fold pair at this C_Sh"}
    vu, vl = d.small_fold_kmh, d.large_fold_kmh
    thr = attractor_threshold(d)
    off = np.arange(-bracket_half_kmh, bracket_half_kmh + 1e-9, bracket_step_kmh)
    up_grid = np.r_[vu - delta_kmh, vu + delta_kmh, vu + off]
    lo_grid = np.r_[vl + delta_kmh, vl - delta_kmh, vl + off]
    a_up = steady_amplitudes(p, up_grid, [SMALL_IC], C_Sh=C_Sh, t_end=t_end)[:, 0]
    a_lo = steady_amplitudes(p, lo_grid, [LARGE_IC], C_Sh=C_Sh, t_end=t_end)[:, 0]
    checks = {
        "small_below_upper_fold": (up_grid[0], SMALL_IC, a_up[0], "small", a_up[0] < thr),
        "small_gone_above_upper_fold": (up_grid[1], SMALL_IC, a_up[1], "large", a_up[1] > thr),
        "large_above_lower_fold": (lo_grid[0], LARGE_IC, a_lo[0], "large", a_lo[0] > thr),
        "large_gone_below_lower_fold": (lo_grid[1], LARGE_IC, a_lo[1], "small", a_lo[1] < thr),
    }
    su, sl = up_grid[2:], lo_grid[2:]
    small_ok = a_up[2:] < thr
    large_ok = a_lo[2:] > thr
    last_small = float(su[small_ok].max()) if small_ok.any() else math.nan
    first_large = float(sl[large_ok].min()) if large_ok.any() else math.nan
    bracket = {
        "upper": [last_small, float(su[su > last_small].min()) if np.any(su > last_small) else math.nan],
        "lower": [float(sl[sl < first_large].max()) if np.any(sl < first_large) else math.nan, first_large],
    }
    out_checks = {k: {"speed_kmh": float(v), "ic_scale": s, "amplitude_rel": float(a), "expect": e,
                      "passed": bool(ok)} for k, (v, s, a, e, ok) in checks.items()}
    return {
        "C_Sh": C_Sh, "theta_fp": theta_fp, "t_end_s": t_end,
        "folds_kmh": list(d.folds_kmh), "upper_fold_kmh": vu, "lower_fold_kmh": vl,
        "threshold_rel": thr, "checks": out_checks, "brute_force_bracket_kmh": bracket,
        "passed": all(c["passed"] for c in out_checks.values()),
    }
