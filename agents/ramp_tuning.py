"""The ``ramp`` law's two rates, chosen on the realistic **tuning** grid.

``ramp:deadband=d,saturation=r`` (:class:`shimmy_env.control.RampController`) is swept over
``d`` in :data:`DEADBANDS` and ``r - d`` in :data:`WIDTHS` [rad/s] (90 laws) on
``named_grid("tuning", env="NLGShimmyRealistic-v0")`` (900 episodes, seed 100000), with passive
C_max as the reference.  Two laws are picked (:func:`pick`), by rules fixed before the sweep:

* ``least_effort``: the least mean effort with every episode LCO-free;
* ``least_effort_peak``: the same among the laws whose worst steady peak hub acceleration is
  no worse than passive C_max's on the grid.

Both are baselines of the realistic held-out table (``agents.realistic_results``); the held-out
grid plays no part in the choice.

``python -m agents.ramp_tuning run`` evaluates the sweep (about 1.5 min on one core) and writes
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
COLUMNS = ("spec", "deadband", "saturation", "lco_free_rate", "mean_effort", "peak_hub_accel_g")


def sweep_specs() -> list[str]:
    """The 90 swept ramp specs, deadband-major."""
    return [f"ramp:deadband={d:g},saturation={round(d + w, 6):g}" for d in DEADBANDS for w in WIDTHS]


def run(path: Path = DEFAULT, progress: bool = True) -> Path:
    """Evaluate the sweep and passive C_max on the realistic tuning grid; write the CSV."""
    from shimmy_env.evaluation import evaluate, named_grid

    grid = named_grid("tuning", env=ENV, passive_sweep=(200.0,))
    res = evaluate([REFERENCE, *sweep_specs()], grid, progress=progress, traces=False)
    summ = res.summary_dict()["controllers"]
    out = []
    for spec in [REFERENCE, *sweep_specs()]:
        v = summ[spec]
        d, r = ("", "") if spec == REFERENCE else (spec.split("deadband=")[1].split(",")[0],
                                                   spec.split("saturation=")[1])  # as swept
        out.append({"spec": spec, "deadband": d, "saturation": r, "lco_free_rate": f"{v['suppression_rate']:.6g}",
                    "mean_effort": f"{v['mean_effort']:.6g}", "peak_hub_accel_g": f"{v['peak_hub_accel_g']:.6g}"})
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(out)
    return path


def read_rows(path: Path = DEFAULT) -> list[dict[str, str]]:
    """The CSV rows, as written (strings)."""
    return read_csv_rows(path, COLUMNS)


def pick(rows: Sequence[dict[str, str]]) -> dict[str, str]:
    """``{"least_effort": spec, "least_effort_peak": spec}`` by the module's two rules."""
    ref = [r for r in rows if r["spec"] == REFERENCE]
    if len(ref) != 1:
        raise ValueError(f"the CSV needs exactly one {REFERENCE!r} row (the peak reference)")
    ref_peak = float(ref[0]["peak_hub_accel_g"])
    free = [r for r in rows if r["spec"] != REFERENCE and float(r["lco_free_rate"]) == 1.0]
    low_peak = [r for r in free if float(r["peak_hub_accel_g"]) <= ref_peak]
    if not free or not low_peak:
        raise ValueError("no swept law is LCO-free on every episode (with a peak <= passive C_max's)")
    eff = lambda r: float(r["mean_effort"])  # noqa: E731
    return {"least_effort": min(free, key=eff)["spec"], "least_effort_peak": min(low_peak, key=eff)["spec"]}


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
