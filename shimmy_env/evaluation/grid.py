"""The evaluation grid: speeds x free plays x initial conditions, and how episodes are scored."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..common import check_int, check_real, check_reals

__all__ = ["DEFAULT_SPEEDS_KMH", "DEFAULT_FREE_PLAYS_RAD", "DEFAULT_IC_SCALES", "ENVELOPE_BLOCK_S", "EvalGrid",
           "GRID_NAMES", "REALISTIC_GRID_SEEDS", "HELDOUT_SPEEDS_KMH", "HELDOUT_FREE_PLAYS_RAD", "HELDOUT_IC_SCALES",
           "named_grid"]

#: Default grid speeds [km/h]: 10, 20, ..., 300.
DEFAULT_SPEEDS_KMH: tuple[float, ...] = tuple(float(v) for v in range(10, 301, 10))
#: Default grid free plays [rad].
DEFAULT_FREE_PLAYS_RAD: tuple[float, ...] = (5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
#: Candidate initial conditions: the paper IC (y' = 0.02 L omega_s, theta' = -0.02 omega_s)
#: times these signed scales (small, paper, large; both signs: both coexisting limit cycles).
DEFAULT_IC_SCALES: tuple[float, ...] = (0.1, -0.1, 1.0, -1.0, 5.0, -5.0)

#: Held-out grid speeds [km/h]: 15, 25, ..., 295 (between the default grid's speeds).
HELDOUT_SPEEDS_KMH: tuple[float, ...] = tuple(float(v) for v in range(15, 296, 10))
#: Held-out grid free plays [rad] (none of them on the default grid).
HELDOUT_FREE_PLAYS_RAD: tuple[float, ...] = (7e-4, 1.5e-3, 3e-3, 7e-3)
#: Held-out initial conditions [x paper IC] (none of them on the default grid; +-8 reaches the
#: large limit cycle's basin where two cycles coexist, +-0.3 the small one's).
HELDOUT_IC_SCALES: tuple[float, ...] = (0.3, -0.3, 2.0, -2.0, 8.0, -8.0)

#: Block of the theta envelope used for the physics classification [s].
ENVELOPE_BLOCK_S = 0.05


def _floats(name: str, values: Any, *, positive: bool = False, nonneg: bool = False) -> tuple[float, ...]:
    lo = 0.0 if (positive or nonneg) else None
    return check_reals(f"EvalGrid.{name}", values, lo, lo_strict=positive)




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

    Notes
    -----
    Initial conditions and the coexisting limit cycles.  The model is homogeneous in
    theta_fp, so an IC ``s`` x paper IC at free play theta_fp behaves like the effective scale
    ``s * 5e-4 / theta_fp`` at theta_fp = 5e-4 (the response scaled by theta_fp / 5e-4); ``+s``
    and ``-s`` give mirror-image responses on the same attractor (the field is odd).  Where a
    large LCO coexists with the small one (passive C_Sh = 50: 158.2-179.0 km/h, 100:
    220.6-288.2, 150: 273.6-318.3, 200: 329.3-355.9; ``shimmy-env coexistence-map``), only
    large effective scales reach the large cycle's basin.  On the default grid these are
    theta_fp = 5e-4 and 1e-3 at +-5, plus 2e-3 at +-5 and 5e-4 at +-1 in the upper part of
    the C_Sh = 100 zone; on the held-out grid 7e-4 and 1.5e-3 at +-8, plus 3e-3 at +-8 and
    7e-4, 1.5e-3 at +-2 in the upper part of a zone (not all of them at every speed); every
    other (free play, IC) pair lands on the small cycle.  So both grids reach both basins at
    every in-zone grid speed for C_Sh = 50 and 100; for C_Sh = 150 every grid IC lands on the
    small cycle at the zone's low end (280 / 275 km/h) and only 5e-4 x +-5 (default) /
    7e-4 x +-8 (held-out) reach the large one higher up; C_Sh = 200's zone lies above both
    grids.  (40 s simulator runs and the 5 s episodes agree on the basin.)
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
        if self.n_initial_conditions is not None:
            try:
                check_int("EvalGrid.n_initial_conditions", self.n_initial_conditions, 1, len(self.ic_scales))
            except ValueError as e:
                raise ValueError(f"{e} (the number of candidate ICs)") from None
        for name in ("t_end_s", "steady_window_s", "suppression_ratio", "large_lco_ratio"):
            object.__setattr__(self, name, check_real(f"EvalGrid.{name}", getattr(self, name), 0.0, lo_strict=True))
        if self.steady_window_s > self.t_end_s:
            raise ValueError(f"EvalGrid.steady_window_s = {self.steady_window_s} s exceeds t_end_s = "
                             f"{self.t_end_s} s")
        object.__setattr__(self, "seed", check_int("EvalGrid.seed", self.seed))
        if not isinstance(self.env_kwargs, Mapping):
            raise ValueError(f"EvalGrid.env_kwargs = {self.env_kwargs!r} must be a mapping")
        for k in ("max_episode_steps", "num_envs"):
            if k in self.env_kwargs:
                raise ValueError(f"EvalGrid.env_kwargs must not set {k!r} (the evaluation sets it)")
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))

    # ------------------------------------------------------------------ derived
    @property
    def excited(self) -> bool:
        """Whether the grid's env is forced (runway track input ``track_rms_m`` > 0 or impulse
        disturbances ``disturbance_rate_hz`` > 0): episodes are then scored by the
        sustained-contact LCO criterion (:func:`shimmy_env.evaluation.metrics.lco_free`)."""
        kw = self.env_kwargs
        try:
            return float(kw.get("track_rms_m", 0.0) or 0.0) > 0.0 or float(kw.get("disturbance_rate_hz", 0.0)
                                                                           or 0.0) > 0.0
        except (TypeError, ValueError):
            return False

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

    def step_counts(self, control_period_s: float) -> tuple[int, int, int]:
        """(steps per episode, steps of the steady window, steps per envelope block) at this
        control period [s]."""
        T = control_period_s
        n_steps = max(1, int(round(self.t_end_s / T)))
        n_last = min(n_steps, max(1, int(round(self.steady_window_s / T))))
        block = max(1, int(round(ENVELOPE_BLOCK_S / T)))
        return n_steps, n_last, block


#: Names of the standard grids (:func:`named_grid`).
GRID_NAMES = ("default", "tuning", "heldout")
#: Grid seeds of the realistic track (``named_grid(name, env="NLGShimmyRealistic-v0")``): the
#: env seed of episode i is seed + i, so these keep the runway excitation of the tuning and
#: held-out episodes apart (and apart from the v0 grids' seeds 0 and 1).
REALISTIC_GRID_SEEDS = {"default": 100_000, "tuning": 100_000, "heldout": 200_001}


def named_grid(name: str, *, env: str | None = None, **overrides: Any) -> EvalGrid:
    """A standard grid by name.

    * ``"default"`` = ``"tuning"``: :class:`EvalGrid`'s defaults (30 speeds 10-300 km/h x 5 free
      plays x 6 ICs).  Configs and reward weights were chosen on it, so it is the grid results
      are *tuned* on: report learned policies on ``"heldout"``.
    * ``"heldout"``: speeds, free plays, ICs and seed none of which are on the tuning grid
      (29 speeds 15-295 km/h x 4 free plays x 6 ICs, seed 1).

    Parameters
    ----------
    name : str
        One of :data:`GRID_NAMES`.
    env : str, optional
        Environment id (default ``NLGShimmy-v0``).  ``"NLGShimmyRealistic-v0"``: the same
        speeds, free plays and ICs, the preset's env arguments under ``env_kwargs`` (which
        override them) and the seeds :data:`REALISTIC_GRID_SEEDS` (other runway excitations
        on the tuning and held-out grids).
    **overrides
        Other :class:`EvalGrid` fields (e.g. ``t_end_s``, ``env_kwargs``).
    """
    if env is not None:
        from ..envs.realistic import preset_kwargs

        base = preset_kwargs(env)
        if base:
            if name not in REALISTIC_GRID_SEEDS:
                raise ValueError(f"grid = {name!r} is not a standard grid; choose one of {', '.join(GRID_NAMES)}")
            overrides = {"seed": REALISTIC_GRID_SEEDS[name], **overrides,
                         "env_kwargs": {**base, **dict(overrides.get("env_kwargs") or {})}}
    if name in ("default", "tuning"):
        return EvalGrid(**overrides)
    if name == "heldout":
        kw: dict[str, Any] = {"speeds_kmh": HELDOUT_SPEEDS_KMH, "free_plays_rad": HELDOUT_FREE_PLAYS_RAD,
                              "ic_scales": HELDOUT_IC_SCALES, "seed": 1}
        kw.update(overrides)
        return EvalGrid(**kw)
    raise ValueError(f"grid = {name!r} is not a standard grid; choose one of {', '.join(GRID_NAMES)}")
