"""Figures of a controller evaluation (:class:`shimmy_env.evaluation.EvaluationResult`).

Plotting only: every function draws data that :func:`shimmy_env.evaluation.evaluate`
computed.  Figures are built with :class:`matplotlib.figure.Figure` (no pyplot state,
Agg-safe); each function returns the figure and writes it if ``path`` is given.

* :func:`plot_pareto` - effort vs suppression rate, the passive sweep as the reference curve
  and every controller as a point;
* :func:`plot_stability_maps` - closed-loop stability map over (V, theta_fp) per controller
  (suppressed / small LCO / large LCO / diverged, worst initial condition per cell), the
  controlled analogue of the paper's Fig. 8;
* :func:`plot_accel_vs_speed` - peak steady hub lateral acceleration vs V per controller
  (paper Fig. 9 style), one panel per free play;
* :func:`plot_time_histories` - one episode per controller: theta / theta_fp, hub
  acceleration and C_Sh(t).

Units: speed km/h, free play rad, acceleration g, damper N m s/rad, time s.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from numpy.typing import NDArray

from ..plotstyle import PALETTE, edges, save, series_colors

if TYPE_CHECKING:  # pragma: no cover
    from .results import EvaluationResult

__all__ = [
    "CATEGORY_STYLE",
    "plot_pareto",
    "plot_stability_maps",
    "plot_accel_vs_speed",
    "plot_time_histories",
    "plot_all",
]

#: Colour and label of each stability-map category (the palette of :mod:`shimmy_env.plotstyle`).
CATEGORY_STYLE: dict[str, tuple[str, str]] = {
    "suppressed": (PALETTE["decay"], "suppressed (|θ| ≤ 0.25 θ_fp)"),
    "small_lco": (PALETTE["lco"], "small LCO / not yet settled (≤ 1.5 θ_fp)"),
    "large_lco": (PALETTE["large_lco"], "large LCO (> 1.5 θ_fp)"),
    "diverged": (PALETTE["diverge"], "diverged (left the state bounds)"),
}
_CATS = tuple(CATEGORY_STYLE)
_MARKERS = ("o", "s", "D", "^", "v", "P", "X", "*", "<", ">", "h", "p")
_ACCEL_FLOOR_G = 1e-6


def _per_point(result: EvaluationResult, name: str, col: str) -> NDArray[Any]:
    """Column of one controller reshaped to (n_speeds, n_free_plays, n_ics)."""
    return result.episodes.select(name)[col].reshape(result.grid.shape)


# ---------------------------------------------------------------------------- Pareto
def plot_pareto(result: EvaluationResult, path: str | Path | None = None) -> Figure:
    """Mean damping effort vs suppression rate: the passive sweep (C_min ... C_max) as the
    reference curve, every controller as a point."""
    sw = result.sweep
    fig = Figure(figsize=(9.5, 6.0), layout="constrained")
    ax = fig.subplots()
    ax.plot(sw.mean_effort, 100 * sw.suppression_rate, "-", color="0.45", lw=1.6, marker=".", ms=7, zorder=2,
            label="passive sweep (constant C_Sh)")
    step = max(1, len(sw.c_sh) // 10)
    for i in range(0, len(sw.c_sh), step):
        ax.annotate(f"{sw.c_sh[i]:g}", (sw.mean_effort[i], 100 * sw.suppression_rate[i]), textcoords="offset points",
                    xytext=(4, -11), fontsize=7, color="0.35")
    cols = series_colors(len(result.controllers))
    for k, nm in enumerate(result.controllers):
        s = result.summaries[nm]
        lbl = f"{nm}: {100 * s.suppression_rate:.1f} %, effort {s.mean_effort:.3f}"
        if s.effort_vs_least_passive is not None:
            lbl += f" ({s.effort_vs_least_passive:.2f}× least passive {s.least_passive_c_sh:g})"
        ax.plot([s.mean_effort], [100 * s.suppression_rate], _MARKERS[k % len(_MARKERS)], color=cols[k], ms=10,
                mec="k", mew=0.7, zorder=3, label=lbl)
    ax.set_xlabel("mean damping effort  mean(C_Sh) / C_max  [-]")
    ax.set_ylabel("episodes suppressed [%]")
    ax.set_xlim(-0.02, 1.05)
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    g = result.grid
    ax.set_title(f"Effort vs suppression over {g.n_points} episodes ({len(g.speeds_kmh)} speeds × "
                 f"{len(g.free_plays_rad)} free plays × {len(g.selected_ic_scales)} ICs, {result.t_end_s:g} s); "
                 "up-left is better", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    return save(fig, path)


# ---------------------------------------------------------------------------- stability maps
def _worst_category(cats: NDArray[Any]) -> NDArray[np.int64]:
    codes = np.vectorize(lambda c: _CATS.index(str(c)))(cats)
    return codes.max(axis=-1)


def plot_stability_maps(result: EvaluationResult, path: str | Path | None = None,
                        controllers: tuple[str, ...] | None = None) -> Figure:
    """Closed-loop stability map over (V, theta_fp) per controller (paper Fig. 8 analogue).

    Each cell is coloured by the worst category over its initial conditions; a number in a
    cell is how many of its ICs were suppressed when not all of them were.  For passive
    controllers the steering-free critical speed of that C_Sh is drawn (dotted): the lower
    edge of the limit-cycle zone.
    """
    from ..physics import critical_speed

    names = tuple(result.controllers if controllers is None else controllers)
    g = result.grid
    nV, nF, nS = g.shape
    n = len(names)
    ncol = 1 if n == 1 else (2 if n <= 4 else 3)
    nrow = int(math.ceil(n / ncol))
    fig = Figure(figsize=(5.2 * ncol + 2.2, 2.9 * nrow + 0.9), layout="constrained")
    axs = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False).ravel())
    cmap = ListedColormap([CATEGORY_STYLE[c][0] for c in _CATS])
    norm = BoundaryNorm(np.arange(len(_CATS) + 1) - 0.5, cmap.N)
    xe = edges(np.array(g.speeds_kmh), half_width=5.0)
    ye = edges(np.array(g.free_plays_rad), log=True, ratio=1.3)
    present: set[int] = set()
    show_text = nS > 1 and nV * nF <= 400
    for ax, nm in zip(axs, names):
        cats = _per_point(result, nm, "category")
        codes = _worst_category(cats)
        present |= set(np.unique(codes).tolist())
        ax.pcolormesh(xe, ye, codes.T, cmap=cmap, norm=norm, shading="flat")
        if show_text:
            nsup = (cats == "suppressed").sum(axis=-1)
            for i, v in enumerate(g.speeds_kmh):
                for j, fp in enumerate(g.free_plays_rad):
                    if 0 < nsup[i, j] < nS:
                        ax.text(v, fp, f"{nsup[i, j]}", ha="center", va="center", fontsize=6, color="k")
        ax.set_yscale("log")
        ax.set_xlim(xe[0], xe[-1])
        ax.set_ylim(ye[0], ye[-1])
        ax.set_yticks(list(g.free_plays_rad), [f"{fp:g}" for fp in g.free_plays_rad])
        ax.minorticks_off()
        s = result.summaries.get(nm)
        ttl = nm if len(nm) <= 38 else "…" + nm[-37:]
        if s is not None:
            ttl += f"  ({100 * s.suppression_rate:.0f} % suppressed, effort {s.mean_effort:.2f})"
        ax.set_title(ttl, fontsize=9)
        spec = result.specs.get(nm, "")
        if spec.startswith("passive:"):
            v_cr = critical_speed(result.params, C_Sh=float(spec.split(":", 1)[1]), steering_free=True,
                                  v_max_kmh=max(xe[-1], 1.0) + 10.0).speed_kmh
            if math.isfinite(v_cr) and xe[0] <= v_cr <= xe[-1]:
                ax.axvline(v_cr, color="k", ls=":", lw=1.4)
        ax.set_xlabel("V [km/h]", fontsize=8)
        ax.set_ylabel("θ_fp [rad]", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axs[n:]:
        ax.set_visible(False)
    handles: list[Any] = [Patch(color=CATEGORY_STYLE[c][0], label=CATEGORY_STYLE[c][1])
                          for i, c in enumerate(_CATS) if i in present]
    handles.append(Line2D([], [], color="k", ls=":", lw=1.4, label="steering-free V_cr of the passive C_Sh"))
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle(f"Closed-loop stability maps (worst of {nS} ICs per cell; numbers: ICs suppressed when not all; "
                 f"{result.t_end_s:g} s episodes, last {g.steady_window_s:g} s)", fontsize=10)
    return save(fig, path)


# ---------------------------------------------------------------------------- acceleration vs speed
def plot_accel_vs_speed(result: EvaluationResult, path: str | Path | None = None,
                        free_plays: tuple[float, ...] | None = None) -> Figure:
    """Peak steady hub lateral acceleration [g] vs speed per controller (paper Fig. 9 style).

    One panel per free play; each curve is the worst IC at each speed.  Speeds where some IC
    diverged are marked with x at the top of the panel (no curve point); decayed episodes fall
    to the floor (1e-6 g).
    """
    g = result.grid
    fps = tuple(g.free_plays_rad if free_plays is None else free_plays)
    jf = [int(np.argmin(np.abs(np.array(g.free_plays_rad) - f))) for f in fps]
    n = len(fps)
    ncol = min(n, 3)
    nrow = int(math.ceil(n / ncol))
    fig = Figure(figsize=(5.0 * ncol, 3.6 * nrow + 1.2), layout="constrained")
    axs = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False, sharey=True).ravel())
    cols = series_colors(len(result.controllers))
    V = np.array(g.speeds_kmh)
    top = 1.0
    curves: dict[tuple[int, int], tuple[NDArray[np.float64], NDArray[np.bool_]]] = {}
    for k, nm in enumerate(result.controllers):
        acc = _per_point(result, nm, "hub_accel_peak_g")
        div = _per_point(result, nm, "terminated").astype(bool)
        for a, j in enumerate(jf):
            finite = np.where(np.isfinite(acc[:, j, :]), acc[:, j, :], np.nan)
            worst = np.nanmax(np.where(np.isnan(finite), -np.inf, finite), axis=1)
            worst = np.where(np.isfinite(worst), worst, np.nan)
            d = div[:, j, :].any(axis=1)
            worst = np.where(d, np.nan, worst)  # a speed where some IC diverged has no finite worst case
            curves[(k, a)] = (np.asarray(np.maximum(worst, _ACCEL_FLOOR_G), dtype=float), np.asarray(d, dtype=bool))
            if np.isfinite(worst).any():
                top = max(top, float(np.nanmax(worst)))
    top *= 3.0
    for a, (ax, j) in enumerate(zip(axs, jf)):
        for k, nm in enumerate(result.controllers):
            y, d = curves[(k, a)]
            ax.plot(V, y, marker=_MARKERS[k % len(_MARKERS)], ms=3.5, lw=1.3, color=cols[k], label=nm)
            if d.any():
                ax.plot(V[d], np.full(int(d.sum()), top / 1.5), "x", color=cols[k], ms=7, mew=1.8)
        ax.set_yscale("log")
        ax.set_ylim(_ACCEL_FLOOR_G / 2, top)
        ax.grid(alpha=0.3, which="both")
        ax.set_title(f"θ_fp = {g.free_plays_rad[j]:g} rad", fontsize=9)
        ax.set_xlabel("V [km/h]")
        ax.set_ylabel("peak hub lateral accel. (last 1 s) [g]")
    for ax in axs[n:]:
        ax.set_visible(False)
    handles: list[Any] = [Line2D([], [], color=cols[k], marker=_MARKERS[k % len(_MARKERS)], label=nm)
                          for k, nm in enumerate(result.controllers)]
    handles.append(Line2D([], [], color="k", marker="x", ls="", label="diverged (some IC)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(4, len(handles)), fontsize=8)
    fig.suptitle(f"Peak steady hub lateral acceleration vs speed (worst of {len(g.selected_ic_scales)} ICs; "
                 f"floor {_ACCEL_FLOOR_G:g} g = decayed)", fontsize=10)
    return save(fig, path)


# ---------------------------------------------------------------------------- time histories
def plot_time_histories(result: EvaluationResult, path: str | Path | None = None) -> Figure:
    """Time histories of the representative episode of every controller: theta / theta_fp
    (with the gap edge and the 0.25 theta_fp suppression band), peak hub acceleration per
    step and the applied C_Sh(t)."""
    names = [nm for nm in result.controllers if nm in result.traces]
    if not names:
        fig = Figure(figsize=(6, 2))
        fig.text(0.5, 0.5, "no time histories recorded", ha="center", va="center")
        return save(fig, path)
    tr0 = result.traces[names[0]]
    n = len(names)
    fig = Figure(figsize=(14, 1.75 * n + 1.3), layout="constrained")
    axs = fig.subplots(n, 3, squeeze=False, sharex=True)
    cols = series_colors(len(result.controllers))
    ratio = result.grid.suppression_ratio
    for r, nm in enumerate(names):
        tr = result.traces[nm]
        k = result.controllers.index(nm)
        fp = tr.free_play_rad
        a0, a1, a2 = axs[r]
        a0.plot(tr.t, tr.theta / fp, color=cols[k], lw=0.7)
        for yv, ls in ((1.0, "--"), (ratio, ":")):
            a0.axhline(yv, color="0.4", ls=ls, lw=0.8)
            a0.axhline(-yv, color="0.4", ls=ls, lw=0.8)
        lim = max(1.5, float(np.nanmax(np.abs(tr.theta[len(tr.t) // 5:]) / fp)) * 1.15) if len(tr.t) > 5 else 3.0
        a0.set_ylim(-min(lim, 50.0), min(lim, 50.0))
        a0.set_ylabel("θ / θ_fp", fontsize=8)
        a0.set_title(nm, fontsize=8, loc="left")
        a1.semilogy(tr.t, np.maximum(tr.hub_accel_g, 1e-8), color=cols[k], lw=0.7)
        a1.set_ylim(1e-6, max(10.0, float(np.nanmax(tr.hub_accel_g)) * 2))
        a1.set_ylabel("hub accel [g]", fontsize=8)
        a2.plot(tr.t, tr.c_sh, color=cols[k], lw=0.6, drawstyle="steps-post")
        mean_c = float(np.mean(tr.c_sh))
        a2.axhline(mean_c, color="k", lw=0.8, ls="--")
        a2.text(0.99, 0.92, f"mean {mean_c:.0f}", transform=a2.transAxes, ha="right", va="top", fontsize=7,
                bbox={"facecolor": "white", "edgecolor": "0.6", "alpha": 0.85, "pad": 1.5})
        a2.set_ylim(result.c_min - 0.05 * result.c_max, 1.05 * result.c_max)
        a2.set_ylabel("C_Sh [N m s/rad]", fontsize=8)
        for a in (a0, a1, a2):
            a.tick_params(labelsize=7)
            a.grid(alpha=0.3)
    for a in axs[-1]:
        a.set_xlabel("t [s]")
    fig.suptitle(f"One episode per controller: V = {tr0.speed_kmh:g} km/h, θ_fp = {tr0.free_play_rad:g} rad, "
                 f"IC = {tr0.ic_scale:g} × paper IC (dashed: gap edge ±θ_fp; dotted: ±{ratio:g} θ_fp)", fontsize=10)
    return save(fig, path)


def plot_all(result: EvaluationResult, out_dir: str | Path) -> dict[str, Path]:
    """Write every figure to ``out_dir`` (PNG); returns {key: path}."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    paths = {
        "pareto": d / "pareto.png",
        "stability_maps": d / "stability_maps.png",
        "accel_vs_speed": d / "accel_vs_speed.png",
        "time_histories": d / "time_histories.png",
    }
    plot_pareto(result, paths["pareto"])
    plot_stability_maps(result, paths["stability_maps"])
    plot_accel_vs_speed(result, paths["accel_vs_speed"])
    if result.traces:
        plot_time_histories(result, paths["time_histories"])
    else:
        del paths["time_histories"]
    return paths
