"""Evaluation of shimmy-damper controllers against passive damping (``shimmy-env evaluate``).

The question: how much damping does it take to keep the gear free of shimmy, and does a
controlled (semi-active) damper do it with less?  :func:`evaluate` runs any set of
controllers (:mod:`shimmy_env.controllers` laws and saved SB3 models, all through
``predict(obs, state, episode_start, deterministic)``) over a grid of forward speeds x free
plays x initial conditions, each episode at fixed conditions (reset options, no
randomisation) and longer than training (default 5 s), and compares them with a sweep of
passive dampers on the same grid.

Batched evaluation
------------------
Every controller whose ``predict`` works on batches (all laws here and SB3 models) runs
with all its grid episodes - and those of other controllers - in ONE native vector env
(``gym.make_vec("NLGShimmy-v0", vectorization_mode="vector_entry_point")``, per-env reset
options), for exactly ``t_end / control_period`` steps with the time limit set to that
length, so no autoreset interferes (an episode that terminates early is cut at its
failure step).  A policy with ``supports_batch = False`` runs episode by episode in a
single env through the same code.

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
figures of :mod:`shimmy_env.eval_plots`.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .controllers import Controller, ControllerConfig, PassiveController, PolicyLike, make_controller
from .physics.analysis import classify_envelope
from .physics.params import NLGParams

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
    "add_cli",
    "run_cli",
    "main",
]

ENV_ID = "NLGShimmy-v0"
#: Default grid speeds [km/h]: 10, 20, ..., 300.
DEFAULT_SPEEDS_KMH: tuple[float, ...] = tuple(float(v) for v in range(10, 301, 10))
#: Default grid free plays [rad].
DEFAULT_FREE_PLAYS_RAD: tuple[float, ...] = (5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
#: Candidate initial conditions: the paper IC (y' = 0.02 L omega_s, theta' = -0.02 omega_s)
#: times these signed scales (small, paper, large; both signs: both coexisting limit cycles).
DEFAULT_IC_SCALES: tuple[float, ...] = (0.1, -0.1, 1.0, -1.0, 5.0, -5.0)
#: Controllers evaluated by default (the paper's passive set and the three baselines).
DEFAULT_CONTROLLERS: tuple[str, ...] = ("passive:50", "passive:100", "passive:150", "passive:200",
                                        "scheduled", "onoff", "clipped")
#: Stability-map categories, in plotting order.
CATEGORIES: tuple[str, ...] = ("suppressed", "small_lco", "large_lco", "diverged")

#: Columns of the episode table / CSV, with their types.
EPISODE_COLUMNS: dict[str, type] = {
    "grid_id": str,
    "controller": str,
    "spec": str,
    "episode": int,
    "speed_kmh": float,
    "free_play_rad": float,
    "ic_scale": float,
    "seed": int,
    "suppressed": bool,
    "category": str,
    "physics_class": str,
    "growth_rate_per_s": float,
    "theta_amp_rad": float,
    "theta_amp_over_fp": float,
    "hub_accel_peak_g": float,
    "hub_accel_max_g": float,
    "mean_c_sh": float,
    "effort": float,
    "steady_c_sh": float,
    "energy_J": float,
    "time_to_suppress_s": float,
    "terminated": bool,
    "failure_time_s": float,
    "steps": int,
}

_ENVELOPE_BLOCK_S = 0.05  # block of the envelope used for the physics classification [s]
#: Envelope growth rate above which a suppressed episode is flagged as still growing [1/s].
GROWING_RATE_PER_S = 0.1


# ---------------------------------------------------------------------------- grid
def _floats(name: str, values: Any, *, positive: bool = False, nonneg: bool = False) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in np.atleast_1d(np.asarray(values, dtype=float)))
    except (TypeError, ValueError):
        raise ValueError(f"EvalGrid.{name} = {values!r} must be numbers") from None
    if not out:
        raise ValueError(f"EvalGrid.{name} is empty")
    for v in out:
        if not math.isfinite(v) or (positive and v <= 0) or (nonneg and v < 0):
            cond = "> 0" if positive else (">= 0" if nonneg else "finite")
            raise ValueError(f"EvalGrid.{name} has {v!r}: every value must be finite and {cond}")
    return out


@dataclass(frozen=True)
class EvalGrid:
    """The evaluation grid: speeds x free plays x initial conditions, and how to score them.

    Parameters
    ----------
    speeds_kmh : sequence of float
        Forward speeds [km/h] (default 10, 20, ..., 300).
    free_plays_rad : sequence of float
        Torsional free plays theta_fp [rad], > 0 (default 5e-4, 1e-3, 2e-3, 5e-3, 1e-2).
    ic_scales : sequence of float
        Candidate initial conditions as signed multiples of the paper IC
        (default +-0.1, +-1, +-5).
    n_initial_conditions : int, optional
        Use this many of ``ic_scales``, picked deterministically from ``seed`` (default all).
    t_end_s : float
        Episode length [s] (default 5; rounded to whole control periods).
    seed : int
        Seed: picks the ICs and seeds env i of the grid with ``seed + i`` (only used by
        env randomness such as sensor noise or runway disturbances, off by default).
    steady_window_s : float
        Final window of the steady metrics [s] (default 1).
    suppression_ratio : float
        Suppressed if max abs(theta) over the window <= this x theta_fp (default 0.25).
    large_lco_ratio : float
        Steady theta / theta_fp above which a cycle counts as the large LCO (default 1.5).
    passive_sweep : sequence of float, optional
        Passive C_Sh values of the reference sweep [N m s/rad]; default 21 values from
        c_min to c_max.
    env_kwargs : mapping
        Constructor arguments of ``NLGShimmy-v0`` (e.g. ``control_period_s``,
        ``observation_mode``); default the registered defaults.
    """

    speeds_kmh: tuple[float, ...] = DEFAULT_SPEEDS_KMH
    free_plays_rad: tuple[float, ...] = DEFAULT_FREE_PLAYS_RAD
    ic_scales: tuple[float, ...] = DEFAULT_IC_SCALES
    n_initial_conditions: int | None = None
    t_end_s: float = 5.0
    seed: int = 0
    steady_window_s: float = 1.0
    suppression_ratio: float = 0.25
    large_lco_ratio: float = 1.5
    passive_sweep: tuple[float, ...] | None = None
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "speeds_kmh", _floats("speeds_kmh", self.speeds_kmh, nonneg=True))
        object.__setattr__(self, "free_plays_rad", _floats("free_plays_rad", self.free_plays_rad, positive=True))
        object.__setattr__(self, "ic_scales", _floats("ic_scales", self.ic_scales))
        if self.passive_sweep is not None:
            object.__setattr__(self, "passive_sweep",
                               tuple(sorted(set(_floats("passive_sweep", self.passive_sweep, nonneg=True)))))
        n = self.n_initial_conditions
        if n is not None and (isinstance(n, bool) or not isinstance(n, (int, np.integer))
                              or not 1 <= n <= len(self.ic_scales)):
            raise ValueError(f"EvalGrid.n_initial_conditions = {n!r} must be an integer in "
                             f"[1, {len(self.ic_scales)}] (the number of candidate ICs)")
        for name in ("t_end_s", "steady_window_s", "suppression_ratio", "large_lco_ratio"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not (math.isfinite(float(v)) and float(v) > 0):
                raise ValueError(f"EvalGrid.{name} = {v!r} must be a finite number > 0")
            object.__setattr__(self, name, float(v))
        if self.steady_window_s > self.t_end_s:
            raise ValueError(f"EvalGrid.steady_window_s = {self.steady_window_s} s exceeds t_end_s = "
                             f"{self.t_end_s} s")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ValueError(f"EvalGrid.seed = {self.seed!r} must be an integer")
        object.__setattr__(self, "seed", int(self.seed))
        if not isinstance(self.env_kwargs, Mapping):
            raise ValueError(f"EvalGrid.env_kwargs = {self.env_kwargs!r} must be a mapping")
        for k in ("max_episode_steps", "num_envs"):
            if k in self.env_kwargs:
                raise ValueError(f"EvalGrid.env_kwargs must not set {k!r} (the evaluation sets it)")
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))

    # ------------------------------------------------------------------ derived
    @property
    def selected_ic_scales(self) -> tuple[float, ...]:
        """The ICs used: all candidates, or ``n_initial_conditions`` of them chosen by ``seed``
        (kept in candidate order)."""
        n = self.n_initial_conditions
        if n is None or n == len(self.ic_scales):
            return self.ic_scales
        idx = np.sort(np.random.default_rng(self.seed).choice(len(self.ic_scales), size=n, replace=False))
        return tuple(self.ic_scales[i] for i in idx)

    def points(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(speed_kmh, free_play_rad, ic_scale) of every grid point, speed-major order."""
        V, F, S = np.meshgrid(np.array(self.speeds_kmh), np.array(self.free_plays_rad),
                              np.array(self.selected_ic_scales), indexing="ij")
        return V.ravel(), F.ravel(), S.ravel()

    @property
    def shape(self) -> tuple[int, int, int]:
        """(n_speeds, n_free_plays, n_ics)."""
        return len(self.speeds_kmh), len(self.free_plays_rad), len(self.selected_ic_scales)

    @property
    def n_points(self) -> int:
        """Episodes per controller."""
        a, b, c = self.shape
        return a * b * c

    def sweep_values(self, c_min: float, c_max: float) -> tuple[float, ...]:
        """Passive sweep C_Sh values [N m s/rad] (``passive_sweep`` or 21 from c_min to c_max)."""
        if self.passive_sweep is not None:
            bad = [c for c in self.passive_sweep if not c_min <= c <= c_max]
            if bad:
                raise ValueError(f"passive sweep values {bad} are outside the damper range [{c_min:g}, {c_max:g}]")
            return self.passive_sweep
        return tuple(float(f"{c:.10g}") for c in np.linspace(c_min, c_max, 21))

    def identity(self) -> dict[str, Any]:
        """Everything that determines one controller's episodes (the resume key)."""
        return {
            "speeds_kmh": list(self.speeds_kmh),
            "free_plays_rad": list(self.free_plays_rad),
            "ic_scales": list(self.selected_ic_scales),
            "t_end_s": self.t_end_s,
            "seed": self.seed,
            "steady_window_s": self.steady_window_s,
            "suppression_ratio": self.suppression_ratio,
            "large_lco_ratio": self.large_lco_ratio,
            "env_kwargs": {k: repr(v) for k, v in sorted(self.env_kwargs.items())},
        }

    @property
    def grid_id(self) -> str:
        """Short hash of :meth:`identity`."""
        text = json.dumps(self.identity(), sort_keys=True)
        return hashlib.sha1(text.encode()).hexdigest()[:12]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description."""
        d = self.identity()
        d["n_initial_conditions"] = self.n_initial_conditions
        d["candidate_ic_scales"] = list(self.ic_scales)
        d["passive_sweep"] = None if self.passive_sweep is None else list(self.passive_sweep)
        d["grid_id"] = self.grid_id
        return d


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True)
class EpisodeTable:
    """Tidy per-episode metrics: ``columns[name]`` is an array, one entry per row
    (see :data:`EPISODE_COLUMNS` and the module docstring)."""

    columns: Mapping[str, NDArray[Any]]

    def __len__(self) -> int:
        return int(len(next(iter(self.columns.values())))) if self.columns else 0

    def __getitem__(self, name: str) -> NDArray[Any]:
        return self.columns[name]

    @property
    def controllers(self) -> tuple[str, ...]:
        """Controller names in first-appearance order."""
        names = self.columns["controller"]
        _, idx = np.unique(names, return_index=True)
        return tuple(str(names[i]) for i in sorted(idx))

    def select(self, controller: str) -> EpisodeTable:
        """Rows of one controller, sorted by episode index."""
        m = self.columns["controller"] == controller
        order = np.argsort(self.columns["episode"][m], kind="stable")
        return EpisodeTable({k: v[m][order] for k, v in self.columns.items()})

    def rows(self) -> list[dict[str, Any]]:
        """List of row dicts (Python scalars)."""
        n = len(self)
        return [{k: _py(self.columns[k][i]) for k in self.columns} for i in range(n)]

    @staticmethod
    def concat(tables: Sequence[EpisodeTable]) -> EpisodeTable:
        """Rows of several tables (same columns)."""
        tables = [t for t in tables if len(t)]
        if not tables:
            return EpisodeTable({k: np.zeros(0, dtype=_np_type(t)) for k, t in EPISODE_COLUMNS.items()})
        return EpisodeTable({k: np.concatenate([t.columns[k] for t in tables]) for k in EPISODE_COLUMNS})


def _np_type(t: type) -> Any:
    return {str: object, int: np.int64, float: np.float64, bool: bool}[t]


def _py(x: Any) -> Any:
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    return x


@dataclass(frozen=True)
class ControllerSummary:
    """Summary of one controller over the grid (see the module docstring).

    Attributes
    ----------
    name, spec : str
        Name as given and canonical spec.
    n_episodes : int
    suppression_rate : float
        Fraction of episodes suppressed [-].
    mean_effort : float
        Mean over episodes of mean C_Sh / c_max [-].
    peak_hub_accel_g : float
        Worst steady (last 1 s) hub lateral acceleration over the episodes that did not fail [g].
    peak_hub_accel_transient_g : float
        Worst hub acceleration over whole episodes (start-up included), non-failed [g].
    mean_hub_accel_g : float
        Mean steady hub acceleration over non-failed episodes [g].
    failure_rate : float
        Fraction of episodes that left the state bounds [-].
    mean_energy_J : float
        Mean dissipated damper energy per episode [J].
    mean_time_to_suppress_s : float
        Mean time to suppress over the suppressed episodes [s] (nan if none).
    category_counts : dict
        Episodes per stability-map category.
    least_passive_c_sh : float or None
        Smallest sweep C whose suppression set contains this controller's [N m s/rad].
    least_passive_effort : float or None
        least_passive_c_sh / c_max [-].
    effort_vs_least_passive : float or None
        mean_effort / least_passive_effort [-].
    pointwise_least_passive_effort : float or None
        Mean over this controller's suppressed episodes of (least passive C of that episode) / c_max.
    effort_vs_pointwise_least_passive : float or None
        Mean effort over the same episodes / pointwise_least_passive_effort [-].
    missed_vs_passive_max : int or None
        Episodes passive c_max suppresses but this controller does not (None if c_max is
        not in the sweep).
    suppressed_but_growing : int
        Suppressed episodes whose theta envelope still grows (fitted growth rate over the end
        of the run > :data:`GROWING_RATE_PER_S`) fast enough to leave the suppression band
        within another episode length: small ICs just above a stability edge, which a longer
        episode would not count as suppressed (PHYSICS_NOTES 4.4).
    """

    name: str
    spec: str
    n_episodes: int
    suppression_rate: float
    mean_effort: float
    peak_hub_accel_g: float
    peak_hub_accel_transient_g: float
    mean_hub_accel_g: float
    failure_rate: float
    mean_energy_J: float
    mean_time_to_suppress_s: float
    category_counts: dict[str, int]
    least_passive_c_sh: float | None
    least_passive_effort: float | None
    effort_vs_least_passive: float | None
    pointwise_least_passive_effort: float | None
    effort_vs_pointwise_least_passive: float | None
    missed_vs_passive_max: int | None
    suppressed_but_growing: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (non-finite floats become None)."""
        return _clean(dataclasses.asdict(self))


@dataclass(frozen=True)
class PassiveSweep:
    """The passive reference: suppression sets of constant dampers on the same grid.

    Attributes
    ----------
    c_sh : ndarray (nC,)
        Damper values, increasing [N m s/rad].
    names : tuple of str
        Their controller names (``passive:C``).
    suppressed : ndarray (nC, n_points) of bool
        Suppression of every grid episode.
    suppression_rate, mean_effort : ndarray (nC,)
    least_c_sh : ndarray (n_points,)
        Least sweep C suppressing each episode [N m s/rad] (nan: none does).
    c_max : float
        Upper damper bound [N m s/rad].
    """

    c_sh: NDArray[np.float64]
    names: tuple[str, ...]
    suppressed: NDArray[np.bool_]
    suppression_rate: NDArray[np.float64]
    mean_effort: NDArray[np.float64]
    least_c_sh: NDArray[np.float64]
    c_max: float

    def least_covering(self, suppressed_set: NDArray[np.bool_]) -> float | None:
        """Smallest sweep C whose suppression set contains ``suppressed_set`` (None if none)."""
        return least_passive(self.c_sh, self.suppressed, suppressed_set)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        return _clean({
            "c_sh": self.c_sh.tolist(),
            "suppression_rate": self.suppression_rate.tolist(),
            "mean_effort": self.mean_effort.tolist(),
        })


@dataclass(frozen=True)
class Trace:
    """Time history of one episode (one value per control step).

    Attributes
    ----------
    controller : str
    speed_kmh, free_play_rad, ic_scale : float
        The episode's grid point.
    t : ndarray [s]
        End time of each step.
    theta : ndarray [rad]
        Swivel angle at the end of each step.
    theta_absmax : ndarray [rad]
        Max abs(theta) over each step.
    hub_accel_g : ndarray [g]
        Max abs(hub lateral acceleration) over each step.
    c_sh : ndarray [N m s/rad]
        Applied damper over each step.
    """

    controller: str
    speed_kmh: float
    free_play_rad: float
    ic_scale: float
    t: NDArray[np.float64]
    theta: NDArray[np.float64]
    theta_absmax: NDArray[np.float64]
    hub_accel_g: NDArray[np.float64]
    c_sh: NDArray[np.float64]


@dataclass(frozen=True)
class EvaluationResult:
    """Everything :func:`evaluate` computed (data only; figures in :mod:`shimmy_env.eval_plots`).

    Attributes
    ----------
    grid : EvalGrid
    controllers : tuple of str
        The requested controller names, in order.
    specs : dict
        Name -> canonical spec.
    episodes : EpisodeTable
        Rows of the requested controllers and of the passive sweep.
    summaries : dict
        Name -> ControllerSummary (requested controllers).
    sweep : PassiveSweep
    traces : dict
        Name -> Trace of the representative episode (may be empty).
    c_min, c_max : float
        Damper range [N m s/rad].
    control_period_s : float
    t_end_s : float
        Simulated time per episode (whole control periods) [s].
    elapsed_s : float
        Wall time of the evaluation [s].
    reused : tuple of str
        Controllers whose rows came from an earlier run (resume).
    command : str
        The command that regenerates the result ('' for the Python API unless given).
    params : NLGParams
        The env's base model parameters.
    """

    grid: EvalGrid
    controllers: tuple[str, ...]
    specs: dict[str, str]
    episodes: EpisodeTable
    summaries: dict[str, ControllerSummary]
    sweep: PassiveSweep
    traces: dict[str, Trace]
    c_min: float
    c_max: float
    control_period_s: float
    t_end_s: float
    elapsed_s: float
    reused: tuple[str, ...] = ()
    command: str = ""
    params: NLGParams = field(default_factory=NLGParams)

    def summary_dict(self) -> dict[str, Any]:
        """``{"controllers": {NAME: summary}, "passive_sweep": ..., "grid": ..., ...}`` (JSON-ready)."""
        nV, nF, nS = self.grid.shape
        least = self.sweep.least_c_sh.reshape(nV, nF, nS)
        # least C suppressing every IC at a (V, theta_fp) point: max over ICs, nan if one IC has none
        all_ic = np.where(np.isnan(least).any(axis=2), np.nan, np.max(np.nan_to_num(least, nan=0.0), axis=2))
        cmax_idx = np.flatnonzero(np.isclose(self.sweep.c_sh, self.c_max))
        cmax_sup = (self.sweep.suppressed[cmax_idx[0]].reshape(nV, nF, nS).all(axis=2).tolist()
                    if cmax_idx.size else None)
        return _clean({
            "controllers": {n: self.summaries[n].to_dict() for n in self.controllers},
            "passive_sweep": self.sweep.to_dict(),
            "least_passive_c_sh_all_ics": {
                "speeds_kmh": list(self.grid.speeds_kmh),
                "free_plays_rad": list(self.grid.free_plays_rad),
                "c_sh": all_ic.tolist(),
            },
            "passive_c_max_suppresses_all_ics": cmax_sup,
            "grid": self.grid.to_dict(),
            "c_min": self.c_min,
            "c_max": self.c_max,
            "control_period_s": self.control_period_s,
            "t_end_s": self.t_end_s,
            "n_episodes_per_controller": self.grid.n_points,
            "elapsed_s": self.elapsed_s,
            "command": self.command,
        })


def _clean(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    x = _py(x)
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


# ---------------------------------------------------------------------------- rollout
@dataclass
class _Acc:
    """Per-episode accumulators of a rollout over B envs (no per-step history)."""

    B: int
    n_steps: int
    n_last: int
    block: int
    thr: NDArray[np.float64]  # suppression threshold per env [rad]
    c_sum: NDArray[np.float64] = field(init=False)
    c_last: NDArray[np.float64] = field(init=False)
    energy: NDArray[np.float64] = field(init=False)
    th_last: NDArray[np.float64] = field(init=False)
    hub_last: NDArray[np.float64] = field(init=False)
    hub_all: NDArray[np.float64] = field(init=False)
    last_violation: NDArray[np.int64] = field(init=False)
    fail_step: NDArray[np.int64] = field(init=False)
    steps: NDArray[np.int64] = field(init=False)
    env_blocks: NDArray[np.float64] = field(init=False)

    def __post_init__(self) -> None:
        B = self.B
        self.c_sum = np.zeros(B)
        self.c_last = np.zeros(B)
        self.energy = np.zeros(B)
        self.th_last = np.zeros(B)
        self.hub_last = np.zeros(B)
        self.hub_all = np.zeros(B)
        self.last_violation = np.zeros(B, dtype=np.int64)
        self.fail_step = np.full(B, -1, dtype=np.int64)
        self.steps = np.zeros(B, dtype=np.int64)
        self.env_blocks = np.zeros((self.n_steps // self.block, B))

    def add(self, k: int, c: NDArray[np.float64], power: NDArray[np.float64], th: NDArray[np.float64],
            hub: NDArray[np.float64], failed: NDArray[np.bool_], T: float) -> None:
        """Add step k (0-based) for the envs still running."""
        alive = self.fail_step < 0
        if not alive.all():
            c = np.where(alive, c, 0.0)
            power = np.where(alive, power, 0.0)
            th = np.where(alive, th, 0.0)
            hub = np.where(alive, hub, 0.0)
        self.steps += alive
        self.c_sum += c
        self.energy += power * T
        np.maximum(self.hub_all, hub, out=self.hub_all)
        if k >= self.n_steps - self.n_last:
            self.c_last += c
            np.maximum(self.th_last, th, out=self.th_last)
            np.maximum(self.hub_last, hub, out=self.hub_last)
        viol = th > self.thr
        self.last_violation[viol] = k + 1
        b = k // self.block
        if b < self.env_blocks.shape[0]:
            np.maximum(self.env_blocks[b], th, out=self.env_blocks[b])
        newly = failed & alive
        self.fail_step[newly] = k + 1


def _make_vec_env(num_envs: int, n_steps: int, env_kwargs: Mapping[str, Any]) -> Any:
    import gymnasium as gym

    from . import ENV_ID as _ID  # registers the env

    return gym.make_vec(_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        max_episode_steps=n_steps, **dict(env_kwargs))


def _make_single_env(n_steps: int, env_kwargs: Mapping[str, Any]) -> Any:
    import gymnasium as gym

    from . import ENV_ID as _ID

    return gym.make(_ID, max_episode_steps=n_steps, **dict(env_kwargs))


def _probe(env_kwargs: Mapping[str, Any]) -> tuple[ControllerConfig, float, tuple[int, ...]]:
    """Controller config, control period [s] and observation shape of the env with these kwargs."""
    from .envs.core import NLGShimmyCore

    core = NLGShimmyCore(1, **dict(env_kwargs))
    return ControllerConfig.from_env(core), float(core.control_period_s), tuple(core.observation_space.shape)


def _steps(grid: EvalGrid, T: float) -> tuple[int, int, int]:
    n_steps = max(1, int(round(grid.t_end_s / T)))
    n_last = min(n_steps, max(1, int(round(grid.steady_window_s / T))))
    block = max(1, int(round(_ENVELOPE_BLOCK_S / T)))
    return n_steps, n_last, block


def _predict(policy: PolicyLike, obs: NDArray[np.float32], state: Any, start: NDArray[np.bool_]) -> tuple[Any, Any]:
    a, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
    return np.asarray(a, dtype=np.float64).reshape(obs.shape[0], -1)[:, :1], state


def _rollout_batch(policies: Sequence[PolicyLike], V: NDArray[np.float64], F: NDArray[np.float64],
                   S: NDArray[np.float64], seeds: NDArray[np.int64], grid: EvalGrid, T: float,
                   tick: Callable[[int], None] | None = None, trace: bool = False) -> tuple[_Acc, dict[str, Any]]:
    """Run len(policies) x n episodes (policy p gets envs p*n ... (p+1)*n - 1) in one vector env."""
    n = V.size
    P = len(policies)
    B = P * n
    n_steps, n_last, block = _steps(grid, T)
    env = _make_vec_env(B, n_steps, grid.env_kwargs)
    tr: dict[str, Any] = {}
    try:
        Vt, Ft, St = np.tile(V, P), np.tile(F, P), np.tile(S, P)
        obs, _ = env.reset(seed=[int(s) for s in np.tile(seeds, P)],
                           options={"speed_kmh": Vt, "free_play_rad": Ft, "ic_scale": St})
        acc = _Acc(B, n_steps, n_last, block, grid.suppression_ratio * Ft)
        codec = env.unwrapped.codec if hasattr(env, "unwrapped") else env.codec
        mode = getattr(env, "observation_mode", "state")
        if trace:
            tr = {k: np.zeros((n_steps, B)) for k in ("theta", "theta_absmax", "hub_accel_g", "c_sh")}
        states: list[Any] = [None] * P
        start = np.ones(n, dtype=bool)
        actions = np.zeros((B, 1), dtype=np.float32)
        for k in range(n_steps):
            for p, pol in enumerate(policies):
                sl = slice(p * n, (p + 1) * n)
                a, states[p] = _predict(pol, obs[sl], states[p], start)
                actions[sl] = a
            start = np.zeros(n, dtype=bool)
            obs, _, term, _, info = env.step(actions)
            c = np.asarray(info["C_Sh"], dtype=float)
            th = np.asarray(info["theta_absmax_rad"], dtype=float)
            hub = np.asarray(info["hub_accel_absmax_g"], dtype=float)
            acc.add(k, c, np.asarray(info["damper_power"], dtype=float), th, hub, np.asarray(term, dtype=bool), T)
            if trace:
                tr["theta"][k] = codec.decode(obs, mode)["theta"]
                tr["theta_absmax"][k] = th
                tr["hub_accel_g"][k] = hub
                tr["c_sh"][k] = c
            if tick is not None:
                tick(1)
    finally:
        env.close()
    return acc, tr


def _rollout_single(policy: PolicyLike, V: NDArray[np.float64], F: NDArray[np.float64], S: NDArray[np.float64],
                    seeds: NDArray[np.int64], grid: EvalGrid, T: float,
                    tick: Callable[[int], None] | None = None, trace: bool = False) -> tuple[_Acc, dict[str, Any]]:
    """Episode-by-episode rollout in a single env, for policies that cannot take batches."""
    n = V.size
    n_steps, n_last, block = _steps(grid, T)
    acc_all = _Acc(n, n_steps, n_last, block, grid.suppression_ratio * F)
    tr: dict[str, Any] = {k: np.zeros((n_steps, n)) for k in ("theta", "theta_absmax", "hub_accel_g", "c_sh")} \
        if trace else {}
    env = _make_single_env(n_steps, grid.env_kwargs)
    try:
        u = env.unwrapped
        for i in range(n):
            obs, _ = env.reset(seed=int(seeds[i]), options={"speed_kmh": float(V[i]), "free_play_rad": float(F[i]),
                                                           "ic_scale": float(S[i])})
            acc = _Acc(1, n_steps, n_last, block, acc_all.thr[i:i + 1])
            state: Any = None
            start = np.ones(1, dtype=bool)
            for k in range(n_steps):
                a, state = _predict(policy, np.asarray(obs, dtype=np.float32)[None], state, start)
                start = np.zeros(1, dtype=bool)
                obs, _, term, trunc, info = env.step(a[0].astype(np.float32))
                th = np.array([info["theta_absmax_rad"]])
                c = np.array([info["C_Sh"]])
                hub = np.array([info["hub_accel_absmax_g"]])
                acc.add(k, c, np.array([info["damper_power"]]), th, hub, np.array([bool(term)]), T)
                if trace:
                    tr["theta"][k, i] = u.codec.decode(np.asarray(obs)[None], u.observation_mode)["theta"][0]
                    tr["theta_absmax"][k, i] = th[0]
                    tr["hub_accel_g"][k, i] = hub[0]
                    tr["c_sh"][k, i] = c[0]
                if term or trunc:
                    break
            for name in ("c_sum", "c_last", "energy", "th_last", "hub_last", "hub_all", "last_violation",
                         "fail_step", "steps"):
                getattr(acc_all, name)[i] = getattr(acc, name)[0]
            acc_all.env_blocks[:, i] = acc.env_blocks[:, 0]
            if tick is not None:
                tick(n_steps)
    finally:
        env.close()
    return acc_all, tr


def _episode_metrics(acc: _Acc, F: NDArray[np.float64], grid: EvalGrid, T: float,
                     c_max: float) -> dict[str, NDArray[Any]]:
    """Per-episode metric columns from a rollout's accumulators."""
    failed = acc.fail_step >= 0
    steps = np.maximum(acc.steps, 1)
    th = np.where(failed, np.inf, acc.th_last)
    ratio = th / F
    suppressed = ~failed & (acc.th_last <= acc.thr)
    cat = np.where(failed, "diverged", np.where(suppressed, "suppressed",
                                                np.where(ratio > grid.large_lco_ratio, "large_lco", "small_lco")))
    t_block = (np.arange(acc.env_blocks.shape[0]) + 1) * acc.block * T
    pcls, rate = [], []
    for i in range(acc.B):
        label, r = classify_envelope(t_block, acc.env_blocks[:, i], failed=bool(failed[i]))
        pcls.append(label)
        rate.append(r)
    mean_c = acc.c_sum / steps
    return {
        "suppressed": suppressed,
        "category": cat.astype(object),
        "physics_class": np.array(pcls, dtype=object),
        "growth_rate_per_s": np.array(rate, dtype=float),
        "theta_amp_rad": th,
        "theta_amp_over_fp": ratio,
        "hub_accel_peak_g": np.where(failed, np.inf, acc.hub_last),
        "hub_accel_max_g": np.where(failed, np.inf, acc.hub_all),
        "mean_c_sh": mean_c,
        "effort": mean_c / c_max,
        "steady_c_sh": np.where(failed, np.nan, acc.c_last / acc.n_last),
        "energy_J": acc.energy,
        "time_to_suppress_s": np.where(suppressed, acc.last_violation * T, np.nan),
        "terminated": failed,
        "failure_time_s": np.where(failed, acc.fail_step * T, np.nan),
        "steps": acc.steps.astype(np.int64),
    }


def _table(name: str, spec: str, grid: EvalGrid, metrics: Mapping[str, NDArray[Any]], V: NDArray[np.float64],
           F: NDArray[np.float64], S: NDArray[np.float64], seeds: NDArray[np.int64]) -> EpisodeTable:
    n = V.size
    cols: dict[str, NDArray[Any]] = {
        "grid_id": np.full(n, grid.grid_id, dtype=object),
        "controller": np.full(n, name, dtype=object),
        "spec": np.full(n, spec, dtype=object),
        "episode": np.arange(n, dtype=np.int64),
        "speed_kmh": V.astype(float),
        "free_play_rad": F.astype(float),
        "ic_scale": S.astype(float),
        "seed": seeds.astype(np.int64),
    }
    cols.update(metrics)
    return EpisodeTable({k: np.asarray(cols[k], dtype=_np_type(t)) for k, t in EPISODE_COLUMNS.items()})


# ---------------------------------------------------------------------------- CSV
def _fmt_cell(v: Any, t: type) -> str:
    if t is bool:
        return "1" if bool(v) else "0"
    if t is float:
        x = float(v)
        return "nan" if math.isnan(x) else ("inf" if x == math.inf else ("-inf" if x == -math.inf else repr(x)))
    return str(v)


def _write_csv(path: Path, table: EpisodeTable) -> None:
    """Append ``table`` to ``path`` (header written for a new file), flushed and fsynced."""
    new = not path.exists() or path.stat().st_size == 0
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(list(EPISODE_COLUMNS))
        cols = [table.columns[k] for k in EPISODE_COLUMNS]
        types = list(EPISODE_COLUMNS.values())
        for i in range(len(table)):
            w.writerow([_fmt_cell(c[i], t) for c, t in zip(cols, types)])
        f.flush()
        os.fsync(f.fileno())


def read_episodes_csv(path: str | Path) -> EpisodeTable:
    """Read an ``episodes.csv`` written by :func:`evaluate` (rows of any grid).

    A file with a different header (older format) raises ValueError; a truncated last
    line (an interrupted write) is skipped.
    """
    path = Path(path)
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return EpisodeTable.concat([])
    header = rows[0]
    if header != list(EPISODE_COLUMNS):
        raise ValueError(f"{path} has columns {header}, expected {list(EPISODE_COLUMNS)}")
    body = [r for r in rows[1:] if len(r) == len(header)]
    cols: dict[str, NDArray[Any]] = {}
    for j, (k, t) in enumerate(EPISODE_COLUMNS.items()):
        raw = [r[j] for r in body]
        try:
            if t is bool:
                cols[k] = np.array([s == "1" for s in raw], dtype=bool)
            elif t is int:
                cols[k] = np.array([int(s) for s in raw], dtype=np.int64)
            elif t is float:
                cols[k] = np.array([float(s) for s in raw], dtype=np.float64)
            else:
                cols[k] = np.array(raw, dtype=object)
        except ValueError:
            raise ValueError(f"{path}: bad value in column {k!r}") from None
    return EpisodeTable(cols)


def _reusable(path: Path, grid: EvalGrid, names_specs: Mapping[str, str]) -> dict[str, EpisodeTable]:
    """Complete results of these controllers on this grid already in ``path``."""
    if not path.exists():
        return {}
    try:
        old = read_episodes_csv(path)
    except ValueError:
        bak = path.with_suffix(".csv.bak")
        path.replace(bak)  # keep an incompatible file, start a new one
        return {}
    if not len(old):
        return {}
    gid = grid.grid_id
    out = {}
    for name, spec in names_specs.items():
        m = (old["grid_id"] == gid) & (old["controller"] == name) & (old["spec"] == spec)
        if not m.any():
            continue
        sub = EpisodeTable({k: v[m] for k, v in old.columns.items()})
        # keep the last row of every episode index (a re-run appends)
        ep = sub["episode"]
        last = {int(e): i for i, e in enumerate(ep)}
        if set(last) != set(range(grid.n_points)):
            continue
        idx = np.array([last[e] for e in range(grid.n_points)])
        out[name] = EpisodeTable({k: v[idx] for k, v in sub.columns.items()})
    return out


# ---------------------------------------------------------------------------- summaries
def least_passive(c_sh: NDArray[np.float64], sweep_suppressed: NDArray[np.bool_],
                  suppressed_set: NDArray[np.bool_]) -> float | None:
    """Smallest passive C whose suppression set contains ``suppressed_set``.

    Parameters
    ----------
    c_sh : ndarray (nC,)
        Passive damper values, increasing [N m s/rad].
    sweep_suppressed : ndarray (nC, n_points) of bool
    suppressed_set : ndarray (n_points,) of bool

    Returns
    -------
    float or None
        None if no swept damper suppresses every episode of the set.
    """
    s = np.asarray(suppressed_set, dtype=bool)
    covers = np.all(np.asarray(sweep_suppressed)[:, s], axis=1) if s.any() else np.ones(len(c_sh), dtype=bool)
    if not covers.any():
        return None
    return float(np.asarray(c_sh)[int(np.argmax(covers))])


def _sweep(tables: Mapping[str, EpisodeTable], c_values: Sequence[float], names: Sequence[str],
           c_max: float) -> PassiveSweep:
    c = np.asarray(c_values, dtype=float)
    sup = np.stack([tables[n]["suppressed"] for n in names]).astype(bool)
    eff = np.array([float(np.mean(tables[n]["effort"])) for n in names])
    least = np.full(sup.shape[1], np.nan)
    anyc = sup.any(axis=0)
    least[anyc] = c[np.argmax(sup[:, anyc], axis=0)]
    return PassiveSweep(c_sh=c, names=tuple(names), suppressed=sup, suppression_rate=sup.mean(axis=1),
                        mean_effort=eff, least_c_sh=least, c_max=float(c_max))


def _growing(table: EpisodeTable, suppression_ratio: float, horizon_s: float) -> NDArray[np.bool_]:
    """Episodes whose theta envelope grows faster than :data:`GROWING_RATE_PER_S` and,
    extrapolated at that rate for another ``horizon_s``, would leave the suppression band."""
    rate = np.nan_to_num(table["growth_rate_per_s"].astype(float), nan=0.0, posinf=0.0, neginf=0.0)
    amp = table["theta_amp_over_fp"].astype(float)
    with np.errstate(over="ignore", invalid="ignore"):
        projected = amp * np.exp(np.clip(rate, 0.0, 50.0) * horizon_s)
    return (rate > GROWING_RATE_PER_S) & np.isfinite(amp) & (projected > suppression_ratio)


def summarize(name: str, table: EpisodeTable, sweep: PassiveSweep, spec: str = "", *,
              suppression_ratio: float = 0.25, horizon_s: float = 5.0) -> ControllerSummary:
    """Summary of one controller's episodes (sorted by episode index) against the passive sweep.

    ``suppression_ratio`` and ``horizon_s`` (the grid's, [-] and [s]) only enter
    ``suppressed_but_growing``.
    """
    sup = table["suppressed"].astype(bool)
    failed = table["terminated"].astype(bool)
    eff = table["effort"].astype(float)
    ok = ~failed

    def fmax(x: NDArray[np.float64]) -> float:
        return float(np.max(x[ok])) if ok.any() else math.nan

    least = sweep.least_covering(sup)
    least_eff = None if least is None else least / sweep.c_max
    mean_eff = float(np.mean(eff))
    ratio = None if not least_eff else mean_eff / least_eff
    pw = sup & np.isfinite(sweep.least_c_sh)
    pw_eff = float(np.mean(sweep.least_c_sh[pw]) / sweep.c_max) if pw.any() else None
    pw_ratio = float(np.mean(eff[pw]) / pw_eff) if pw_eff else None
    cmax_idx = np.flatnonzero(np.isclose(sweep.c_sh, sweep.c_max))
    missed = int(np.sum(sweep.suppressed[cmax_idx[0]] & ~sup)) if cmax_idx.size else None
    cats = table["category"]
    tts = table["time_to_suppress_s"][sup]
    return ControllerSummary(
        name=name,
        spec=spec or (str(table["spec"][0]) if len(table) else name),
        n_episodes=len(table),
        suppression_rate=float(np.mean(sup)) if len(table) else math.nan,
        mean_effort=mean_eff,
        peak_hub_accel_g=fmax(table["hub_accel_peak_g"]),
        peak_hub_accel_transient_g=fmax(table["hub_accel_max_g"]),
        mean_hub_accel_g=float(np.mean(table["hub_accel_peak_g"][ok])) if ok.any() else math.nan,
        failure_rate=float(np.mean(failed)),
        mean_energy_J=float(np.mean(table["energy_J"])),
        mean_time_to_suppress_s=float(np.mean(tts)) if tts.size else math.nan,
        category_counts={c: int(np.sum(cats == c)) for c in CATEGORIES},
        least_passive_c_sh=least,
        least_passive_effort=least_eff,
        effort_vs_least_passive=ratio,
        pointwise_least_passive_effort=pw_eff,
        effort_vs_pointwise_least_passive=pw_ratio,
        missed_vs_passive_max=missed,
        suppressed_but_growing=int(np.sum(_growing(table, suppression_ratio, horizon_s) & sup)),
    )


# ---------------------------------------------------------------------------- evaluate
def _spec_of(policy: Any, name: str) -> str:
    """The resume key of a policy: its ``fingerprint`` (SB3 models: path + file hash) or ``spec``."""
    spec = getattr(policy, "fingerprint", None) or getattr(policy, "spec", None)
    if isinstance(spec, str) and spec:
        return spec
    return f"{type(policy).__module__}.{type(policy).__qualname__}:{name}"


def _check_policy(name: str, policy: Any, obs_shape: tuple[int, ...], config: ControllerConfig,
                  env_kwargs: Mapping[str, Any]) -> None:
    if not callable(getattr(policy, "predict", None)):
        raise ValueError(f"controller {name!r} ({policy!r}) has no predict(obs, state, episode_start, deterministic)")
    train_kw = getattr(policy, "train_env_kwargs", None)
    if isinstance(train_kw, Mapping):
        bad = _env_mismatch(train_kw, env_kwargs)
        if bad:
            raise ValueError(f"controller {name!r} was trained in a different env ({'; '.join(bad)}); evaluate "
                             "it with the same settings (EvalGrid.env_kwargs, or --env-kwargs / --control-period / "
                             "--observation-mode on the command line)")
    shape = getattr(policy, "observation_shape", None)
    if not isinstance(shape, tuple):
        space = getattr(getattr(policy, "model", policy), "observation_space", None)
        shape = tuple(getattr(space, "shape", ()) or ())
    if shape and shape != obs_shape:
        raise ValueError(f"controller {name!r} expects observations of shape {shape}, but the evaluation env "
                         f"gives {obs_shape} (set EvalGrid.env_kwargs, e.g. observation_mode, to match its "
                         "training env)")
    if isinstance(policy, Controller):
        c = policy.config
        if (c.c_min, c.c_max, c.observation_mode) != (config.c_min, config.c_max, config.observation_mode) \
                or c.obs_codec != config.obs_codec:
            raise ValueError(f"controller {name!r} was built for damper range [{c.c_min:g}, {c.c_max:g}] / "
                             f"observation mode {c.observation_mode!r}, which differ from the evaluation env's "
                             f"[{config.c_min:g}, {config.c_max:g}] / {config.observation_mode!r}")


#: Env arguments that change what a policy observes or what its action does: a model must be
#: evaluated with the values it was trained with.
POLICY_ENV_KEYS: tuple[str, ...] = ("observation_mode", "control_period_s", "c_min", "c_max", "dtau",
                                    "actuator_tau_s", "rate_limit", "params", "theta_limit_rad")


def _env_mismatch(train: Mapping[str, Any], evalkw: Mapping[str, Any]) -> list[str]:
    """Keys of :data:`POLICY_ENV_KEYS` whose effective values differ (defaults filled in)."""
    import inspect

    from .envs.core import NLGShimmyCore, resolve_params

    sig = inspect.signature(NLGShimmyCore.__init__).parameters
    out = []
    for k in POLICY_ENV_KEYS:
        default = sig[k].default if k in sig else None
        a, b = train.get(k, default), evalkw.get(k, default)
        if k == "params":
            try:
                same = resolve_params(a) == resolve_params(b)
            except (TypeError, ValueError):
                same = a == b
        else:
            try:
                same = a == b or (a is not None and b is not None and float(a) == float(b))
            except (TypeError, ValueError):
                same = False
        if not same:
            out.append(f"{k}: trained with {a!r}, evaluating with {b!r}")
    return out


def _default_trace_point(grid: EvalGrid) -> int:
    V, F, S = grid.points()
    sp = np.array(grid.speeds_kmh)
    v = sp[np.argmin(np.abs(sp - 150.0))]
    fp = min(grid.free_plays_rad)
    ics = np.array(grid.selected_ic_scales)
    ic = ics[np.argmin(np.abs(ics - 1.0))]
    return int(np.flatnonzero((V == v) & (F == fp) & (S == ic))[0])


def evaluate(
    controllers: Mapping[str, PolicyLike] | Sequence[str],
    grid: EvalGrid | None = None,
    *,
    out_dir: str | Path | None = None,
    resume: bool = True,
    progress: bool = False,
    traces: bool = True,
    trace_point: int | None = None,
    max_envs: int = 12_000,
    command: str = "",
) -> EvaluationResult:
    """Run controllers over the grid, with the passive sweep as the reference.

    Parameters
    ----------
    controllers : mapping name -> policy, or sequence of spec strings
        Policies with ``predict(obs, state, episode_start, deterministic)`` (controllers of
        :mod:`shimmy_env.controllers`, SB3 models, ...) or spec strings, by name; or a list of
        specs for :func:`shimmy_env.controllers.make_controller` (the spec is the name).
    grid : EvalGrid, optional
        Default: the standard grid (30 speeds x 5 free plays x 6 ICs, 5 s episodes).
    out_dir : str or Path, optional
        Where ``episodes.csv`` is appended per chunk of controllers (and, with
        :func:`write_outputs`, the summary, report and figures).  None: nothing written.
    resume : bool
        Reuse complete rows of the same controllers (name and spec) on the same grid from
        ``out_dir/episodes.csv`` instead of re-running them.
    progress : bool
        tqdm progress bar (stderr) over simulated control steps.
    traces : bool
        Also run one representative episode per controller and keep its time history.
    trace_point : int, optional
        Grid-point index of that episode; default the speed nearest 150 km/h, the smallest
        free play, the IC nearest +1 x paper IC.
    max_envs : int
        Most envs in one vector env (controllers are grouped into chunks below this).
    command : str
        Command line to record in the result (for the report).

    Returns
    -------
    EvaluationResult
    """
    t0 = time.perf_counter()
    grid = EvalGrid() if grid is None else grid
    config, T, obs_shape = _probe(grid.env_kwargs)
    # --- the requested controllers
    if isinstance(controllers, Mapping):
        policies: dict[str, Any] = {n: make_controller(p, config) if isinstance(p, str) else p
                                    for n, p in controllers.items()}
    else:
        specs_in = list(controllers)
        if not specs_in:
            raise ValueError("no controllers to evaluate")
        policies = {}
        for s in specs_in:
            if s not in policies:
                policies[s] = make_controller(s, config)
    if not policies:
        raise ValueError("no controllers to evaluate")
    for name, pol in policies.items():
        _check_policy(name, pol, obs_shape, config, grid.env_kwargs)
    requested = tuple(policies)
    specs = {n: _spec_of(p, n) for n, p in policies.items()}
    # --- the passive sweep (shares runs with requested passive controllers of the same spec)
    c_values = grid.sweep_values(config.c_min, config.c_max)
    sweep_names: list[str] = []
    all_pols: dict[str, Any] = dict(policies)
    all_specs = dict(specs)
    for c in c_values:
        pc = PassiveController(c, config)
        nm = pc.spec
        if nm in all_pols and all_specs[nm] != pc.spec:
            nm = f"sweep:{pc.spec}"
        if nm not in all_pols:
            all_pols[nm] = pc
            all_specs[nm] = pc.spec
        sweep_names.append(nm)
    # --- resume
    csv_path = Path(out_dir) / "episodes.csv" if out_dir is not None else None
    done: dict[str, EpisodeTable] = {}
    if csv_path is not None and resume:
        done = _reusable(csv_path, grid, all_specs)
    elif csv_path is not None and csv_path.exists():
        csv_path.replace(csv_path.with_suffix(".csv.bak"))
    reused = tuple(n for n in all_pols if n in done)
    todo = [n for n in all_pols if n not in done]
    # --- run
    V, F, S = grid.points()
    n = V.size
    seeds = grid.seed + np.arange(n, dtype=np.int64)
    n_steps, _, _ = _steps(grid, T)
    batch = [nm for nm in todo if getattr(all_pols[nm], "supports_batch", True)]
    single = [nm for nm in todo if nm not in batch]
    per_chunk = max(1, int(max_envs) // max(1, n))
    chunks = [batch[i:i + per_chunk] for i in range(0, len(batch), per_chunk)]
    trace_names = list(requested) if traces else []
    total = n_steps * (len(chunks) + n * len(single) + (1 if trace_names else 0))
    bar: Any = None
    if progress and total:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, desc="evaluate", unit="step", file=sys.stderr, leave=False)
    tick = bar.update if bar is not None else None
    results: dict[str, EpisodeTable] = dict(done)
    try:
        for chunk in chunks:
            if bar is not None:
                bar.set_description(f"evaluate [{', '.join(chunk)[:60]}]")
            acc, _ = _rollout_batch([all_pols[nm] for nm in chunk], V, F, S, seeds, grid, T, tick)
            new = []
            for p, nm in enumerate(chunk):
                sub = _sub_acc(acc, p, n)
                tab = _table(nm, all_specs[nm], grid, _episode_metrics(sub, F, grid, T, config.c_max), V, F, S, seeds)
                results[nm] = tab
                new.append(tab)
            if csv_path is not None:
                _write_csv(csv_path, EpisodeTable.concat(new))
        for nm in single:
            if bar is not None:
                bar.set_description(f"evaluate [{nm}] (single env)")
            acc, _ = _rollout_single(all_pols[nm], V, F, S, seeds, grid, T, tick)
            tab = _table(nm, all_specs[nm], grid, _episode_metrics(acc, F, grid, T, config.c_max), V, F, S, seeds)
            results[nm] = tab
            if csv_path is not None:
                _write_csv(csv_path, tab)
        # --- representative time histories
        trace_out: dict[str, Trace] = {}
        if trace_names:
            j = _default_trace_point(grid) if trace_point is None else int(trace_point)
            if not 0 <= j < n:
                raise ValueError(f"trace_point = {trace_point} is not a grid-point index in [0, {n})")
            sl = slice(j, j + 1)
            tb = [nm for nm in trace_names if getattr(all_pols[nm], "supports_batch", True)]
            ts = [nm for nm in trace_names if nm not in tb]
            t_axis: NDArray[np.float64] = (np.arange(n_steps, dtype=np.float64) + 1.0) * T
            if bar is not None:
                bar.set_description("evaluate [time histories]")
            if tb:
                _, tr = _rollout_batch([all_pols[nm] for nm in tb], V[sl], F[sl], S[sl], seeds[sl], grid, T, tick,
                                       trace=True)
                for p, nm in enumerate(tb):
                    trace_out[nm] = _trace(nm, tr, p, V[j], F[j], S[j], t_axis)
            for nm in ts:
                _, tr = _rollout_single(all_pols[nm], V[sl], F[sl], S[sl], seeds[sl], grid, T, None, trace=True)
                trace_out[nm] = _trace(nm, tr, 0, V[j], F[j], S[j], t_axis)
            trace_out = {nm: trace_out[nm] for nm in trace_names}
    finally:
        if bar is not None:
            bar.close()
    sweep = _sweep(results, c_values, sweep_names, config.c_max)
    summaries = {nm: summarize(nm, results[nm], sweep, specs[nm], suppression_ratio=grid.suppression_ratio,
                               horizon_s=n_steps * T) for nm in requested}
    names_out = list(dict.fromkeys([*requested, *sweep_names]))
    episodes = EpisodeTable.concat([results[nm] for nm in names_out])
    return EvaluationResult(
        grid=grid, controllers=requested, specs={nm: all_specs[nm] for nm in names_out}, episodes=episodes,
        summaries=summaries, sweep=sweep, traces=trace_out, c_min=config.c_min, c_max=config.c_max,
        control_period_s=T, t_end_s=n_steps * T, elapsed_s=time.perf_counter() - t0, reused=reused,
        command=command, params=config.params,
    )


def _sub_acc(acc: _Acc, p: int, n: int) -> _Acc:
    sl = slice(p * n, (p + 1) * n)
    sub = _Acc(n, acc.n_steps, acc.n_last, acc.block, acc.thr[sl])
    for name in ("c_sum", "c_last", "energy", "th_last", "hub_last", "hub_all", "last_violation", "fail_step",
                 "steps"):
        setattr(sub, name, getattr(acc, name)[sl].copy())
    sub.env_blocks = acc.env_blocks[:, sl].copy()
    return sub


def _trace(name: str, tr: Mapping[str, NDArray[np.float64]], col: int, v: float, fp: float, s: float,
           t: NDArray[np.float64]) -> Trace:
    return Trace(controller=name, speed_kmh=float(v), free_play_rad=float(fp), ic_scale=float(s), t=t,
                 theta=tr["theta"][:, col].copy(), theta_absmax=tr["theta_absmax"][:, col].copy(),
                 hub_accel_g=tr["hub_accel_g"][:, col].copy(), c_sh=tr["c_sh"][:, col].copy())


# ---------------------------------------------------------------------------- report
def _f(x: Any, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


def summary_table(result: EvaluationResult) -> str:
    """Markdown table of the controller summaries."""
    head = ("| controller | suppressed | mean effort | least passive C_Sh | effort / least passive | "
            "effort / pointwise least passive | worst steady accel [g] | worst transient accel [g] | "
            "failures | mean energy [J] | mean time to suppress [s] | suppressed but growing |")
    lines = [head, "|" + "---|" * 12]
    for nm in result.controllers:
        s = result.summaries[nm]
        lines.append(
            f"| `{nm}` | {s.suppression_rate:.1%} | {s.mean_effort:.3f} | {_f(s.least_passive_c_sh, 'g')} | "
            f"{_f(s.effort_vs_least_passive)} | {_f(s.effort_vs_pointwise_least_passive)} | "
            f"{_f(s.peak_hub_accel_g)} | {_f(s.peak_hub_accel_transient_g)} | {s.failure_rate:.1%} | "
            f"{_f(s.mean_energy_J)} | {_f(s.mean_time_to_suppress_s)} | {s.suppressed_but_growing} |")
    return "\n".join(lines)


def least_passive_table(result: EvaluationResult) -> str:
    """Markdown table: least passive C_Sh suppressing every IC, per speed x free play."""
    nV, nF, nS = result.grid.shape
    least = result.sweep.least_c_sh.reshape(nV, nF, nS)
    head = "| V [km/h] | " + " | ".join(f"θ_fp = {fp:g}" for fp in result.grid.free_plays_rad) + " |"
    lines = [head, "|" + "---|" * (nF + 1)]
    for i, v in enumerate(result.grid.speeds_kmh):
        cells = []
        for j in range(nF):
            x = least[i, j]
            cells.append("none" if np.isnan(x).any() else f"{np.max(x):g}")
        lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown_report(result: EvaluationResult, figures: Mapping[str, str] | None = None) -> str:
    """The markdown report (summary, passive reference, definitions, figures, command)."""
    g = result.grid
    nV, nF, nS = g.shape
    sw = result.sweep
    cmax_i = np.flatnonzero(np.isclose(sw.c_sh, result.c_max))
    out = [
        "# Shimmy-damper evaluation",
        "",
        f"Grid `{g.grid_id}`: {nV} speeds ({min(g.speeds_kmh):g}–{max(g.speeds_kmh):g} km/h) × {nF} free plays "
        f"({', '.join(f'{x:g}' for x in g.free_plays_rad)} rad) × {nS} initial conditions "
        f"(paper IC × {', '.join(f'{x:g}' for x in g.selected_ic_scales)}) = {g.n_points} episodes per controller, "
        f"{result.t_end_s:g} s each (control period {result.control_period_s * 1e3:g} ms), seed {g.seed}. "
        f"Damper range [{result.c_min:g}, {result.c_max:g}] N m s/rad. "
        f"Wall time {result.elapsed_s:.1f} s" + (f" ({len(result.reused)} controllers reused from an earlier run)."
                                                  if result.reused else "."),
        "",
        "Regenerate with:",
        "",
        "```",
        result.command or "(Python API: shimmy_env.evaluation.evaluate)",
        "```",
        "",
        "## Summary",
        "",
        summary_table(result),
        "",
        f"*Suppressed*: max |θ| over the last {g.steady_window_s:g} s ≤ {g.suppression_ratio:g} θ_fp (the wheel "
        "stays inside the free-play gap) and no failure. *Effort*: mean C_Sh / C_max. *Least passive C_Sh*: the "
        "smallest damper of the passive sweep whose suppression set contains the controller's; *effort / least "
        "passive* = mean effort / (that C / C_max). *Pointwise*: against the least passive damper of every "
        "episode the controller suppresses (a damper retuned per speed, free play and IC). Accelerations are "
        "peak hub lateral accelerations of the non-failed episodes, steady = last 1 s. *Suppressed but growing*: "
        f"suppressed episodes whose θ envelope still grows (> {GROWING_RATE_PER_S:g} 1/s) fast enough to leave the "
        "band within another episode length (small ICs just above a stability edge).",
        "",
        "## Passive reference",
        "",
        "Passive sweep (suppression rate / effort): "
        + ", ".join(f"{c:g}: {r:.0%}" for c, r in zip(sw.c_sh, sw.suppression_rate)) + ".",
        "",
    ]
    if cmax_i.size:
        sup = sw.suppressed[cmax_i[0]].reshape(nV, nF, nS)
        full = sup.all(axis=2)
        if full.all():
            out.append(f"Passive C_max = {result.c_max:g} suppresses every episode of the grid.")
        else:
            miss = [f"{g.speeds_kmh[i]:g} km/h / {g.free_plays_rad[j]:g} rad" for i, j in zip(*np.nonzero(~full))]
            out.append(f"Passive C_max = {result.c_max:g} fails (some IC) at: " + "; ".join(miss) + ".")
        out.append("")
    out += ["Least passive C_Sh [N m s/rad] that suppresses every IC at each point (sweep resolution "
            f"{(sw.c_sh[1] - sw.c_sh[0]) if sw.c_sh.size > 1 else 0:g}):", "", least_passive_table(result), ""]
    if figures:
        out += ["## Figures", ""]
        titles = {"pareto": "Effort vs suppression (passive sweep as reference)",
                  "stability_maps": "Closed-loop stability maps over (V, θ_fp) (worst IC per cell)",
                  "accel_vs_speed": "Peak steady hub lateral acceleration vs speed (worst IC)",
                  "time_histories": "Time histories of one episode per controller"}
        for key, path in figures.items():
            out += [f"### {titles.get(key, key)}", "", f"![{key}]({path})", ""]
    out += ["## Files", "", "* `episodes.csv`: one row per controller × episode (tidy; passive sweep included).",
            "* `summary.json`: the summaries (`shimmy-env evaluate --json` prints the same).", ""]
    return "\n".join(out)


def write_outputs(result: EvaluationResult, out_dir: str | Path, *, plots: bool = True) -> dict[str, Path]:
    """Write ``summary.json``, ``grid.json``, figures and ``report.md`` to ``out_dir``.

    ``episodes.csv`` is written by :func:`evaluate` itself (as it goes).  Returns the paths.
    """
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    (d / "summary.json").write_text(json.dumps(result.summary_dict(), indent=2, allow_nan=False) + "\n")
    (d / "grid.json").write_text(json.dumps(result.grid.to_dict(), indent=2) + "\n")
    paths["summary"] = d / "summary.json"
    paths["grid"] = d / "grid.json"
    figs: dict[str, str] = {}
    if plots:
        from . import eval_plots

        for key, p in eval_plots.plot_all(result, d).items():
            figs[key] = p.name
            paths[key] = p
    (d / "report.md").write_text(markdown_report(result, figs))
    paths["report"] = d / "report.md"
    if (d / "episodes.csv").exists():
        paths["episodes"] = d / "episodes.csv"
    return paths


# ---------------------------------------------------------------------------- CLI
def split_controller_specs(items: Sequence[str]) -> list[str]:
    """Split comma lists of specs, keeping ``key=value`` parameters with their spec.

    ``["passive:50,onoff:threshold=1e-3,low=0,clipped"]`` -> ``["passive:50",
    "onoff:threshold=1e-3,low=0", "clipped"]``.
    """
    out: list[str] = []
    for item in items:
        for tok in str(item).split(","):
            tok = tok.strip()
            if not tok:
                continue
            if "=" in tok and ":" not in tok.split("=")[0] and out and not tok.lower().endswith(".zip"):
                out[-1] = out[-1] + "," + tok
            else:
                out.append(tok)
    return out


def _json_object(text: str) -> dict[str, Any]:
    try:
        d = json.loads(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"invalid JSON {text!r}: {e}") from None
    if not isinstance(d, dict):
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: must be a JSON object")
    return d


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``evaluate`` subcommand to a ``shimmy-env`` subparsers object.

    Wire it in ``shimmy_env/cli.py:build_parser`` with
    ``from .evaluation import add_cli as _add_evaluate; _add_evaluate(sub)``; the parser's
    ``func`` default is :func:`run_cli`.
    """
    from .cli import _real, parse_float_list

    def floats(what: str, unit: str, low: float) -> Any:
        def conv(text: str) -> list[float]:
            return parse_float_list(text, what, unit, low)

        conv.__name__ = what
        return conv

    def posint(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid value {text!r}: must be an integer >= 1") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"invalid value {text!r}: must be an integer >= 1")
        return v

    p = subparsers.add_parser(
        "evaluate", help="compare damper controllers with passive damping over a speed x free-play grid",
        description="Run controllers (passive:C, scheduled, onoff, clipped, or PATH/model.zip) over a grid of "
                    "speeds x free plays x initial conditions in the batched env, against a passive C_Sh sweep; "
                    "write DIR/episodes.csv, summary.json, report.md and figures.")
    p.add_argument("--controllers", nargs="+", default=None, metavar="SPEC",
                   help="controller specs, comma-separated and/or repeated: passive:50, scheduled[:margin=0.1], "
                        "onoff[:threshold=2e-3,low=0,high=200], clipped[:q=0.1], PATH/model.zip "
                        f"(default {','.join(DEFAULT_CONTROLLERS)})")
    p.add_argument("--speeds", type=floats("speeds", "km/h", 0.0), default=None, metavar="LIST",
                   help="speeds [km/h], list and/or a:b:step (default 10:300:10)")
    p.add_argument("--free-play", type=floats("free-play", "rad", 0.0), default=None, metavar="LIST",
                   help="free plays [rad] (default 5e-4,1e-3,2e-3,5e-3,1e-2)")
    p.add_argument("--initial-conditions", type=posint, default=None, metavar="N",
                   help=f"use N of the {len(DEFAULT_IC_SCALES)} ICs (paper IC x "
                        f"{','.join(f'{x:g}' for x in DEFAULT_IC_SCALES)}), chosen from the seed (default all)")
    p.add_argument("--t-end", type=_real("t-end", "s", 0.0, strict=True), default=5.0, metavar="S",
                   help="episode length [s] (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed (IC choice, env seeds; default 0)")
    p.add_argument("--passive-sweep", type=floats("passive-sweep", "N m s/rad", 0.0), default=None, metavar="LIST",
                   help="passive reference dampers [N m s/rad] (default 21 values from c_min to c_max)")
    p.add_argument("--control-period", type=_real("control-period", "s", 0.0, strict=True), default=None, metavar="S",
                   help="env control period [s] (default: the env's, 2e-3)")
    p.add_argument("--observation-mode", choices=("state", "sensor"), default=None,
                   help="env observation mode (default state; must match any SB3 model)")
    p.add_argument("--env-kwargs", type=_json_object, default=None, metavar="JSON",
                   help='more env constructor arguments as a JSON object, e.g. \'{"actuator_tau_s": 0.01}\'')
    p.add_argument("--out", default="runs/evaluate", metavar="DIR", help="output directory (default runs/evaluate)")
    p.add_argument("--no-resume", action="store_true",
                   help="re-run every controller (default: reuse complete results of the same grid in DIR)")
    p.add_argument("--no-plots", action="store_true", help="no figures")
    p.add_argument("--no-traces", action="store_true", help="no representative time histories")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--max-envs", type=posint, default=12_000, help="most envs per vector env (default 12000)")
    p.add_argument("--json", action="store_true",
                   help='print {"controllers": {NAME: {suppression_rate, mean_effort, peak_hub_accel_g, ...}}, ...}')
    p.set_defaults(func=run_cli)
    return p


def _command_line(args: argparse.Namespace, specs: Sequence[str]) -> str:
    parts = ["shimmy-env", "evaluate", "--controllers", ",".join(specs)]
    if args.speeds is not None:
        parts += ["--speeds", ",".join(f"{v:g}" for v in args.speeds)]
    if args.free_play is not None:
        parts += ["--free-play", ",".join(f"{v:g}" for v in args.free_play)]
    if args.initial_conditions is not None:
        parts += ["--initial-conditions", str(args.initial_conditions)]
    parts += ["--t-end", f"{args.t_end:g}", "--seed", str(args.seed)]
    if args.passive_sweep is not None:
        parts += ["--passive-sweep", ",".join(f"{v:g}" for v in args.passive_sweep)]
    if args.control_period is not None:
        parts += ["--control-period", f"{args.control_period:g}"]
    if args.observation_mode is not None:
        parts += ["--observation-mode", args.observation_mode]
    if args.env_kwargs:
        parts += ["--env-kwargs", json.dumps(args.env_kwargs, sort_keys=True)]
    parts += ["--out", str(args.out)]
    if args.no_plots:
        parts.append("--no-plots")
    return " ".join(shlex.quote(p) for p in parts)


def run_cli(args: argparse.Namespace) -> int:
    """Run ``shimmy-env evaluate`` from parsed arguments; returns the exit status (0).

    Raises ValueError on bad input (``shimmy-env`` prints it as one line, status 2).
    """
    specs = split_controller_specs(args.controllers) if args.controllers else list(DEFAULT_CONTROLLERS)
    env_kwargs: dict[str, Any] = dict(args.env_kwargs or {})
    if args.control_period is not None:
        env_kwargs["control_period_s"] = args.control_period
    if args.observation_mode is not None:
        env_kwargs["observation_mode"] = args.observation_mode
    grid = EvalGrid(
        speeds_kmh=DEFAULT_SPEEDS_KMH if args.speeds is None else tuple(args.speeds),
        free_plays_rad=DEFAULT_FREE_PLAYS_RAD if args.free_play is None else tuple(args.free_play),
        n_initial_conditions=args.initial_conditions,
        t_end_s=args.t_end,
        seed=args.seed,
        passive_sweep=None if args.passive_sweep is None else tuple(args.passive_sweep),
        env_kwargs=env_kwargs,
    )
    cmd = _command_line(args, specs)
    result = evaluate(specs, grid, out_dir=args.out, resume=not args.no_resume, progress=not args.no_progress,
                      traces=not args.no_traces and not args.no_plots, max_envs=args.max_envs, command=cmd)
    write_outputs(result, args.out, plots=not args.no_plots)
    if args.json:
        print(json.dumps(result.summary_dict(), indent=2, allow_nan=False))
    else:
        print(summary_table(result))
        print(f"\n{len(result.controllers)} controllers x {grid.n_points} episodes in {result.elapsed_s:.1f} s; "
              f"report: {Path(args.out) / 'report.md'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m shimmy_env.evaluation [evaluate options]`` (same as ``shimmy-env evaluate``).

    Returns the exit status; a bad command line raises (``UsageError`` / ``ValueError``) when
    called from Python with ``argv``, and prints one line with status 2 from the console.
    """
    from .cli import UsageError, _Parser

    parser = _Parser(prog="shimmy-env")
    sub = parser.add_subparsers(dest="command", required=True)
    add_cli(sub)
    console = argv is None
    args_in = list(sys.argv[1:] if argv is None else argv)
    if not args_in or args_in[0] != "evaluate":
        args_in = ["evaluate", *args_in]
    try:
        return run_cli(parser.parse_args(args_in))
    except (UsageError, ValueError) as e:
        if not console:
            raise
        msg = str(e) if isinstance(e, UsageError) else f"shimmy-env evaluate: error: {e}"
        print(" ".join(msg.split()), file=sys.stderr)
        return 2
    except SystemExit as e:  # --help
        return int(e.code) if isinstance(e.code, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
