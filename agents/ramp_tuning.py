"""The ``ramp`` law's two rates, chosen on the realistic **tuning** grid.

``ramp:deadband=d,saturation=r`` (:class:`shimmy_env.control.RampController`) is swept over
``d`` in :data:`DEADBANDS` and ``r - d`` in :data:`WIDTHS` [rad/s] (90 laws) on
``named_grid("tuning", env="NLGShimmyRealistic-v0")`` (900 episodes, seed 100000), with passive
C_max as the reference.  Three laws are picked (:func:`pick`), by rules fixed before the sweeps:

* ``least_effort``: the least mean effort with every episode LCO-free;
* ``least_effort_peak``: the same among the laws whose worst steady peak hub acceleration is
  no worse than passive C_max's on the grid;
* ``scheduled``: ``least_effort_peak``'s rates with a speed schedule (``speed_exponent`` in
  :data:`EXPONENTS` x ``ref_speed_kmh`` in :data:`REF_SPEEDS_KMH`, a second sweep): the least
  mean effort with every episode LCO-free and a worst steady peak <= :data:`TEACHER_PEAK_G`
  (a margin under C_max's, for a demonstrator whose fine-tuned policies drift upwards).

All three are baselines of the realistic held-out table (``agents.realistic_results``); the
held-out grid plays no part in the choice.

``python -m agents.ramp_tuning run`` evaluates both sweeps (about 2 min on one core) and writes
``pretrained/realistic_heldout/ramp_tuning.csv`` (one row per law, plus the reference);
``python -m agents.ramp_tuning [CSV]`` prints the two picks from the CSV.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path

from agents import REPO, read_csv_rows

DEFAULT = REPO / "pretrained" / "realistic_heldout" / "ramp_tuning.csv"
ENV = "NLGShimmyRealistic-v0"
REFERENCE = "passive:200"
#: Swept deadbands [rad/s] and widths saturation - deadband [rad/s].
DEADBANDS = tuple(round(0.0025 * i, 6) for i in range(9))           # 0 ... 0.02
WIDTHS = tuple(round(0.005 * i, 6) for i in range(1, 11))           # 0.005 ... 0.05
#: The schedule sweep: speed exponents [-] and reference speeds [km/h].
EXPONENTS = (1.0, 2.0, 3.0, 4.0)
REF_SPEEDS_KMH = (100.0, 150.0, 200.0)
#: Peak bound of the scheduled pick [g].
TEACHER_PEAK_G = 0.40
COLUMNS = ("spec", "deadband", "saturation", "speed_exponent", "ref_speed_kmh", "lco_free_rate", "mean_effort",
           "peak_hub_accel_g")


def sweep_specs() -> list[str]:
    """The 90 swept ramp specs, deadband-major."""
    return [f"ramp:deadband={d:g},saturation={round(d + w, 6):g}" for d in DEADBANDS for w in WIDTHS]


def schedule_specs(base: str) -> list[str]:
    """The 12 speed schedules of the plain ramp spec ``base``, exponent-major."""
    return [f"{base},speed_exponent={p:g},ref_speed_kmh={v:g}" for p in EXPONENTS for v in REF_SPEEDS_KMH]


def _evaluate(specs: Sequence[str], progress: bool) -> dict[str, dict[str, str]]:
    from shimmy_env.control import make_controller
    from shimmy_env.evaluation import evaluate, named_grid

    grid = named_grid("tuning", env=ENV, passive_sweep=(200.0,))
    summ = evaluate(list(specs), grid, progress=progress, traces=False).summary_dict()["controllers"]
    out = {}
    for spec in specs:
        v, law = summ[spec], make_controller(spec)
        par = {k: f"{getattr(law, k):g}" if spec != REFERENCE else ""
               for k in ("deadband", "saturation", "speed_exponent", "ref_speed_kmh")}
        out[spec] = {"spec": spec, **par, "lco_free_rate": f"{v['suppression_rate']:.6g}",
                     "mean_effort": f"{v['mean_effort']:.6g}", "peak_hub_accel_g": f"{v['peak_hub_accel_g']:.6g}"}
    return out


def run(path: Path = DEFAULT, progress: bool = True) -> Path:
    """Evaluate the two sweeps and passive C_max on the realistic tuning grid; write the CSV."""
    first = _evaluate([REFERENCE, *sweep_specs()], progress)
    base = pick(list(first.values()))["least_effort_peak"]
    second = _evaluate(schedule_specs(base), progress)
    out = [*first.values(), *second.values()]
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(out)
    return path


def read_rows(path: Path = DEFAULT) -> list[dict[str, str]]:
    """The CSV rows, as written (strings)."""
    return read_csv_rows(path, COLUMNS)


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


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "run":
        ap = argparse.ArgumentParser(prog="python -m agents.ramp_tuning run")
        ap.add_argument("--csv", type=Path, default=DEFAULT)
        ap.add_argument("--no-progress", action="store_true")
        ns = ap.parse_args(args[1:])
        print(f"wrote {run(ns.csv, progress=not ns.no_progress)}")
        return 0
    ap = argparse.ArgumentParser(prog="python -m agents.ramp_tuning", description="Print the two picks from the CSV.")
    ap.add_argument("csv", nargs="?", type=Path, default=DEFAULT)
    ns = ap.parse_args(args)
    if not ns.csv.is_file():
        print(f"ramp_tuning: {str(ns.csv)!r} does not exist (write it with 'run')", file=sys.stderr)
        return 2
    try:
        for k, v in pick(read_rows(ns.csv)).items():
            print(f"{k}: {v}")
    except ValueError as e:
        print(f"ramp_tuning: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
