"""Figures of the limit-cycle continuation (matplotlib Figure objects, no pyplot state, Agg-safe).

Plotting only: the branches come from :func:`shimmy_env.physics.lco_diagram`, the
describing-function curve from :func:`shimmy_env.physics.df_branch`, the simulation dots
from :func:`shimmy_env.validation.steady_amplitudes`, the coexistence zone from
:func:`shimmy_env.physics.fold_curves` (``shimmy-env lco-branches`` and
``shimmy-env coexistence-map`` draw them).

Units: speed in km/h, amplitude in theta_max / theta_fp (one diagram serves every free play),
frequency in Hz, damper C_Sh in N m s/rad.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numpy.typing import NDArray

from ..physics import DFBranch, Diagram
from ..plotstyle import save
from .base import CLASS_STYLE

__all__ = ["plot_lco_branches", "plot_coexistence_map"]

_SYM = CLASS_STYLE["lco_small"][0]
_ASYM = "#984ea3"
_LARGE = CLASS_STYLE["lco_large"][0]


def plot_lco_branches(diagram: Diagram, path: str | Path | None = None, *, df: DFBranch | None = None,
                      sim: Mapping[str, Any] | None = None, amp_max: float = 1e3) -> Figure:
    """Amplitude and frequency of the limit cycles against speed.

    Parameters
    ----------
    diagram : Diagram
        Continuation result (stable pieces solid, unstable dashed; symmetric orbits blue,
        the asymmetric pair purple; folds marked).
    path : str or Path, optional
        Output file.
    df : DFBranch, optional
        Describing-function prediction (thin grey line, dotted where it predicts instability).
    sim : mapping, optional
        Simulator dots: ``speeds_kmh`` (nV,), ``amplitude_rel`` (nV, nS), ``ic_scales`` (nS,).
    amp_max : float
        Upper limit of the amplitude axis (log scale) [-].
    """
    fig = Figure(figsize=(13.5, 5.0), layout="constrained")
    ax, axl, axf = fig.subplots(1, 3, width_ratios=[1.3, 1.0, 0.9])
    for b in diagram.branches:
        col = _SYM if b.symmetric else _ASYM
        ls = "-" if b.stable else "--"
        for a_ in (ax, axl):
            a_.plot(b.speeds_kmh, b.theta_amplitude_rel, ls, color=col, lw=1.6)
        axf.plot(b.speeds_kmh, b.frequency_hz, ls, color=col, lw=1.5)
    for f in diagram.folds_kmh:
        af = _amp_at_fold(diagram, f)
        for a_ in (ax, axl):
            a_.plot([f], [af], "kx", ms=8, mew=2)
        ax.annotate(f"fold {f:.2f} km/h", (f, af), textcoords="offset points", xytext=(6, -12), fontsize=8)
    if df is not None:
        v = df.speeds_kmh
        a = df.theta_amplitude_rel
        for a_ in (ax, axl):
            a_.plot(np.where(df.stable, v, np.nan), a, "-", color="0.45", lw=0.8)
            a_.plot(np.where(~df.stable, v, np.nan), a, ":", color="0.45", lw=0.8)
    if sim is not None:
        S = np.asarray(sim["ic_scales"], dtype=float)
        A = np.asarray(sim["amplitude_rel"], dtype=float)
        V = np.asarray(sim["speeds_kmh"], dtype=float)
        for j in range(len(S)):
            col = _LARGE if j == len(S) - 1 and len(S) > 1 else "#1b1b1b"
            ok = np.isfinite(A[:, j]) & (A[:, j] > 1.0)
            for a_, ms in ((ax, 3.0 if j == 0 else 2.2), (axl, 2.2)):
                a_.plot(V[ok], A[ok, j], "o", ms=ms, color=col, alpha=0.75, mec="none", zorder=0)
    for vc, lab in ((diagram.start_kmh, "steering-free $V_{cr}$"), (diagram.end_kmh, "linear $V_{cr}$")):
        for a_ in (ax, axl, axf):
            a_.axvline(vc, color="0.6", lw=0.8, ls="-.")
        axl.annotate(f"{lab} {vc:.2f}", (vc, 0.5), xycoords=("data", "axes fraction"), rotation=90, fontsize=7,
                     ha="right", va="center")
    ax.set_ylim(0.98, 3.2)
    axl.set_yscale("log")
    axl.set_ylim(0.97, amp_max)
    ax.set_xlabel("speed V [km/h]")
    ax.set_ylabel(r"LCO amplitude $\theta_{max}/\theta_{fp}$")
    ax.set_title(f"Limit cycles, $C_{{Sh}}$ = {diagram.C_Sh:g} N m s/rad (exact shooting + continuation)",
                 fontsize=9)
    axl.set_xlabel("speed V [km/h]")
    axl.set_title("the same, log scale (large branch -> linear $V_{cr}$)", fontsize=9)
    axf.set_xlabel("speed V [km/h]")
    axf.set_ylabel("LCO frequency [Hz]")
    axf.set_title("frequency", fontsize=9)
    for a_ in (ax, axl, axf):
        a_.grid(alpha=0.3, which="both")
    handles = [Line2D([], [], color=_SYM, lw=1.8, label="symmetric, stable"),
               Line2D([], [], color=_SYM, lw=1.8, ls="--", label="symmetric, unstable"),
               Line2D([], [], color=_ASYM, lw=1.8, label="asymmetric pair, stable"),
               Line2D([], [], color=_ASYM, lw=1.8, ls="--", label="asymmetric pair, unstable"),
               Line2D([], [], color="k", marker="x", ls="none", label="fold")]
    if df is not None:
        handles.append(Line2D([], [], color="0.45", lw=0.8, label="describing function"))
    if sim is not None:
        sc = [float(x) for x in sim["ic_scales"]]
        handles.append(Line2D([], [], color="#1b1b1b", marker="o", ls="none", ms=3,
                              label=f"simulator, IC x {sc[0]:g}"))
        if len(sc) > 1:
            handles.append(Line2D([], [], color=_LARGE, marker="o", ls="none", ms=3,
                                  label=f"simulator, IC x {sc[-1]:g}"))
    ax.legend(handles=handles, fontsize=7, loc="upper left")
    return save(fig, path)


def _amp_at_fold(diagram: Diagram, v_kmh: float) -> float:
    best, amp = np.inf, 1.0
    for b in diagram.branches:
        for end in (0, -1):
            d = abs(float(b.speeds_kmh[end]) - v_kmh)
            if d < best:
                best, amp = d, float(b.theta_amplitude_rel[end])
    return amp


def plot_coexistence_map(c_sh: Sequence[float] | NDArray[np.float64], lower_kmh: NDArray[np.float64],
                         upper_kmh: NDArray[np.float64],
                         steering_free_kmh: NDArray[np.float64], linear_kmh: NDArray[np.float64],
                         path: str | Path | None = None, *, small_fold_kmh: NDArray[np.float64] | None = None
                         ) -> Figure:
    """The (V, C_Sh) region where the large LCO coexists with another attractor.

    Parameters
    ----------
    c_sh : sequence of float
        Damper values [N m s/rad].
    lower_kmh, upper_kmh : ndarray
        Coexistence zone at each C_Sh [km/h] (nan: none).
    steering_free_kmh, linear_kmh : ndarray
        Steering-free and linear critical speeds [km/h].
    path : str or Path, optional
    small_fold_kmh : ndarray, optional
        Upper fold of the small branch [km/h] (nan where it has none).
    """
    c = np.asarray(c_sh, dtype=float)
    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    ax = fig.subplots()
    ok = np.isfinite(lower_kmh) & np.isfinite(upper_kmh)
    ax.fill_betweenx(c, np.where(ok, lower_kmh, np.nan), np.where(ok, upper_kmh, np.nan), color=_LARGE,
                     alpha=0.3, lw=0, label="coexistence (large LCO + another attractor)")
    ax.plot(lower_kmh, c, "-o", color=_LARGE, ms=3, label="lower fold (large branch)")
    if small_fold_kmh is not None:
        ax.plot(small_fold_kmh, c, "-s", color=_SYM, ms=3, label="upper fold (small branch)")
    ax.plot(steering_free_kmh, c, "--", color="k", lw=1, label="steering-free $V_{cr}$ (LCO onset)")
    ax.plot(linear_kmh, c, "-", color="#e41a1c", lw=1.2, label="linear $V_{cr}$ (unbounded growth)")
    ax.set_xlabel("speed V [km/h]")
    ax.set_ylabel(r"shimmy damper $C_{Sh}$ [N m s/rad]")
    ax.set_title("Coexisting limit cycles (any free play: homogeneous in $\\theta_{fp}$)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return save(fig, path)
