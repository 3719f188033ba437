"""Result types of the evaluation (frozen): the tidy episode table, the per-controller
summaries, the passive reference sweep, time histories and the whole result."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..common import to_jsonable
from ..physics import NLGParams
from ..provenance import code_identity
from .grid import EvalGrid
from .metrics import COST_COLUMNS, least_passive

__all__ = ["CATEGORIES", "EPISODE_COLUMNS", "EpisodeTable", "ControllerSummary", "PassiveSweep", "Trace",
           "EvaluationResult", "episode_table"]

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
    "lco_free": bool,
    "rms_theta_rad": float,
    "rms_hub_accel_g": float,
    # the episode sums of the env's per-step costs (info["cost"] and its terms)
    **{name: float for name in COST_COLUMNS},
}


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
    """numpy scalar -> Python scalar (anything else unchanged)."""
    return x.item() if isinstance(x, np.generic) else x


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
        episode would not count as suppressed (docs/physics.md, section "Slow transients near the zone edges").
    rms_hub_accel_g : float
        Mean over non-failed episodes of the rms over the second half of the per-step max
        abs(hub lateral acceleration) [g] (an upper bound of the rms acceleration).
    rms_theta_rad : float
        The same for abs(theta) [rad].
    lco_free_rate : float
        Fraction of episodes without sustained free-play contact (the sustained-contact
        criterion, ``metrics.lco_free``; = suppression_rate on an excited grid) [-].
    cost : float
        Mean over the episodes of the episode cost: the sum over its steps of the env's
        ``info["cost"]`` (the constrained-RL cost, the env docstring's Costs) [-].
    cost_terms : dict
        The same mean for each named term (``cost_contact``: contact steps per episode,
        ``cost_hub_accel_excess``) [-].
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
    rms_hub_accel_g: float = math.nan
    rms_theta_rad: float = math.nan
    lco_free_rate: float = math.nan
    cost: float = math.nan
    cost_terms: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (non-finite floats become None)."""
        return to_jsonable(dataclasses.asdict(self))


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
        return to_jsonable({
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
    """Everything :func:`evaluate` computed (data only; figures in :mod:`shimmy_env.evaluation.plots`).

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
    code : dict
        The code that computed the result (:func:`shimmy_env.provenance.code_identity`:
        ``package_version``, ``code_hash``).
    env_mismatch : dict
        Name -> differences between a model's training env and the evaluation env, for the
        models run in another env on purpose (``evaluate(..., allow_env_mismatch=True)``).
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
    code: dict[str, str] = field(default_factory=code_identity)
    env_mismatch: dict[str, list[str]] = field(default_factory=dict)

    def summary_dict(self) -> dict[str, Any]:
        """``{"controllers": {NAME: summary}, "passive_sweep": ..., "grid": ..., ...}`` (JSON-ready)."""
        nV, nF, nS = self.grid.shape
        least = self.sweep.least_c_sh.reshape(nV, nF, nS)
        # least C suppressing every IC at a (V, theta_fp) point: max over ICs, nan if one IC has none
        all_ic = np.where(np.isnan(least).any(axis=2), np.nan, np.max(np.nan_to_num(least, nan=0.0), axis=2))
        cmax_idx = np.flatnonzero(np.isclose(self.sweep.c_sh, self.c_max))
        cmax_sup = (self.sweep.suppressed[cmax_idx[0]].reshape(nV, nF, nS).all(axis=2).tolist()
                    if cmax_idx.size else None)
        extra: dict[str, Any] = {"env_mismatch": self.env_mismatch} if self.env_mismatch else {}
        return to_jsonable({
            **extra,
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
            **self.code,
        })



def episode_table(name: str, spec: str, grid: EvalGrid, metrics: Mapping[str, NDArray[Any]],
                  V: NDArray[np.float64], F: NDArray[np.float64], S: NDArray[np.float64],
                  seeds: NDArray[np.int64]) -> EpisodeTable:
    """The rows of one controller: grid point columns (speed [km/h], free play [rad], IC
    scale, seed) and the metric columns of :func:`~shimmy_env.evaluation.metrics.episode_metrics`."""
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

