"""Shared pieces of the physics figures: response-class colours, decimation, envelope bands."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..physics import G0
from ..plotstyle import PALETTE

__all__ = ["CLASS_STYLE", "G0", "MAP_CATEGORIES", "band", "decimate", "finite_positive"]

#: Colour and label of every response class (and of the two kinds of limit cycle).
CLASS_STYLE: dict[str, tuple[str, str]] = {
    "decay": (PALETTE["decay"], "decay"),
    "lco_small": (PALETTE["lco"], "small LCO (θ ≲ 1.5 θ_fp)"),
    "lco": (PALETTE["lco"], "limit cycle (LCO)"),
    "lco_large": (PALETTE["large_lco"], "large LCO"),
    "unsettled": (PALETTE["unsettled"], "unsettled (slow transient)"),
    "diverge": (PALETTE["diverge"], "diverge / left state bounds"),
}

#: Category order of the classification maps.
MAP_CATEGORIES: tuple[str, ...] = ("decay", "lco_small", "lco_large", "unsettled", "diverge")


def decimate(n: int, max_points: int) -> slice:
    """Plain stride keeping at most ``max_points`` of ``n`` samples."""
    return slice(None, None, max(1, int(math.ceil(n / max_points))))


def band(ax: Any, t: NDArray[np.float64], x: NDArray[np.float64], max_points: int, *,
         color: str = PALETTE["signal"], lw: float = 0.6) -> None:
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


def finite_positive(a: ArrayLike) -> NDArray[np.float64]:
    """Copy of ``a`` with non-finite and non-positive values set to nan (for log axes)."""
    x = np.array(a, dtype=float)
    x[~np.isfinite(x) | (x <= 0)] = np.nan
    return x

