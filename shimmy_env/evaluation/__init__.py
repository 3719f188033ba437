"""Evaluation of shimmy-damper controllers against passive damping (``shimmy-env evaluate``).

The question: how much damping does it take to keep the gear free of shimmy, and does a
controlled (semi-active) damper do it with less?  :func:`evaluate` runs any set of
controllers (:mod:`shimmy_env.control` laws and saved SB3 models, all through
``predict(obs, state, episode_start, deterministic)``) over a grid of forward speeds x free
plays x initial conditions, each episode at fixed conditions (reset options, no
randomisation) and longer than training (default 5 s), and compares them with a sweep of
passive dampers on the same grid.

Rollout
-------
Every controller runs with all its grid episodes - and those of other controllers - in ONE
native vector env (``gym.make_vec("NLGShimmy-v0", vectorization_mode="vector_entry_point")``,
per-env reset options), for exactly ``t_end / control_period`` steps with the time limit set
to that length, so no autoreset interferes (an episode that terminates early is cut at its
failure step); the representative time histories go through the same rollout.  A policy with
``supports_batch = False`` is called once per env with a batch of one
(:class:`~shimmy_env.evaluation.rollout.RowByRow`).

Metrics per episode (tidy CSV, one row per controller x grid point)
--------------------------------------------------------------------
=========================  ===============================================================
column                     meaning
=========================  ===============================================================
``suppressed``             max abs(theta) over the last ``steady_window_s`` (1 s) <=
                           ``suppression_ratio`` (0.25) theta_fp, and no failure: the wheel
                           stays inside the free-play gap
``theta_amp_rad``          steady swivel amplitude: max abs(theta) over the last 1 s [rad]
``theta_amp_over_fp``      the same / theta_fp [-]
``hub_accel_peak_g``       peak hub lateral acceleration over the last 1 s [g] (paper Fig. 9)
``hub_accel_max_g``        peak over the whole episode, start-up transient included [g]
``mean_c_sh``              mean applied C_Sh over the episode [N m s/rad]
``effort``                 mean_c_sh / c_max [-] (damping effort)
``steady_c_sh``            mean applied C_Sh over the last 1 s [N m s/rad]
``energy_J``               dissipated damper energy, integral of C_Sh theta'^2 dt [J]
``time_to_suppress_s``     time after which max abs(theta) stays <= 0.25 theta_fp to the end
                           [s] (nan if not suppressed)
``terminated``             the episode ended in physical failure (left the state bounds)
``failure_time_s``         time of that failure [s] (nan if none)
``category``               ``suppressed`` / ``small_lco`` (theta amp <= 1.5 theta_fp) /
                           ``large_lco`` / ``diverged`` (terminated): the stability map
``physics_class``          decay / lco / diverge / unsettled, from the envelope of max
                           abs(theta) per 0.05 s (:func:`shimmy_env.physics.classify_envelope`)
=========================  ===============================================================

Summary per controller
----------------------
Suppression rate, mean effort, worst-case steady hub acceleration, failure rate, mean
energy, and the comparison with passive damping:

* ``least_passive_c_sh``: the smallest C of the passive sweep (default c_min ... c_max in
  21 steps) whose suppression set contains the controller's suppression set (every
  episode the controller suppresses, that passive damper suppresses too);
* ``effort_vs_least_passive`` = mean_effort / (least_passive_c_sh / c_max), the
  controller's effort relative to that damper (< 1: less damping for the same result;
  None when least_passive_c_sh is 0 or does not exist);
* ``effort_vs_pointwise_least_passive``: over the episodes the controller suppresses,
  its mean effort / the mean of (least passive C that suppresses *that* episode) / c_max,
  i.e. against a passive damper retuned for every speed, free play and IC (an oracle).

Outputs in ``out_dir``: ``episodes.csv`` (appended per chunk of controllers; a re-run with
the same grid skips the controllers already there), ``summary.json``, ``report.md`` and the
figures of :mod:`shimmy_env.evaluation.plots`.

Modules: :mod:`~shimmy_env.evaluation.grid`, :mod:`~shimmy_env.evaluation.rollout`,
:mod:`~shimmy_env.evaluation.metrics`, :mod:`~shimmy_env.evaluation.summary`,
:mod:`~shimmy_env.evaluation.results`, :mod:`~shimmy_env.evaluation.store`,
:mod:`~shimmy_env.evaluation.report`, :mod:`~shimmy_env.evaluation.plots` and
:mod:`~shimmy_env.evaluation.api` (:func:`evaluate`).  The command line is
:mod:`shimmy_env.cli.evaluate`; this package does not import the CLI.
"""

from __future__ import annotations

from .api import DEFAULT_CONTROLLERS, POLICY_ENV_KEYS, evaluate, split_controller_specs
from .grid import (
    DEFAULT_FREE_PLAYS_RAD,
    DEFAULT_IC_SCALES,
    DEFAULT_SPEEDS_KMH,
    GRID_NAMES,
    HELDOUT_FREE_PLAYS_RAD,
    HELDOUT_IC_SCALES,
    HELDOUT_SPEEDS_KMH,
    EvalGrid,
    named_grid,
)
from .metrics import GROWING_RATE_PER_S, least_passive
from .report import least_passive_table, markdown_report, summary_table, write_outputs
from .results import (
    CATEGORIES,
    EPISODE_COLUMNS,
    ControllerSummary,
    EpisodeTable,
    EvaluationResult,
    PassiveSweep,
    Trace,
)
from .store import read_episodes_csv
from .summary import summarize

__all__ = [
    "DEFAULT_SPEEDS_KMH",
    "DEFAULT_FREE_PLAYS_RAD",
    "DEFAULT_IC_SCALES",
    "DEFAULT_CONTROLLERS",
    "CATEGORIES",
    "EPISODE_COLUMNS",
    "GROWING_RATE_PER_S",
    "POLICY_ENV_KEYS",
    "EvalGrid",
    "GRID_NAMES",
    "HELDOUT_FREE_PLAYS_RAD",
    "HELDOUT_IC_SCALES",
    "HELDOUT_SPEEDS_KMH",
    "named_grid",
    "EpisodeTable",
    "ControllerSummary",
    "PassiveSweep",
    "Trace",
    "EvaluationResult",
    "evaluate",
    "summarize",
    "least_passive",
    "split_controller_specs",
    "markdown_report",
    "summary_table",
    "least_passive_table",
    "read_episodes_csv",
    "write_outputs",
]
