"""Classification and stability maps over speed x free play (response categories)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from numpy.typing import ArrayLike, NDArray

from ..plotstyle import edges, save
from .base import CLASS_STYLE, MAP_CATEGORIES

if TYPE_CHECKING:  # pragma: no cover
    from ..physics import SweepResult

__all__ = ["map_categories", "plot_classification_map", "plot_stability_map"]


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
    _category_image(ax, edges(sweep.speeds_kmh), np.arange(len(rows) + 1) - 0.5, img)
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
    _category_image(ax, edges(V), edges(fp, log=True), codes.T)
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
