"""A sensor law found by a gradient-free search on the true objective (the cross-entropy method).

The third round of the realistic study read PPO's plateau at about the ramp law's effort as a
limit of PPO's optimisation rather than of the policy's inputs.  This tests that reading with
an evolutionary optimiser on the evaluation's own objective, in a family that holds the
``ramp`` law and more (:class:`FeatureRamp`)::

    C_Sh = c_min + (c_max - c_min) clip(u, 0, 1),   u = b + sum_i w_i f_i

with features from the realistic sensors only (:data:`FEATURES`): |theta'| at lags 0..3 (four
frames, as the learned policies see), |theta|, |hub acceleration| and V |theta'|.  The search
(:func:`cem`, population :data:`POPULATION`, :data:`ELITES` elites, :data:`GENERATIONS`
generations) starts at the ramp pick of :mod:`studies.ramp_tuning` and minimises mean effort +
:data:`MISS_PENALTY` x (1 - LCO-free rate) over every second speed of the realistic **tuning**
grid (:func:`search_grid`, 450 episodes).

The rule, fixed before the runs: a seed passes if, on the whole tuning grid, it is LCO-free on
every episode at a mean effort <= 0.9 x the ramp's (the effort target's margin).  The held-out
rows are reports, whatever the outcome.  No seed passes, so :class:`FeatureRamp` is not a law
of :mod:`shimmy_env.control` (``make_controller`` does not know its spec); the CSV keeps every
seed's parameters to 6 significant digits, and ``FeatureRamp(params, config)`` rebuilds one
(seed 0 rebuilt: tuning effort 0.374753 against the search's 0.374742, the same LCO-free rate).

``python -m studies.cem_law run --seeds 0,1,2`` searches (about 6 min per seed on one core),
scores each seed on the tuning and the held-out grid and writes
``studies/cem_law/cem_law.csv``; ``python -m studies.cem_law [CSV]`` prints the
block of ``studies/realistic_rounds/README.md``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shimmy_env.control import Controller
from studies.common import law_metrics, read_csv_rows, study_main, write_csv_rows
from studies.law_families import carried_state

DEFAULT = Path(__file__).resolve().parent / "cem_law.csv"
ENV = "NLGShimmyRealistic-v0"
#: The features [-], in order, and their scales (the physical value that maps to 1).
FEATURES = (("|theta'| (lag 0)", 0.01), ("|theta'| (lag 1)", 0.01), ("|theta'| (lag 2)", 0.01),
            ("|theta'| (lag 3)", 0.01), ("|theta|", 1e-3), ("|hub accel|", 0.1 * 9.80665),
            ("V |theta'|", 100.0 * 0.01))
N_LAGS = 4
#: The start: the ramp pick (deadband 0.02, saturation 0.035 rad/s) as (weights..., bias).
RAMP = (0.02, 0.035)
POPULATION, ELITES, GENERATIONS, SIGMA0 = 24, 6, 30, 0.3
#: Weight of the new elites in the refit of the mean and the spread [-].
SMOOTHING = 0.3
#: Fitness: mean effort + this x the fraction of episodes not LCO-free.
MISS_PENALTY = 10.0
PASS_FACTOR = 0.9
COLUMNS = ("seed", "grid", "lco_free_rate", "mean_effort", "peak_hub_accel_g", "fitness_history",
           *(f"w{i}" for i in range(len(FEATURES))), "bias")


def ramp_parameters() -> NDArray[np.float64]:
    """The parameter vector (weights..., bias) of the ramp pick: u = (|theta'| - d) / (s - d)."""
    d, s = RAMP
    p = np.zeros(len(FEATURES) + 1)
    p[0] = FEATURES[0][1] / (s - d)
    p[-1] = -d / (s - d)
    return p


class FeatureRamp(Controller):
    """``C_Sh = c_min + span clip(b + w . f, 0, 1)`` on sensor features (:data:`FEATURES`).

    Parameters
    ----------
    params : sequence of float
        The weights w (one per feature) and the bias b, last.
    config : ControllerConfig, optional
        Sensor observation mode.

    Notes
    -----
    Measures the encoder's theta, the gyro's theta', the hub accelerometer and V.  The lagged
    rates are its state (``predict``'s ``state``, shape (N, 3)), cleared at ``episode_start``.
    """

    kind = "feature_ramp"
    measures = ("hub_accel", "theta", "theta_dot")

    def __init__(self, params: Sequence[float] | NDArray[np.float64], config: Any = None) -> None:
        super().__init__(config)
        p = np.asarray(params, dtype=np.float64)
        if p.shape != (len(FEATURES) + 1,) or not np.all(np.isfinite(p)):
            raise ValueError(f"params must be {len(FEATURES) + 1} finite numbers (weights, then bias), got {p!r}")
        self.w, self.b = p[:-1], float(p[-1])
        self.scales = np.array([s for _, s in FEATURES])

    @property
    def spec(self) -> str:
        return "feature_ramp:" + ",".join(f"{v:.6g}" for v in (*self.w, self.b))

    def features(self, phys: Mapping[str, NDArray[np.float64]], lags: NDArray[np.float64]) -> NDArray[np.float64]:
        """The feature matrix (N, n_features) [-] from decoded sensors and the lagged |theta'| (N, 3)."""
        rate = np.abs(np.asarray(phys["theta_dot"]))
        raw = np.column_stack([rate, lags, np.abs(np.asarray(phys["theta"])), np.abs(np.asarray(phys["hub_accel"])),
                               np.asarray(phys["V"]) * rate])
        return raw / self.scales

    def predict(self, observation: Any, state: Any = None, episode_start: NDArray[np.bool_] | None = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        o = np.asarray(observation, dtype=np.float64)
        batch = o.reshape(1, -1) if o.ndim == 1 else o
        phys = self.decode(batch)
        lags = carried_state(state, episode_start, (len(batch), N_LAGS - 1))
        u = self.b + self.features(phys, lags) @ self.w
        c = self.config.c_min + (self.config.c_max - self.config.c_min) * np.clip(u, 0.0, 1.0)
        a = self.action_from_c_sh(c)[:, None]
        new = np.column_stack([np.abs(phys["theta_dot"]), lags[:, :-1]])
        return (a[0] if o.ndim == 1 else a), new


def cem(fitness: Callable[[NDArray[np.float64]], NDArray[np.float64]], x0: NDArray[np.float64], sigma0: float,
        *, population: int = POPULATION, elites: int = ELITES, generations: int = GENERATIONS, seed: int = 0,
        progress: Callable[[int, float], None] | None = None) -> tuple[NDArray[np.float64], list[float]]:
    """Minimise ``fitness`` (population (P, n) -> values (P,)) by the cross-entropy method.

    A diagonal Gaussian N(m, s^2) starts at (x0, sigma0); every generation draws ``population``
    points (the best so far among them, so the best value never gets worse), keeps the
    ``elites`` best and moves m and s a fraction :data:`SMOOTHING` of the way to their mean and
    standard deviation.  Returns the best point seen and the best
    value per generation.
    """
    if not 0 < elites < population:
        raise ValueError(f"need 0 < elites ({elites}) < population ({population})")
    rng = np.random.default_rng(seed)
    m, s = np.array(x0, dtype=np.float64), np.full(len(x0), float(sigma0))
    best_x, best_f, history = m.copy(), np.inf, []
    for g in range(generations):
        pts = m + s * rng.standard_normal((population, len(m)))
        pts[0] = best_x  # elitism: the best so far is re-entered
        f = np.asarray(fitness(pts), dtype=np.float64)
        order = np.argsort(f, kind="stable")
        if f[order[0]] < best_f:
            best_f, best_x = float(f[order[0]]), pts[order[0]].copy()
        elite = pts[order[:elites]]
        # smoothed refit: the elites' std alone shrinks about twofold per generation and stalls
        # the search short of the optimum (seen on a quadratic)
        m = (1.0 - SMOOTHING) * m + SMOOTHING * elite.mean(axis=0)
        s = (1.0 - SMOOTHING) * s + SMOOTHING * elite.std(axis=0) + 1e-3 * sigma0
        history.append(best_f)
        if progress is not None:
            progress(g, best_f)
    return best_x, history


def search_grid() -> Any:
    """Every second speed (20, 40, ..., 300 km/h) of the realistic tuning grid, all free plays and ICs."""
    from shimmy_env.evaluation import named_grid

    full = named_grid("tuning", env=ENV)
    return named_grid("tuning", env=ENV, speeds_kmh=tuple(full.speeds_kmh[1::2]), passive_sweep=(200.0,))


def score(params: Sequence[Sequence[float] | NDArray[np.float64]], grid: Any) -> list[dict[str, float]]:
    """LCO-free rate, mean effort and worst steady peak of each parameter vector on ``grid``."""
    from shimmy_env.evaluation.rollout import probe

    config, _, _ = probe(grid.env_kwargs)
    laws = {f"p{i}": FeatureRamp(p, config) for i, p in enumerate(params)}
    metrics, _ = law_metrics(laws, grid)
    return [metrics[k] for k in laws]


def fitness_of(rows: Sequence[Mapping[str, float]]) -> NDArray[np.float64]:
    """Mean effort + :data:`MISS_PENALTY` x (1 - LCO-free rate), per row."""
    return np.array([r["mean_effort"] + MISS_PENALTY * (1.0 - r["lco_free_rate"]) for r in rows])


def run(seeds: Sequence[int], path: Path = DEFAULT, progress: bool = True) -> Path:
    """Search once per seed, score the results on the tuning and held-out grids, write the CSV."""
    from shimmy_env.evaluation import named_grid

    grid = search_grid()
    rows: list[dict[str, Any]] = []
    for seed in seeds:
        def report(g: int, f: float, seed: int = seed) -> None:
            if progress:
                print(f"[cem seed {seed}] generation {g + 1}/{GENERATIONS}: best fitness {f:.4f}", file=sys.stderr)

        best, hist = cem(lambda pts: fitness_of(score(list(pts), grid)), ramp_parameters(), SIGMA0, seed=seed,
                         progress=report)
        for name in ("tuning", "heldout"):
            r = score([best], named_grid(name, env=ENV, passive_sweep=(200.0,)))[0]
            rows.append({"seed": str(seed), "grid": name, **{k: f"{v:.6g}" for k, v in r.items()},
                         "fitness_history": " ".join(f"{h:.4f}" for h in hist),
                         **{f"w{i}": f"{v:.6g}" for i, v in enumerate(best[:-1])}, "bias": f"{best[-1]:.6g}"})
    return write_csv_rows(path, COLUMNS, rows)


def read_rows(path: Path = DEFAULT) -> list[dict[str, str]]:
    """The CSV rows, as written (strings)."""
    return read_csv_rows(path, COLUMNS)


def passing(rows: Sequence[Mapping[str, str]], ramp_effort: float) -> list[str]:
    """The seeds whose tuning-grid row passes the rule (LCO-free everywhere, effort <=
    :data:`PASS_FACTOR` x ``ramp_effort``)."""
    return [r["seed"] for r in rows if r["grid"] == "tuning" and float(r["lco_free_rate"]) == 1.0
            and float(r["mean_effort"]) <= PASS_FACTOR * ramp_effort]


def cem_table(rows: Sequence[Mapping[str, str]], ramp: Mapping[str, float]) -> str:
    """The block between ``<!-- cem-law -->`` markers: per seed and grid, against the ramp pick's
    mean effort on the same grid (``ramp``: grid name -> effort)."""
    lines = ["| seed | grid | LCO-free | mean effort | × the ramp's | steady peak [g] | search: best fitness, "
             "first → last generation |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        e, hist = float(r["mean_effort"]), r["fitness_history"].split()
        lines.append(f"| {r['seed']} | {r['grid']} | {float(r['lco_free_rate']):.1%} | {e:.3f} | "
                     f"{e / ramp[r['grid']]:.3f} | {float(r['peak_hub_accel_g']):.3g} | {hist[0]} → {hist[-1]} |")
    return "\n".join(lines).replace("%", " %")


def ramp_efforts() -> dict[str, float]:
    """The ramp pick's mean effort on the realistic tuning grid (``ramp_tuning.csv``) and the
    held-out grid (``summary.csv``)."""
    from studies import ramp_tuning
    from studies.results import realistic as realistic_results

    spec = f"ramp:deadband={RAMP[0]:g},saturation={RAMP[1]:g}"
    tuning = next(float(r["mean_effort"]) for r in ramp_tuning.read_rows() if r["spec"] == spec)
    held = next(float(r["mean_effort"]) for r in realistic_results.read_rows() if r["label"] == spec)
    return {"tuning": tuning, "heldout": held}


def _seeds(text: str) -> list[int]:
    try:
        return [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: comma-separated integers expected") from None


def _show(ns: argparse.Namespace) -> str:
    rows, ramp = read_rows(ns.csv), ramp_efforts()
    return f"{cem_table(rows, ramp)}\n\npassing the rule: {', '.join(passing(rows, ramp['tuning'])) or 'none'}"


def main(argv: list[str] | None = None) -> int:
    return study_main(argv, name="cem_law", default=DEFAULT, description="Print the study's block from the CSV.",
                      run=lambda ns: run(ns.seeds, ns.csv, progress=not ns.no_progress), show=_show,
                      run_options=lambda ap: ap.add_argument("--seeds", type=_seeds, default=[0, 1, 2],
                                                             help="comma-separated CEM seeds (default 0,1,2)"))

