"""Figures of physics results (matplotlib, no pyplot state, Agg-safe).

Plotting only: every function here draws arrays that the physics
(:mod:`shimmy_env.physics`) or the validation (:mod:`shimmy_env.validation`) computed;
nothing is simulated or analysed here.  Figures are built with
:class:`matplotlib.figure.Figure` directly, so no GUI backend is touched and the functions
are safe in threads, tests and headless servers.

Every function returns the :class:`~matplotlib.figure.Figure` and, if ``path`` is given,
also writes it (PNG by default, the format follows the file suffix).

Units on the axes: speed in km/h, displacements in mm, angles in mrad, accelerations in
g (standard gravity 9.80665 m/s^2), frequencies in Hz.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.transforms import blended_transform_factory
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:  # pragma: no cover
    from .physics import SimulationResult, SweepResult

__all__ = [
    "CLASS_STYLE",
    "MAP_CATEGORIES",
    "save",
    "plot_time_history",
    "plot_time_responses",
    "plot_metric_vs_speed",
    "plot_sweep_hub_accel",
    "plot_classification_map",
    "plot_stability_map",
    "plot_linear_damping",
    "plot_free_play_damping",
    "plot_steady_amplitudes",
    "map_categories",
]

G0 = 9.80665  # standard gravity [m/s^2]; same value as shimmy_env.physics.G0

#: Colour and label of every response class (and of the two kinds of limit cycle).
CLASS_STYLE: dict[str, tuple[str, str]] = {
    "decay": ("#4daf4a", "decay"),
    "lco_small": ("#377eb8", "small LCO (θ ≲ 1.5 θ_fp)"),
    "lco": ("#377eb8", "limit cycle (LCO)"),
    "lco_large": ("#ff7f00", "large LCO"),
    "unsettled": ("#bdbdbd", "unsettled (slow transient)"),
    "diverge": ("#e41a1c", "diverge / left state bounds"),
}

#: Category order of the classification maps.
MAP_CATEGORIES: tuple[str, ...] = ("decay", "lco_small", "lco_large", "unsettled", "diverge")


def save(fig: Figure, path: str | Path | None, *, dpi: int = 130) -> Figure:
    """Write ``fig`` to ``path`` (parent directories created) and return it.

    Parameters
    ----------
    fig : Figure
    path : str or Path or None
        Output file; ``None`` writes nothing.
    dpi : int
        Resolution [dots per inch].
    """
    if path is not None:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(p, dpi=dpi)
    return fig


def _decimate(n: int, max_points: int) -> slice:
    """Plain stride keeping at most ``max_points`` of ``n`` samples."""
    return slice(None, None, max(1, int(math.ceil(n / max_points))))


def _band(ax: Any, t: NDArray[np.float64], x: NDArray[np.float64], max_points: int, *, color: str = "#1f4e79",
          lw: float = 0.6) -> None:
    """Draw a long oscillating signal: the line itself if short enough, else the band
    between its minimum and maximum in each of ~max_points/2 time buckets (the exact
    envelope at plot resolution, without the moire of a strided line)."""
    n = x.size
    if n <= max_points:
        ax.plot(t, x, lw=lw, color=color)
        return
    k = int(math.ceil(n / (max_points // 2)))
    nb = n // k
    tb = t[: nb * k].reshape(nb, k)
    xb = x[: nb * k].reshape(nb, k)
    tc = tb.mean(axis=1)
    lo = np.nanmin(xb, axis=1)
    hi = np.nanmax(xb, axis=1)
    ax.fill_between(tc, lo, hi, color=color, lw=0, alpha=0.9)
    ax.plot(tc, lo, lw=0.4, color=color)
    ax.plot(tc, hi, lw=0.4, color=color)


def _finite_pos(a: ArrayLike) -> NDArray[np.float64]:
    """Copy of ``a`` with non-finite and non-positive values set to nan (for log axes)."""
    x = np.array(a, dtype=float)
    x[~np.isfinite(x) | (x <= 0)] = np.nan
    return x


# --------------------------------------------------------------------------- time histories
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
    sl = _decimate(t.size, 2 * max_points)
    fig = Figure(figsize=(13, 11), layout="constrained")
    axs = fig.subplots(4, 2)
    V_kmh = float(result.V[-1]) * 3.6 if result.V.size else math.nan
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
        _band(ax, t, data, max_points)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(ttl)
        ax.grid(alpha=0.3)
    zoom = t >= t[-1] - zoom_s
    for ax, data, ylabel, ttl in (
        (axs[0, 1], result.y * 1e3, "y [mm]", f"y, last {zoom_s:g} s"),
        (axs[1, 1], result.theta * 1e3, "θ [mrad]", f"θ, last {zoom_s:g} s"),
    ):
        ax.plot(t[zoom], data[zoom], lw=1.0, color="#1f4e79")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(ttl)
        ax.grid(alpha=0.3)
    if p.theta_fp > 0:
        for ax in (axs[1, 0], axs[1, 1]):
            ax.axhspan(-fp_mrad, fp_mrad, color="#ff7f00", alpha=0.25, lw=0,
                       label=f"free play ±{p.theta_fp:g} rad")
            ax.legend(loc="upper right", fontsize=8)
    tail = t >= t[-1] - phase_window_s
    for ax, x, v, xl, vl, ttl in (
        (axs[2, 1], result.y * 1e3, result.y_dot, "y [mm]", "ẏ [m/s]", "Phase plane of y"),
        (axs[3, 1], result.theta * 1e3, result.theta_dot, "θ [mrad]", "θ̇ [rad/s]", "Phase plane of θ"),
    ):
        ax.plot(x[sl], v[sl], lw=0.4, color="#9ecae1", label="whole run")
        ax.plot(x[tail], v[tail], lw=1.2, color="#08306b", label=f"last {phase_window_s:g} s")
        ax.set_xlabel(xl)
        ax.set_ylabel(vl)
        ax.set_title(ttl)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    if p.theta_fp > 0:
        for s in (-1, 1):
            axs[3, 1].axvline(s * fp_mrad, color="#ff7f00", lw=0.8, ls="--")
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
        sl = _decimate(r.t.size, max_points)
        V_kmh = float(r.V[-1]) * 3.6
        for j, (data, lab) in enumerate(((r.y * 1e3, "y [mm]"), (r.theta * 1e3, "θ [mrad]"),
                                         (r.Delta * 1e3, "Δ [mm]"))):
            ax = axs[i, j]
            _band(ax, r.t, data, max_points, lw=0.5)
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
            ax.set_title(f"V = {V_kmh:g} km/h: {lab.split()[0]}", fontsize=9)
            if i == n - 1:
                ax.set_xlabel("t [s]")
        if r.params.theta_fp > 0:
            fp = r.params.theta_fp * 1e3
            axs[i, 1].axhspan(-fp, fp, color="#ff7f00", alpha=0.25, lw=0)
        ax = axs[i, 3]
        tail = r.t >= r.t[-1] - 1.0
        ax.plot(r.y[sl] * 1e3, r.y_dot[sl], lw=0.3, color="#9ecae1")
        ax.plot(r.y[tail] * 1e3, r.y_dot[tail], lw=1.0, color="#08306b")
        ax.set_ylabel("ẏ [m/s]")
        ax.set_title(f"V = {V_kmh:g} km/h: phase plane (last 1 s bold)", fontsize=9)
        ax.grid(alpha=0.3)
        if i == n - 1:
            ax.set_xlabel("y [mm]")
    return save(fig, path)


# --------------------------------------------------------------------------- sweeps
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
        yy = _finite_pos(y) if log else np.array(y, dtype=float)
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


def map_categories(classification: ArrayLike, theta_over_fp: ArrayLike, large_ratio: float = 1.5) -> NDArray[np.int64]:
    """Integer codes into :data:`MAP_CATEGORIES`: ``lco`` is split into small and large
    limit cycles at ``theta_amplitude / theta_fp = large_ratio``.

    Parameters
    ----------
    classification : array_like of str
        Labels from the physics (decay / lco / diverge / unsettled).
    theta_over_fp : array_like
        Steady swivel amplitude over free play [-] (nan for theta_fp = 0: counts as small).
    large_ratio : float
        Threshold between the small LCO (theta ~ 1.1 theta_fp) and the large one [-].
    """
    cls = np.asarray(classification).astype(str)
    r = np.asarray(theta_over_fp, dtype=float)
    out = np.empty(cls.shape, dtype=np.int64)
    idx = {c: i for i, c in enumerate(MAP_CATEGORIES)}
    for name in ("decay", "unsettled", "diverge"):
        out[cls == name] = idx[name]
    lco = cls == "lco"
    out[lco & ~(r > large_ratio)] = idx["lco_small"]
    out[lco & (r > large_ratio)] = idx["lco_large"]
    return out


def _category_image(ax: Any, x_edges: ArrayLike, y_edges: ArrayLike, codes: ArrayLike) -> None:
    cmap = ListedColormap([CLASS_STYLE[c][0] for c in MAP_CATEGORIES])
    norm = BoundaryNorm(np.arange(len(MAP_CATEGORIES) + 1) - 0.5, cmap.N)
    ax.pcolormesh(x_edges, y_edges, codes, cmap=cmap, norm=norm, shading="flat")


def _edges(c: NDArray[np.float64], log: bool = False) -> NDArray[np.float64]:
    c = np.asarray(c, dtype=float)
    if c.size == 1:
        return np.array([c[0] * 0.8, c[0] * 1.25]) if log else np.array([c[0] - 0.5, c[0] + 0.5])
    x = np.log(c) if log else c
    mid = 0.5 * (x[1:] + x[:-1])
    e = np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])
    return np.exp(e) if log else e


def _category_legend(ax: Any, present: set[int], extra: Sequence[Any] = ()) -> None:
    handles = [Patch(color=CLASS_STYLE[c][0], label=CLASS_STYLE[c][1])
               for i, c in enumerate(MAP_CATEGORIES) if i in present]
    ax.legend(handles=list(handles) + list(extra), fontsize=8, loc="upper left",
              bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def plot_classification_map(sweep: SweepResult, path: str | Path | None = None, *, large_ratio: float = 1.5) -> Figure:
    """Response class over (speed, grid point) for any sweep: one row per
    (theta_fp, C_Sh) combination.

    Parameters
    ----------
    sweep : SweepResult
    path : str or Path, optional
    large_ratio : float
        theta / theta_fp above which a limit cycle counts as large.
    """
    nV, nf, nc = sweep.classification.shape
    fps = sweep.free_plays_rad
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = sweep.theta_amplitude_rad / np.where(fps > 0, fps, np.nan)[None, :, None]
    codes = map_categories(sweep.classification, ratio, large_ratio)
    rows, labels = [], []
    for k, c in enumerate(sweep.c_sh):
        for j, fp in enumerate(fps):
            rows.append(codes[:, j, k])
            labels.append(f"θ_fp={fp:g}, C_Sh={c:g}")
    img = np.array(rows)
    fig = Figure(figsize=(11, 1.2 + 0.42 * len(rows) + 1.0), layout="constrained")
    ax = fig.subplots()
    _category_image(ax, _edges(sweep.speeds_kmh), np.arange(len(rows) + 1) - 0.5, img)
    ax.set_yticks(np.arange(len(rows)), labels)
    ax.set_xlabel("forward speed V [km/h]")
    ax.set_ylabel("θ_fp [rad], C_Sh [N m s/rad]")
    ax.set_title(f"Response classification ({sweep.t_end:.3g} s runs; large LCO: θ > {large_ratio:g} θ_fp)")
    _category_legend(ax, set(np.unique(img).tolist()))
    return save(fig, path)


def plot_stability_map(
    speeds_kmh: ArrayLike,
    free_plays_rad: ArrayLike,
    classification: ArrayLike,
    theta_over_fp: ArrayLike,
    path: str | Path | None = None,
    *,
    v_cr_linear_kmh: float | None = None,
    v_cr_free_kmh: float | None = None,
    c_sh: float | None = None,
    large_ratio: float = 1.5,
    t_end: float | None = None,
) -> Figure:
    """Stability map over (V, theta_fp) (paper Fig. 8), log free-play axis.

    Parameters
    ----------
    speeds_kmh : array_like, shape (nV,)
        Forward speeds [km/h].
    free_plays_rad : array_like, shape (nfp,)
        Free plays [rad] (> 0).
    classification : array_like of str, shape (nV, nfp)
    theta_over_fp : array_like, shape (nV, nfp)
        Steady swivel amplitude over free play [-].
    path : str or Path, optional
    v_cr_linear_kmh, v_cr_free_kmh : float, optional
        Linear (steering-locked) and steering-free critical speeds [km/h], drawn as lines.
    c_sh : float, optional
        Damper coefficient for the title [N m s/rad].
    large_ratio : float
        theta / theta_fp above which a limit cycle counts as large.
    t_end : float, optional
        Simulated time per run for the title [s].
    """
    V = np.asarray(speeds_kmh, dtype=float)
    fp = np.asarray(free_plays_rad, dtype=float)
    codes = map_categories(classification, theta_over_fp, large_ratio)  # (nV, nfp)
    fig = Figure(figsize=(11, 5.5), layout="constrained")
    ax = fig.subplots()
    _category_image(ax, _edges(V), _edges(fp, log=True), codes.T)
    ax.set_yscale("log")
    ax.set_yticks(fp, [f"{x:g}" for x in fp])
    ax.minorticks_off()
    for a, b in zip(fp[:-1], fp[1:]):
        ax.axhline(math.sqrt(a * b), color="w", lw=0.5, alpha=0.6)  # row boundaries
    extra = []
    if v_cr_free_kmh is not None and math.isfinite(v_cr_free_kmh):
        ax.axvline(v_cr_free_kmh, color="k", ls=":", lw=1.6)
        extra.append(Line2D([], [], color="k", ls=":", lw=1.6,
                            label=f"steering-free V_cr = {v_cr_free_kmh:.1f} km/h"))
    if v_cr_linear_kmh is not None and math.isfinite(v_cr_linear_kmh):
        ax.axvline(v_cr_linear_kmh, color="k", ls="--", lw=1.6)
        extra.append(Line2D([], [], color="k", ls="--", lw=1.6,
                            label=f"linear V_cr = {v_cr_linear_kmh:.1f} km/h"))
    ax.set_xlabel("forward speed V [km/h]")
    ax.set_ylabel("torsional free play θ_fp [rad]")
    ttl = "Stability map over (V, θ_fp)"
    if c_sh is not None:
        ttl += f", C_Sh = {c_sh:g} N m s/rad"
    if t_end is not None:
        ttl += f", paper IC, {t_end:g} s runs"
    ax.set_title(ttl)
    _category_legend(ax, set(np.unique(codes).tolist()), extra)
    return save(fig, path)


# --------------------------------------------------------------------------- damping / amplitudes
def plot_linear_damping(
    speeds_kmh: ArrayLike,
    mode_damping: Mapping[str, ArrayLike],
    path: str | Path | None = None,
    *,
    sim_speeds_kmh: ArrayLike | None = None,
    sim_damping: ArrayLike | None = None,
    mode_frequency: Mapping[str, ArrayLike] | None = None,
    v_cr_kmh: float | None = None,
    v_cr_paper_kmh: float | None = 265.0,
    c_sh: float = 50.0,
    zeta_lim: tuple[float, float] | None = None,
    note: str | None = None,
) -> Figure:
    """Effective damping of the linear system against speed (paper Fig. 3).

    Parameters
    ----------
    speeds_kmh : array_like, shape (n,)
        Speeds of the eigenvalue curves [km/h].
    mode_damping : mapping label -> array_like, shape (n,)
        Damping ratio [-] of each oscillatory eigenmode (negative: growing).
    path : str or Path, optional
    sim_speeds_kmh, sim_damping : array_like, optional
        Effective damping from simulated envelopes, zeta_eff = -sigma / (2 pi f) [-].
    mode_frequency : mapping label -> array_like, optional
        Damped frequencies of the modes [Hz], drawn in a second panel.
    v_cr_kmh, v_cr_paper_kmh : float, optional
        Critical speed of the model and the paper's [km/h].
    c_sh : float
        Damper coefficient for the title [N m s/rad].
    zeta_lim : (float, float), optional
        y limits of the damping panel [-].
    note : str, optional
        Text drawn in the lower left of the damping panel.
    """
    V = np.asarray(speeds_kmh, dtype=float)
    two = mode_frequency is not None
    fig = Figure(figsize=(12 if two else 9, 5.2), layout="constrained")
    axs = fig.subplots(1, 2 if two else 1, squeeze=False)[0]
    ax = axs[0]
    for i, (lab, z) in enumerate(mode_damping.items()):
        ax.plot(V, np.asarray(z, dtype=float), lw=1.6, color=f"C{i}", label=f"eigenvalues: {lab}")
    if sim_speeds_kmh is not None and sim_damping is not None:
        ax.plot(np.asarray(sim_speeds_kmh, dtype=float), np.asarray(sim_damping, dtype=float), "ko", ms=4,
                mfc="none", label="simulation: −σ/(2πf) of the envelope")
    ax.axhline(0.0, color="0.3", lw=0.8)
    if v_cr_kmh is not None:
        ax.axvline(v_cr_kmh, color="C3", ls="--", lw=1.0, label=f"model V_cr = {v_cr_kmh:.2f} km/h")
    if v_cr_paper_kmh is not None:
        ax.axvline(v_cr_paper_kmh, color="0.5", ls=":", lw=1.2, label=f"paper V_cr = {v_cr_paper_kmh:g} km/h")
    if zeta_lim is not None:
        ax.set_ylim(*zeta_lim)
    if note:
        ax.text(0.02, 0.03, note, transform=ax.transAxes, fontsize=8, va="bottom",
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
    ax.set_xlabel("forward speed V [km/h]")
    ax.set_ylabel("damping ratio ζ [-]")
    ax.set_title(f"Linear system (θ_fp = 0), C_Sh = {c_sh:g} N m s/rad: effective damping")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    if two:
        ax2 = axs[1]
        for i, (lab, f) in enumerate(mode_frequency.items()):  # type: ignore[union-attr]
            ax2.plot(V, np.asarray(f, dtype=float), lw=1.6, color=f"C{i}", label=lab)
        ax2.set_xlabel("forward speed V [km/h]")
        ax2.set_ylabel("damped frequency [Hz]")
        ax2.set_title("Eigenmode frequencies")
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=8)
    return save(fig, path)


def plot_free_play_damping(
    speeds_kmh: ArrayLike,
    zeta_eff: ArrayLike,
    frequency_hz: ArrayLike,
    classification: ArrayLike,
    path: str | Path | None = None,
    *,
    theta_fp: float = 5e-4,
    c_sh: float = 50.0,
    f_steering_free_hz: float | None = None,
    ref_speeds_kmh: ArrayLike | None = None,
    ref_frequency: Mapping[str, ArrayLike] | None = None,
    zone_kmh: tuple[float, float] | None = None,
    zeta_lim: tuple[float, float] | None = None,
) -> Figure:
    """Effective damping and response frequency of the free-play system (paper Fig. 6).

    Parameters
    ----------
    speeds_kmh : array_like, shape (n,)
        Forward speeds [km/h].
    zeta_eff : array_like, shape (n,)
        Effective damping -sigma / (2 pi f) from the envelope growth rate sigma [-].
    frequency_hz : array_like, shape (n,)
        Dominant response frequency over the last second [Hz].
    classification : array_like of str, shape (n,)
        Response class of each run (marker colour).
    path : str or Path, optional
    theta_fp, c_sh : float
        Free play [rad] and damper [N m s/rad] for the title.
    f_steering_free_hz : float, optional
        Steering-free torsional frequency sqrt(K_Delta L^2 / I) / 2 pi [Hz].
    ref_speeds_kmh : array_like, optional
        Speeds of the reference frequency curves [km/h].
    ref_frequency : mapping label -> array_like, optional
        Reference frequency curves, e.g. linear eigenmodes [Hz].
    zone_kmh : (float, float), optional
        Limit-cycle zone to shade [km/h].
    zeta_lim : (float, float), optional
        y limits of the damping panel [-].
    """
    V = np.asarray(speeds_kmh, dtype=float)
    z = np.asarray(zeta_eff, dtype=float)
    f = np.asarray(frequency_hz, dtype=float)
    cls = np.asarray(classification).astype(str)
    fig = Figure(figsize=(12, 5.2), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    for ax in (ax1, ax2):
        if zone_kmh is not None:
            ax.axvspan(*zone_kmh, color=CLASS_STYLE["lco"][0], alpha=0.08, lw=0)
    ax1.plot(V, z, "-", color="0.6", lw=0.8)
    ax2.plot(V, f, "-", color="0.6", lw=0.8)
    for name in ("decay", "lco", "unsettled", "diverge"):
        sel = cls == name
        if sel.any():
            col, lab = CLASS_STYLE[name]
            ax1.plot(V[sel], z[sel], "o", ms=4, color=col, label=lab)
            ax2.plot(V[sel], f[sel], "o", ms=4, color=col, label=lab)
    ax1.axhline(0.0, color="0.3", lw=0.8)
    if zone_kmh is not None:
        ax1.plot([], [], color=CLASS_STYLE["lco"][0], alpha=0.3, lw=8,
                 label=f"LCO zone {zone_kmh[0]:g}–{zone_kmh[1]:g} km/h")
    if zeta_lim is not None:
        ax1.set_ylim(*zeta_lim)
    ax1.set_xlabel("forward speed V [km/h]")
    ax1.set_ylabel("effective damping ζ_eff = −σ/(2πf) [-]")
    ax1.set_title(f"Free play θ_fp = {theta_fp:g} rad, C_Sh = {c_sh:g} N m s/rad: effective damping")
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8)
    if ref_speeds_kmh is not None and ref_frequency is not None:
        for i, (lab, fr) in enumerate(ref_frequency.items()):
            ax2.plot(np.asarray(ref_speeds_kmh, dtype=float), np.asarray(fr, dtype=float),
                     ls=("--", ":", "-.")[i % 3], color="k", lw=1.0, label=lab)
    if f_steering_free_hz is not None:
        ax2.axhline(f_steering_free_hz, color="C3", ls=":", lw=1.2,
                    label=f"√(K_Δ L²/I)/2π = {f_steering_free_hz:.2f} Hz")
    ax2.set_xlabel("forward speed V [km/h]")
    ax2.set_ylabel("response frequency [Hz]")
    ax2.set_title("Dominant frequency of θ over the last 1 s")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right")
    return save(fig, path)


def plot_steady_amplitudes(
    speeds_kmh: ArrayLike,
    y_m: ArrayLike,
    theta_rad: ArrayLike,
    delta_m: ArrayLike,
    hub_g: ArrayLike,
    path: str | Path | None = None,
    *,
    theta_fp: float = 5e-4,
    c_sh: float = 50.0,
    vlines: Mapping[str, float] | None = None,
    floor_ratio: float = 1e-3,
) -> Figure:
    """Steady-state amplitudes of y, theta, Delta and the peak hub acceleration against
    speed (paper Fig. 5), log scales.

    Parameters
    ----------
    speeds_kmh : array_like, shape (n,)
        Forward speeds [km/h].
    y_m, theta_rad, delta_m : array_like, shape (n,)
        Amplitudes over the last second [m], [rad], [m] (non-finite: diverged, not drawn).
    hub_g : array_like, shape (n,)
        Peak hub lateral acceleration [g].
    path : str or Path, optional
    theta_fp, c_sh : float
        Free play [rad] (drawn on the theta panel) and damper [N m s/rad].
    vlines : mapping label -> float, optional
        Reference speeds [km/h].
    floor_ratio : float
        The lower axis limit is ``floor_ratio`` times the smallest limit-cycle value;
        decayed runs fall below it.
    """
    V = np.asarray(speeds_kmh, dtype=float)
    fig = Figure(figsize=(12, 8), layout="constrained")
    axs = fig.subplots(2, 2).ravel()
    for ax, data, scale, lab, ttl in (
        (axs[0], y_m, 1e3, "y amplitude [mm]", "Strut lateral displacement"),
        (axs[1], theta_rad, 1e3, "θ amplitude [mrad]", "Wheel swivel angle"),
        (axs[2], delta_m, 1e3, "Δ amplitude [mm]", "Tire lateral deflection"),
        (axs[3], hub_g, 1.0, "peak hub acceleration [g]", "Hub lateral acceleration"),
    ):
        d = _finite_pos(np.asarray(data, dtype=float) * scale)
        ax.plot(V, d, "-o", ms=2.5, lw=1.2, color="#1f4e79", label="model (last 1 s)")
        fin = d[np.isfinite(d)]
        ax.set_yscale("log")
        if fin.size:
            big = fin[fin > 1e-6 * fin.max()]
            lo = float(big.min()) * floor_ratio if big.size else float(fin.min())
            ax.set_ylim(lo, float(fin.max()) * 3)
        if ax is axs[1] and theta_fp > 0:
            ax.axhline(theta_fp * 1e3, color="#ff7f00", ls="--", lw=1.0, label=f"θ_fp = {theta_fp:g} rad")
        for j, (vl, v) in enumerate((vlines or {}).items()):
            ax.axvline(v, color="k", ls=("--", ":", "-.")[j % 3], lw=0.9, label=vl)
        ax.set_xlabel("forward speed V [km/h]")
        ax.set_ylabel(lab)
        ax.set_title(ttl)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Steady-state amplitudes, θ_fp = {theta_fp:g} rad, C_Sh = {c_sh:g} N m s/rad "
                 "(decayed runs below the axes, diverged runs not drawn)")
    return save(fig, path)
