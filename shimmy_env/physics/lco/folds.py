"""Two-parameter picture: folds and the coexistence zone of the limit cycles over (V, C_Sh).

For every damper value the branches are continued in V (:func:`.continuation.lco_diagram`,
symmetric orbits); the fold pair of the S (the small branch's upper fold, the large branch's
lower fold) bounds the zone where a large LCO coexists with a smaller attractor.  Results are
homogeneous in theta_fp, so the map serves every free play.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..params import NLGParams
from .continuation import Diagram, lco_diagram

__all__ = ["FoldCurves", "fold_curves"]


@dataclass(frozen=True)
class FoldCurves:
    """Fold speeds and the coexistence zone over a list of dampers (two-parameter picture).

    Attributes
    ----------
    c_sh : ndarray (n,)
        Damper values [N m s/rad].
    lower_fold_kmh : ndarray (n,)
        :attr:`Diagram.large_fold_kmh` (the large branch turns back) [km/h]; nan if none.
    upper_fold_kmh : ndarray (n,)
        :attr:`Diagram.small_fold_kmh` (the small branch ends) [km/h]; nan if none (the
        small branch then reaches the linear critical speed).
    coexistence_kmh : ndarray (n, 2)
        :attr:`Diagram.coexistence_kmh` [km/h]; nan if none.
    steering_free_kmh, linear_kmh : ndarray (n,)
        Critical speeds [km/h].
    diagrams : tuple of Diagram
    """

    c_sh: NDArray[np.float64]
    lower_fold_kmh: NDArray[np.float64]
    upper_fold_kmh: NDArray[np.float64]
    coexistence_kmh: NDArray[np.float64]
    steering_free_kmh: NDArray[np.float64]
    linear_kmh: NDArray[np.float64]
    diagrams: tuple[Diagram, ...]


def fold_curves(params: NLGParams, c_sh: NDArray[np.float64] | list[float], *, amp_cap: float = 1e3) -> FoldCurves:
    """Branches and folds at every damper of ``c_sh`` [N m s/rad] (symmetric orbits)."""
    cs = np.asarray(c_sh, dtype=float)
    ds = tuple(lco_diagram(params, float(c), amp_cap=amp_cap, asymmetric=False) for c in cs)
    nan = math.nan
    lo = np.array([d.large_fold_kmh for d in ds])
    up = np.array([d.small_fold_kmh for d in ds])
    zone = np.array([d.coexistence_kmh if d.coexistence_kmh else (nan, nan) for d in ds]).reshape(len(ds), 2)
    return FoldCurves(cs, lo, up, zone, np.array([d.start_kmh for d in ds]), np.array([d.end_kmh for d in ds]), ds)
