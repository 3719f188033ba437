"""Limit cycles (LCOs) of the free-play model, from the exact solution of the piecewise-linear ODE.

Modules:

* :mod:`.shooting` - exact flow per free-play region, Newton shooting for a periodic orbit,
  Floquet multipliers (``solve_orbit``, ``Orbit``);
* :mod:`.continuation` - pseudo-arclength continuation in V, folds, pitchforks
  (``lco_diagram``, ``Diagram``, ``Branch``);
* :mod:`.folds` - the fold curves and the coexistence zone over (V, C_Sh) (``fold_curves``);
* :mod:`.describing_function` - the single-harmonic estimate of the branches (``df_branch``).

Everything here imports only numpy, scipy and the rest of :mod:`shimmy_env.physics`; the
brute-force checks of these results against the Newmark simulator live in
:mod:`shimmy_env.validation.brute`.  Every name below is also exported by
:mod:`shimmy_env.physics`.
"""

from __future__ import annotations

from .continuation import Branch, BranchPoint, Diagram, lco_diagram, orbit_on_branch
from .describing_function import DFBranch, df_branch
from .folds import FoldCurves, fold_curves
from .shooting import Orbit, OrbitSolveError, solve_orbit

__all__ = ["Branch", "BranchPoint", "Diagram", "lco_diagram", "orbit_on_branch", "DFBranch", "df_branch",
           "FoldCurves", "fold_curves", "Orbit", "OrbitSolveError", "solve_orbit"]
