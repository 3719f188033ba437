"""The ``ramp`` law's two rates, chosen on the realistic **tuning** grid.

``ramp:deadband=d,saturation=r`` (:class:`shimmy_env.control.RampController`) is swept over
``d`` in :data:`DEADBANDS` and ``r - d`` in :data:`WIDTHS` [rad/s] (170 laws) on
``named_grid("tuning", env="NLGShimmyRealistic-v0")`` (900 episodes, seed 100000), with passive
C_max as the reference.  Three laws are picked (:func:`pick`), by rules fixed before the sweeps:

* ``least_effort``: the least mean effort with every episode LCO-free;
* ``least_effort_peak``: the same among the laws whose worst steady peak hub acceleration is
  no worse than passive C_max's on the grid;
* ``scheduled``: ``least_effort_peak``'s rates with a speed schedule (``speed_exponent`` in
  :data:`EXPONENTS` x ``ref_speed_kmh`` in :data:`REF_SPEEDS_KMH`, a second sweep): the least
  mean effort with every episode LCO-free and a worst steady peak <= :data:`TEACHER_PEAK_G`
  (a margin under C_max's, for a demonstrator whose fine-tuned policies drift upwards).

All three are baselines of the realistic held-out table (``studies.results.realistic``); the
held-out grid plays no part in the choice.

The same sweep bounds what any choice of the two rates can reach (:func:`oracle_effort`): an
*oracle ramp* gets, for every group of episodes, the least-effort law that meets a constraint on
all of them.  Grouped by speed it is the best speed schedule of the ramp; by speed x free play it
also knows theta_fp, which no sensor gives; by episode it knows everything, the runway realisation
too.  Two constraints (:data:`ORACLE_CONSTRAINTS`): LCO-free (the effort target's bound), and
LCO-free with a steady peak hub acceleration no worse than passive C_max's worst on the grid (the
effort and the peak targets together; a law's worst peak is within the bound exactly when every
episode's is, so the per-episode test is the grid's).  The candidates are the 170 swept laws and
passive C_max itself, which meets both constraints by definition.  The mean efforts, and their
ratio to ``least_effort``'s (the baseline the effort target measures against), go to
``ramp_oracle.csv``.

``python -m studies.ramp_tuning run`` evaluates both sweeps (about 4 min on one core) and writes
``studies/ramp_tuning/ramp_tuning.csv`` (one row per law, plus the reference) and
``ramp_oracle.csv`` beside it; ``python -m studies.ramp_tuning [CSV]`` prints the picks from the
CSV and the oracle bounds.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from studies.common import law_metrics, read_csv_rows, study_main, write_csv_rows

DEFAULT = Path(__file__).resolve().parent / "ramp_tuning.csv"
ENV = "NLGShimmyRealistic-v0"
REFERENCE = "passive:200"
#: Swept deadbands [rad/s] and widths saturation - deadband [rad/s].
# deadbands to 0.04, twice the least-effort pick's 0.02, so that the pick is not the sweep's edge:
# above 0.0225 every law lets a limit cycle survive somewhere on the grid
DEADBANDS = tuple(round(0.0025 * i, 6) for i in range(17))          # 0 ... 0.04
WIDTHS = tuple(round(0.005 * i, 6) for i in range(1, 11))           # 0.005 ... 0.05
#: The schedule sweep: speed exponents [-] and reference speeds [km/h].
EXPONENTS = (1.0, 2.0, 3.0, 4.0)
REF_SPEEDS_KMH = (100.0, 150.0, 200.0)
#: Peak bound of the scheduled pick [g].
TEACHER_PEAK_G = 0.40
COLUMNS = ("spec", "deadband", "saturation", "speed_exponent", "ref_speed_kmh", "lco_free_rate", "mean_effort",
           "peak_hub_accel_g")
ORACLE = DEFAULT.with_name("ramp_oracle.csv")
#: What an oracle ramp may know when it picks its rates: the episode columns that group the
#: episodes sharing one law.
ORACLE_SCOPES = {"speed": ("speed_kmh",), "speed_free_play": ("speed_kmh", "free_play_rad"), "episode": ("episode",)}
#: What an oracle ramp's law must meet on every episode of its group.
ORACLE_CONSTRAINTS = ("lco_free", "lco_free_peak")
ORACLE_COLUMNS = ("scope", "constraint", "groups", "mean_effort", "vs_least_effort")
#: The study's words for what each oracle knows (``studies/realistic_rounds/README.md``).
ORACLE_LABELS = {"speed": "V (the best speed schedule of the two rates)",
                 "speed_free_play": "V and θ_fp (no sensor gives θ_fp)",
                 "episode": "the episode, its runway track included"}


def sweep_specs() -> list[str]:
    """The 170 swept ramp specs, deadband-major."""
    return [f"ramp:deadband={d:g},saturation={round(d + w, 6):g}" for d in DEADBANDS for w in WIDTHS]


def schedule_specs(base: str) -> list[str]:
    """The 12 speed schedules of the plain ramp spec ``base``, exponent-major."""
    return [f"{base},speed_exponent={p:g},ref_speed_kmh={v:g}" for p in EXPONENTS for v in REF_SPEEDS_KMH]


def oracle_effort(feasible: NDArray[Any], effort: NDArray[Any], groups: NDArray[Any]) -> float:
    """Mean effort [-] when every group of episodes gets its own least-effort feasible law.

    Parameters
    ----------
    feasible, effort : ndarray, shape (n_laws, n_episodes)
        Per law and episode: whether the law meets the constraint there (bool; e.g. LCO-free)
        and its mean effort C_Sh / C_max [-].
    groups : ndarray, shape (n_episodes,) or (n_episodes, k)
        The group label(s) of every episode.

    Returns
    -------
    float
        The mean over all episodes of the effort of their group's law, where a group's law is
        the one of least summed effort among those feasible on every episode of the group.

    Raises
    ------
    ValueError
        If the shapes disagree, or no law is feasible on every episode of some group.
    """
    ok, eff = np.asarray(feasible, dtype=bool), np.asarray(effort, dtype=np.float64)
    g = np.asarray(groups)
    if ok.ndim != 2 or ok.shape != eff.shape or len(g) != ok.shape[1] or ok.shape[0] == 0:
        raise ValueError(f"feasible {ok.shape} and effort {eff.shape} must be (n_laws, n_episodes) with "
                         f"n_laws >= 1, and groups {g.shape} one label per episode")
    _, inverse = np.unique(g.reshape(len(g), -1), axis=0, return_inverse=True)
    total = 0.0
    for k in range(int(inverse.max()) + 1):
        m = inverse.ravel() == k
        free = ok[:, m].all(axis=1)
        if not free.any():
            raise ValueError(f"no law is feasible on every episode of group {g[m][0]!r}")
        total += float(eff[free][:, m].sum(axis=1).min())
    return total / ok.shape[1]


def _oracle_rows(episodes: Any, specs: Sequence[str], least_effort: float) -> list[dict[str, str]]:
    """The oracle bounds over the laws ``specs`` and passive C_max, for every scope and constraint."""
    tabs = [episodes.select(s) for s in [REFERENCE, *specs]]
    if any(not np.array_equal(t["episode"], tabs[0]["episode"]) for t in tabs):
        raise ValueError("the laws were not run on the same episodes")
    lco = np.stack([t["lco_free"] for t in tabs]).astype(bool)
    peak = np.stack([t["hub_accel_peak_g"] for t in tabs]).astype(np.float64)
    eff = np.stack([t["effort"] for t in tabs])
    ref_peak = float(np.max(peak[0][np.isfinite(peak[0])]))  # passive C_max's worst steady peak
    feasible = {"lco_free": lco, "lco_free_peak": lco & (peak <= ref_peak)}
    labels = {scope: np.stack([np.asarray(tabs[0][c], dtype=np.float64) for c in cols], axis=1)
              for scope, cols in ORACLE_SCOPES.items()}
    out = []
    for constraint in ORACLE_CONSTRAINTS:
        for scope, lab in labels.items():
            e = oracle_effort(feasible[constraint], eff, lab)
            out.append({"scope": scope, "constraint": constraint, "groups": str(len(np.unique(lab, axis=0))),
                        "mean_effort": f"{e:.6g}", "vs_least_effort": f"{e / least_effort:.6g}"})
    return out


def _evaluate(specs: Sequence[str], progress: bool) -> tuple[dict[str, dict[str, str]], Any]:
    from shimmy_env.control import make_controller
    from shimmy_env.evaluation import named_grid

    grid = named_grid("tuning", env=ENV, passive_sweep=(200.0,))
    metrics, res = law_metrics(list(specs), grid, progress=progress)
    out = {}
    for spec in specs:
        law = make_controller(spec)
        par = {k: f"{getattr(law, k):g}" if spec != REFERENCE else ""
               for k in ("deadband", "saturation", "speed_exponent", "ref_speed_kmh")}
        out[spec] = {"spec": spec, **par, **{k: f"{v:.6g}" for k, v in metrics[spec].items()}}
    return out, res.episodes


def run(path: Path = DEFAULT, progress: bool = True) -> Path:
    """Evaluate the two sweeps and passive C_max on the realistic tuning grid; write the CSV and,
    beside it, the oracle bounds (``ramp_oracle.csv``)."""
    first, episodes = _evaluate([REFERENCE, *sweep_specs()], progress)
    picks = pick(list(first.values()))
    second, _ = _evaluate(schedule_specs(picks["least_effort_peak"]), progress)
    write_csv_rows(path, COLUMNS, [*first.values(), *second.values()])
    least = float(first[picks["least_effort"]]["mean_effort"])
    write_csv_rows(path.with_name(ORACLE.name), ORACLE_COLUMNS, _oracle_rows(episodes, sweep_specs(), least))
    return path


def read_rows(path: Path = DEFAULT) -> list[dict[str, str]]:
    """The CSV rows, as written (strings)."""
    return read_csv_rows(path, COLUMNS)


def read_oracle(path: Path = ORACLE) -> list[dict[str, str]]:
    """The oracle-bound rows, as written (strings)."""
    return read_csv_rows(path, ORACLE_COLUMNS)


def _least_effort(rows: Sequence[dict[str, str]], peak_bound: float, what: str) -> str:
    ok = [r for r in rows if float(r["lco_free_rate"]) == 1.0 and float(r["peak_hub_accel_g"]) <= peak_bound]
    if not ok:
        raise ValueError(f"no swept law is LCO-free on every episode{what}")
    return min(ok, key=lambda r: float(r["mean_effort"]))["spec"]


def pick(rows: Sequence[dict[str, str]]) -> dict[str, str]:
    """``{"least_effort": spec, "least_effort_peak": spec[, "scheduled": spec]}`` by the module's
    rules (``scheduled`` when the rows hold the schedule sweep of ``least_effort_peak``)."""
    ref = [r for r in rows if r["spec"] == REFERENCE]
    if len(ref) != 1:
        raise ValueError(f"the CSV needs exactly one {REFERENCE!r} row (the peak reference)")
    ref_peak = float(ref[0]["peak_hub_accel_g"])
    plain = [r for r in rows if r["spec"] != REFERENCE and float(r["speed_exponent"] or 0.0) == 0.0]
    out = {"least_effort": _least_effort(plain, float("inf"), ""),
           "least_effort_peak": _least_effort(plain, ref_peak, " with a peak <= passive C_max's")}
    sched = set(schedule_specs(out["least_effort_peak"]))
    second = [r for r in rows if r["spec"] in sched]
    if second:
        out["scheduled"] = _least_effort(second, TEACHER_PEAK_G, f" with a peak <= {TEACHER_PEAK_G:g} g")
    return out


def oracle_table(rows: Sequence[dict[str, str]]) -> str:
    """The block of ``studies/realistic_rounds/README.md`` between ``<!-- ramp-oracle -->`` markers:
    one row per oracle scope, a pair of columns (mean effort, x the ramp's) per constraint."""
    cells: dict[str, dict[str, dict[str, str]]] = {}
    for r in rows:
        if r["scope"] not in ORACLE_LABELS:
            raise ValueError(f"unknown oracle scope {r['scope']!r}; known: {list(ORACLE_LABELS)}")
        if r["constraint"] not in ORACLE_CONSTRAINTS:
            raise ValueError(f"unknown oracle constraint {r['constraint']!r}; known: {list(ORACLE_CONSTRAINTS)}")
        cells.setdefault(r["scope"], {})[r["constraint"]] = r
    lines = ["| the oracle knows | groups | LCO-free: mean effort | × the ramp's "
             "| LCO-free, peak ≤ C_max's: mean effort | × the ramp's |", "|---|---|---|---|---|---|"]
    for scope, by in cells.items():
        if set(by) != set(ORACLE_CONSTRAINTS):
            raise ValueError(f"oracle scope {scope!r} lacks a constraint: has {sorted(by)}")
        pairs = " | ".join(f"{float(by[c]['mean_effort']):.3f} | {float(by[c]['vs_least_effort']):.3f}"
                           for c in ORACLE_CONSTRAINTS)
        lines.append(f"| {ORACLE_LABELS[scope]} | {int(by[ORACLE_CONSTRAINTS[0]]['groups'])} | {pairs} |")
    return "\n".join(lines)


def _show(ns: argparse.Namespace) -> str:
    if ns.oracle:
        return oracle_table(read_oracle(ns.csv.with_name(ORACLE.name)))
    lines = [f"{k}: {v}" for k, v in pick(read_rows(ns.csv)).items()]
    oracle = ns.csv.with_name(ORACLE.name)
    if oracle.is_file():
        lines += [f"oracle ramp per {r['scope']} ({r['groups']} groups), {r['constraint']}: mean effort "
                  f"{float(r['mean_effort']):.3f} = {float(r['vs_least_effort']):.3f} x least_effort's"
                  for r in read_oracle(oracle)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    return study_main(argv, name="ramp_tuning", default=DEFAULT,
                      description="Print the picks from the CSV and the oracle bounds beside it.",
                      run=lambda ns: run(ns.csv, progress=not ns.no_progress), show=_show,
                      show_options=lambda ap: ap.add_argument("--oracle", action="store_true",
                                                              help="print the study's oracle block instead"))

