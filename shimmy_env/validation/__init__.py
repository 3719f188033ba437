"""Reproduction of the paper's results as data: checks, a markdown report and figures.

:func:`run_validation` computes everything the paper reports that the model can be held
to (docs/physics.md, section "Reading of the paper: results to reproduce", and
docs/physics.md, section "Properties of the model"), with batched sweeps so that the whole run,
figures included, takes a few seconds:

* linear stability from eigenvalues: critical speeds steering-locked and steering-free
  for C_Sh = 50, 100, 150, 200 N m s/rad, the literal-normalisation switch, the
  frequencies (paper Fig. 3);
* time-domain responses of the linear system (paper Fig. 2) and of the free-play system
  with the paper's initial condition, 20 s per run, metrics over the last 1 s: the
  decay / limit-cycle zones, amplitudes and peak hub accelerations (paper Figs. 4-9),
  and three properties any correct implementation shows (docs/physics.md, section "Properties of the model":
  bounded below the linear critical speed, homogeneous in theta_fp, two coexisting cycles);
* the limit-cycle continuation's two folds at C_Sh = 50 against brute-force simulation
  (:func:`fold_checks`, :mod:`~shimmy_env.validation.brute`, which also maps the steady
  amplitudes over speed and initial condition: :func:`steady_amplitudes`).

Each :class:`Check` carries the paper's statement, the value of the independent
reference implementation (docs/physics.md, introduction), our value, the tolerance and
the verdict.  :func:`markdown_report` and :meth:`ValidationReport.to_dict` write them.

Units: speeds in km/h unless a name says ``mps``; angles in rad; accelerations in g.

Modules: :mod:`~shimmy_env.validation.checks` (:func:`run_validation`),
:mod:`~shimmy_env.validation.report` (types and writers) and
:mod:`~shimmy_env.validation.brute` (the simulator's cross-checks of :mod:`shimmy_env.physics.lco`).
"""

from __future__ import annotations

from .brute import LARGE_IC, SMALL_IC, attractor_threshold, fold_checks, steady_amplitudes
from .checks import FIG7_FREE_PLAYS, FIG9_C_SH, MAP_FREE_PLAYS, PAPER_SPEEDS_KMH, run_validation
from .report import Check, ValidationReport, markdown_report, markdown_table, write_report

__all__ = [
    "Check",
    "ValidationReport",
    "run_validation",
    "markdown_report",
    "markdown_table",
    "write_report",
    "FIG7_FREE_PLAYS",
    "FIG9_C_SH",
    "MAP_FREE_PLAYS",
    "PAPER_SPEEDS_KMH",
    "fold_checks",
    "steady_amplitudes",
    "attractor_threshold",
    "SMALL_IC",
    "LARGE_IC",
]
