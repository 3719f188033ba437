"""Figures of metrics against speed (curves per free play / damper; the sweep panels)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.transforms import blended_transform_factory
from numpy.typing import ArrayLike

from ..plotstyle import save
from .base import finite_positive

if TYPE_CHECKING:  # pragma: no cover
    from ..physics import SweepResult

__all__ = ["plot_metric_vs_speed", "plot_sweep_hub_accel"]


def plot_metric_vs_speed(
    speeds_kmh: ArrayLike,
    curves: Mapping[str, ArrayLike],
    path: str | Path | None = None,
    *,
    ylabel: str = "peak hub lateral acceleration [g]",
    title: str = "",
    log: bool = True,
    ylim: tuple[float, float] | None = None,
    vlines: Mapping[str, float | tuple[float, str]] | None = None,
    hlines: Mapping[str, float] | None = None,
    diverged: Mapping[str, ArrayLike] | None = None,
    points: Mapping[str, tuple[ArrayLike, ArrayLike]] | None = None,
    legend_title: str | None = None,
    ax: Any = None,
) -> Figure:
    """Curves of one metric against forward speed (paper Figs. 7 and 9).

    Parameters
    ----------
    speeds_kmh : array_like, shape (n,)
        Forward speeds [km/h].
    curves : mapping label -> array_like, shape (n,)
        One curve per label; non-finite (and, on a log axis, non-positive) values are
        left out.
    path : str or Path, optional
    ylabel, title : str
    log : bool
        Logarithmic y axis (the accelerations span decades).
    ylim : (float, float), optional
        y limits; values below the lower limit (decayed runs) sit off the axis.
    vlines : mapping label -> float or (float, colour), optional
        Reference lines at a speed [km/h] (black unless a colour is given).
    hlines : mapping label -> float, optional
        Reference lines at a metric value.
    diverged : mapping label -> bool array_like, shape (n,), optional
        Speeds at which a curve's run diverged; drawn as x markers on the top edge.
    points : mapping label -> (speeds [km/h], values), optional
        Reference points (e.g. the values the paper quotes), drawn as black stars.
    legend_title : str, optional
    ax : matplotlib Axes, optional
        Draw into this axes instead of a new figure (``path`` is then ignored).
    """
    V = np.asarray(speeds_kmh, dtype=float)
    own = ax is None
    if own:
        fig = Figure(figsize=(9, 5.5), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    colors = [f"C{i}" for i in range(10)]
    top = blended_transform_factory(ax.transData, ax.transAxes)
    for i, (label, y) in enumerate(curves.items()):
        yy = finite_positive(y) if log else np.array(y, dtype=float)
        if not log:
            yy[~np.isfinite(yy)] = np.nan
        c = colors[i % len(colors)]
        ax.plot(V, yy, "-o", ms=2.5, lw=1.3, color=c, label=label)
        if diverged is not None and label in diverged:
            d = np.asarray(diverged[label], dtype=bool)
            if d.any():
                ax.plot(V[d], np.full(d.sum(), 0.985 - 0.025 * i), "x", ms=4, color=c, transform=top,
                        clip_on=False)
    if log:
        ax.set_yscale("log")
    if ylim is not None:
        ax.set_ylim(*ylim)
    for j, (lab, v) in enumerate((vlines or {}).items()):
        x, col = (v if isinstance(v, tuple) else (v, "k"))
        ax.axvline(x, color=col, ls=("--", ":", "-.")[j % 3] if col == "k" else "--", lw=1.0, label=lab)
    for j, (lab, (px, py)) in enumerate((points or {}).items()):
        ax.plot(np.atleast_1d(px), np.atleast_1d(py), ("*", "P", "D")[j % 3], ms=11, color="k",
                mfc="gold", zorder=5, label=lab)
    for j, (lab, v) in enumerate((hlines or {}).items()):
        ax.axhline(v, color="0.4", ls=(":", "--", "-.")[j % 3], lw=1.0, label=lab)
    if diverged is not None and any(np.any(np.asarray(d, dtype=bool)) for d in diverged.values()):
        ax.plot([], [], "x", color="k", label="diverged (× on top edge)")
    ax.set_xlabel("forward speed V [km/h]")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(title=legend_title, fontsize=8, loc="best")
    return save(fig, path) if own else fig


def plot_sweep_hub_accel(
    sweep: SweepResult,
    path: str | Path | None = None,
    *,
    by: str = "free_play",
    y_floor_g: float = 1e-3,
) -> Figure:
    """Peak hub lateral acceleration [g] against speed from a sweep, one panel per value
    of the other grid axis.

    Parameters
    ----------
    sweep : SweepResult
    path : str or Path, optional
    by : {"free_play", "c_sh"}
        ``"free_play"``: one curve per theta_fp, one panel per C_Sh (paper Fig. 7);
        ``"c_sh"``: one curve per C_Sh, one panel per theta_fp (paper Fig. 9).
    y_floor_g : float
        Lower y limit [g]; decayed runs fall below it.  The upper limit autoscales.
    """
    if by not in ("free_play", "c_sh"):
        raise ValueError(f"by = {by!r}: must be 'free_play' or 'c_sh'")
    V = sweep.speeds_kmh
    hub = sweep.hub_accel_peak_g
    div = sweep.classification == "diverge"
    panels = sweep.c_sh if by == "free_play" else sweep.free_plays_rad
    n = len(panels)
    ncol = min(n, 2)
    nrow = int(math.ceil(n / ncol))
    fig = Figure(figsize=(8.5 * ncol if ncol > 1 else 9, 5.2 * nrow), layout="constrained")
    axs = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    for k, pv in enumerate(panels):
        if by == "free_play":
            curves = {f"θ_fp = {fp:g} rad": hub[:, j, k] for j, fp in enumerate(sweep.free_plays_rad)}
            divs = {f"θ_fp = {fp:g} rad": div[:, j, k] for j, fp in enumerate(sweep.free_plays_rad)}
            ttl = f"Peak hub lateral acceleration, C_Sh = {pv:g} N m s/rad"
        else:
            curves = {f"C_Sh = {c:g} N m s/rad": hub[:, k, j] for j, c in enumerate(sweep.c_sh)}
            divs = {f"C_Sh = {c:g} N m s/rad": div[:, k, j] for j, c in enumerate(sweep.c_sh)}
            ttl = f"Peak hub lateral acceleration, θ_fp = {pv:g} rad"
        finite = hub[np.isfinite(hub) & (hub > 0)]
        hi = max(float(finite.max()) * 3.0, 10 * y_floor_g) if finite.size else 1.0
        plot_metric_vs_speed(V, curves, ax=axs[k], title=ttl, diverged=divs, ylim=(y_floor_g, hi))
    for ax in axs[n:]:
        ax.set_visible(False)
    fig.suptitle(f"Sweep over forward speed ({sweep.t_end:.3g} s per run, metrics over the last 1 s); "
                 "decayed runs fall below the axis")
    return save(fig, path)
