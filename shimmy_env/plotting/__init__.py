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

Modules: :mod:`~shimmy_env.plotting.time_histories`, :mod:`~shimmy_env.plotting.sweeps`,
:mod:`~shimmy_env.plotting.maps`, :mod:`~shimmy_env.plotting.damping`,
:mod:`~shimmy_env.plotting.lco` (limit-cycle branches, coexistence map; shared pieces in
:mod:`~shimmy_env.plotting.base`, the palette in :mod:`shimmy_env.plotstyle`).
"""

from __future__ import annotations

from ..plotstyle import save
from .base import CLASS_STYLE, MAP_CATEGORIES
from .damping import plot_free_play_damping, plot_linear_damping, plot_steady_amplitudes
from .lco import plot_coexistence_map, plot_lco_branches
from .maps import map_categories, plot_classification_map, plot_stability_map
from .sweeps import plot_metric_vs_speed, plot_sweep_hub_accel
from .time_histories import plot_time_history, plot_time_responses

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
    "plot_lco_branches",
    "plot_coexistence_map",
]
