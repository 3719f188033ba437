"""Time-history figures of simulation runs (one run in detail; several runs side by side)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from ..physics import KMH_PER_MPS
from ..plotstyle import PALETTE, save
from .base import G0, band, decimate

if TYPE_CHECKING:  # pragma: no cover
    from ..physics import SimulationResult

__all__ = ["plot_time_history", "plot_time_responses"]


def plot_time_history(
    result: SimulationResult,
    path: str | Path | None = None,
    *,
    title: str | None = None,
    phase_window_s: float = 1.0,
    zoom_s: float = 0.2,
    max_points: int = 40_000,
) -> Figure:
    """Time histories of one run, paper Fig. 2 / Fig. 4 style.

    Left column: strut lateral displacement y [mm], swivel angle theta [mrad] (with the
    free-play band +-theta_fp), tire deflection Delta [mm] and hub lateral acceleration
    [g] against time [s] over the whole run.  Right column: y and theta over the last
    ``zoom_s`` seconds (the waveform), and the phase planes (y, y') and (theta, theta')
    with the whole run faint and the last ``phase_window_s`` seconds bold (the steady
    orbit).

    Parameters
    ----------
    result : SimulationResult
        Output of :func:`shimmy_env.physics.simulate`.
    path : str or Path, optional
        Output file.
    title : str, optional
        Figure title; default built from the speed, free play and C_Sh.
    phase_window_s : float
        Length of the bold final stretch of the phase planes [s].
    zoom_s : float
        Length of the zoomed final stretch [s].
    max_points : int
        Whole-run lines are reduced to at most this many points (min/max per bucket, so
        the plotted band is the true envelope; 20 s at the paper's step is ~3e5 samples).
    """
    p = result.params
    t = result.t
    sl = decimate(t.size, 2 * max_points)
    fig = Figure(figsize=(13, 11), layout="constrained")
    axs = fig.subplots(4, 2)
    V_kmh = float(result.V[-1]) * KMH_PER_MPS if result.V.size else math.nan
    c_sh = float(result.C_Sh[-1]) if result.C_Sh.size else p.C_Sh
    if title is None:
        fp = f"θ_fp = {p.theta_fp:g} rad" if p.theta_fp > 0 else "linear (θ_fp = 0)"
        title = f"NLG time response: V = {V_kmh:g} km/h, {fp}, C_Sh = {c_sh:g} N m s/rad"
        if result.failed:
            title += f"  [left the state bounds at t = {t[-1]:.3g} s: diverged]"
    fig.suptitle(title)
    fp_mrad = p.theta_fp * 1e3
    series = [
        (axs[0, 0], result.y * 1e3, "y [mm]", "Strut lateral displacement y"),
        (axs[1, 0], result.theta * 1e3, "θ [mrad]", "Wheel swivel angle θ"),
        (axs[2, 0], result.Delta * 1e3, "Δ [mm]", "Tire lateral deflection Δ"),
        (axs[3, 0], result.hub_accel / G0, "hub acceleration [g]", "Hub lateral acceleration ÿ + L θ̈"),
    ]
    for ax, data, ylabel, ttl in series:
        band(ax, t, data, max_points)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(ttl)
        ax.grid(alpha=0.3)
    zoom = t >= t[-1] - zoom_s
    for ax, data, ylabel, ttl in (
        (axs[0, 1], result.y * 1e3, "y [mm]", f"y, last {zoom_s:g} s"),
        (axs[1, 1], result.theta * 1e3, "θ [mrad]", f"θ, last {zoom_s:g} s"),
    ):
        ax.plot(t[zoom], data[zoom], lw=1.0, color=PALETTE["signal"])
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(ttl)
        ax.grid(alpha=0.3)
    if p.theta_fp > 0:
        for ax in (axs[1, 0], axs[1, 1]):
            ax.axhspan(-fp_mrad, fp_mrad, color=PALETTE["free_play_band"], alpha=0.25, lw=0,
                       label=f"free play ±{p.theta_fp:g} rad")
            ax.legend(loc="upper right", fontsize=8)
    tail = t >= t[-1] - phase_window_s
    for ax, x, v, xl, vl, ttl in (
        (axs[2, 1], result.y * 1e3, result.y_dot, "y [mm]", "ẏ [m/s]", "Phase plane of y"),
        (axs[3, 1], result.theta * 1e3, result.theta_dot, "θ [mrad]", "θ̇ [rad/s]", "Phase plane of θ"),
    ):
        ax.plot(x[sl], v[sl], lw=0.4, color=PALETTE["phase_all"], label="whole run")
        ax.plot(x[tail], v[tail], lw=1.2, color=PALETTE["phase_tail"], label=f"last {phase_window_s:g} s")
        ax.set_xlabel(xl)
        ax.set_ylabel(vl)
        ax.set_title(ttl)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    if p.theta_fp > 0:
        for s in (-1, 1):
            axs[3, 1].axvline(s * fp_mrad, color=PALETTE["free_play_band"], lw=0.8, ls="--")
    return save(fig, path)


def plot_time_responses(
    results: Sequence[SimulationResult],
    path: str | Path | None = None,
    *,
    title: str = "Time responses",
    max_points: int = 40_000,
) -> Figure:
    """Compact comparison of several runs (paper Fig. 2 / Fig. 4): one row per run with
    y [mm], theta [mrad] and Delta [mm] against t [s], and a phase plane of y.

    Parameters
    ----------
    results : sequence of SimulationResult
    path : str or Path, optional
    title : str
    max_points : int
        Decimation limit per line.
    """
    n = len(results)
    fig = Figure(figsize=(13, 2.3 * n + 0.8), layout="constrained")
    axs = np.atleast_2d(fig.subplots(n, 4, squeeze=False))
    fig.suptitle(title)
    for i, r in enumerate(results):
        sl = decimate(r.t.size, max_points)
        V_kmh = float(r.V[-1]) * KMH_PER_MPS
        for j, (data, lab) in enumerate(((r.y * 1e3, "y [mm]"), (r.theta * 1e3, "θ [mrad]"),
                                         (r.Delta * 1e3, "Δ [mm]"))):
            ax = axs[i, j]
            band(ax, r.t, data, max_points, lw=0.5)
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
            ax.set_title(f"V = {V_kmh:g} km/h: {lab.split()[0]}", fontsize=9)
            if i == n - 1:
                ax.set_xlabel("t [s]")
        if r.params.theta_fp > 0:
            fp = r.params.theta_fp * 1e3
            axs[i, 1].axhspan(-fp, fp, color=PALETTE["free_play_band"], alpha=0.25, lw=0)
        ax = axs[i, 3]
        tail = r.t >= r.t[-1] - 1.0
        ax.plot(r.y[sl] * 1e3, r.y_dot[sl], lw=0.3, color=PALETTE["phase_all"])
        ax.plot(r.y[tail] * 1e3, r.y_dot[tail], lw=1.0, color=PALETTE["phase_tail"])
        ax.set_ylabel("ẏ [m/s]")
        ax.set_title(f"V = {V_kmh:g} km/h: phase plane (last 1 s bold)", fontsize=9)
        ax.grid(alpha=0.3)
        if i == n - 1:
            ax.set_xlabel("y [mm]")
    return save(fig, path)
