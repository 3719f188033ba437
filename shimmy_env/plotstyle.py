"""Plotting style shared by every figure module (:mod:`shimmy_env.plotting`,
:mod:`shimmy_env.evaluation.plots`): one palette, cell edges of map images, saving.

Imports only numpy at module level (matplotlib is imported by the figure modules, and by
:func:`series_colors` when called).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["PALETTE", "edges", "save", "series_colors"]

#: The package palette (ColorBrewer Set1 for the response classes, blues for signals).
PALETTE: dict[str, str] = {
    "decay": "#4daf4a",      # green: decays / suppressed
    "lco": "#377eb8",        # blue: (small) limit cycle
    "large_lco": "#ff7f00",  # orange: large limit cycle
    "unsettled": "#bdbdbd",  # grey: slow transient
    "diverge": "#e41a1c",    # red: diverged / left the state bounds
    "signal": "#1f4e79",     # dark blue: a time history
    "phase_all": "#9ecae1",  # light blue: whole-run phase portrait
    "phase_tail": "#08306b",  # navy: end of the phase portrait
    "free_play_band": "#ff7f00",  # orange: the free-play gap +-theta_fp
}


def save(fig: Any, path: str | Path | None, *, dpi: int = 130, **savefig_kw: Any) -> Any:
    """Write ``fig`` to ``path`` (parent directories created) and return it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path or None
        Output file; ``None`` writes nothing.
    dpi : int
        Resolution [dots per inch].
    **savefig_kw
        Further keywords of ``Figure.savefig`` (e.g. ``bbox_inches="tight"``).
    """
    if path is not None:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(p, dpi=dpi, **savefig_kw)
    return fig


def edges(c: Any, log: bool = False, *, half_width: float = 0.5, ratio: float = 1.25) -> NDArray[np.float64]:
    """Cell edges around increasing cell centres ``c`` (for ``pcolormesh(..., shading="flat")``).

    Parameters
    ----------
    c : array_like (n,)
        Cell centres, increasing (> 0 if ``log``).
    log : bool
        Edges at the geometric (log-axis) midpoints.
    half_width : float
        Half width of a single cell on a linear axis [unit of ``c``].
    ratio : float
        A single cell on a log axis spans ``c / ratio ... c * ratio`` [-].

    Returns
    -------
    ndarray (n + 1,)
    """
    c = np.asarray(c, dtype=float)
    if c.size == 1:
        return np.array([c[0] / ratio, c[0] * ratio]) if log else np.array([c[0] - half_width, c[0] + half_width])
    x = np.log(c) if log else c
    mid = 0.5 * (x[1:] + x[:-1])
    e = np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])
    return np.exp(e) if log else e


def series_colors(n: int) -> list[Any]:
    """``n`` distinct colours for series (controllers): tab10, or tab20 beyond 10."""
    from matplotlib import colormaps

    cmap = colormaps["tab10"] if n <= 10 else colormaps["tab20"]
    return [cmap(i % cmap.N) for i in range(n)]
