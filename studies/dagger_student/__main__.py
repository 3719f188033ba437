"""Tables, target ratios and the figure of the DAgger-student study (README.md).

Reads the ``--json`` output of one ``shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid
<grid>`` run per grid (the seeds' ``model.zip``, ``passive:200`` and the base ramp) and the laws'
rows of ``studies/residual_policy/results.csv`` (the same grids, seeds and law code; the two laws
evaluated again must equal them), writes ``results.csv`` (one row per grid and controller, with
the laws' front at its steady peak and its target ratio) and ``effort_vs_peak_heldout.png``, and
prints the rule's choice and the README's tables::

    python -m studies.dagger_student --tuning runs/dagger/eval_tuning.json \\
        --heldout runs/dagger/eval_heldout.json
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
from pathlib import Path
from typing import Any

from studies.residual_policy.__main__ import BASE, LAWS, front, report

HERE = Path(__file__).resolve().parent
LAW_ROWS = HERE.parent / "residual_policy" / "results.csv"
#: A seed's model path: .../dagger<anything>/<config variant>/seed<S>/model.zip
SEED_RE = re.compile(r"dagger[^/]*/(?P<variant>[^/]+)/seed(?P<seed>\d+)/model\.zip$")
#: The variants' names in the README (config dagger_<key>.yaml).
VARIANTS = {"mpc": "5x", "mpc_8x": "8x"}
FIELDS = ("grid", "controller", "kind", "variant", "seed", "lco_free_rate", "mean_effort", "peak_hub_accel_g",
          "rms_hub_accel_g", "front_effort", "front_law", "target_ratio")


def law_rows(grid: str) -> dict[str, dict[str, float]]:
    """The laws' metrics on ``grid`` from the residual study's results.csv."""
    with LAW_ROWS.open() as f:
        rows = [r for r in csv.DictReader(f) if r["grid"] == grid and r["controller"] in LAWS]
    out = {r["controller"]: {k: float(r[k]) for k in ("lco_free_rate", "mean_effort", "peak_hub_accel_g",
                                                       "rms_hub_accel_g")} for r in rows}
    missing = sorted(set(LAWS) - set(out))
    if missing:
        raise SystemExit(f"{LAW_ROWS}: no {grid} row for {missing[0]!r}")
    return out


def rows_of(grid: str, summary: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per law (residual study's rows) and per seed of an evaluate --json output; the laws
    evaluated again must equal their rows (to the CSV's 6 significant digits)."""
    laws = law_rows(grid)
    ctrl = summary["controllers"]
    for name in ("passive:200", BASE):
        s, ref = ctrl[name], laws[name]
        for k, col in (("suppression_rate", "lco_free_rate"), ("mean_effort", "mean_effort"),
                       ("peak_hub_accel_g", "peak_hub_accel_g")):
            if float(f"{float(s[k]):.6g}") != ref[col]:
                raise SystemExit(f"{grid}: {name} {k} = {s[k]} differs from the residual study's {ref[col]}")
    front_laws = {n: {"peak_hub_accel_g": v["peak_hub_accel_g"], "mean_effort": v["mean_effort"]}
                  for n, v in laws.items()}
    out = []
    for name, v in laws.items():
        f, law = front(front_laws, v["peak_hub_accel_g"])
        out.append({"grid": grid, "controller": name, "kind": "law", "variant": "", "seed": "", **v,
                    "front_effort": f, "front_law": law, "target_ratio": v["mean_effort"] / f})
    for name, s in ctrl.items():
        m = SEED_RE.search(name)
        if not m:
            continue
        peak, effort = float(s["peak_hub_accel_g"]), float(s["mean_effort"])
        f, law = front(front_laws, peak)
        run = f"runs/dagger/{m['variant']}/seed{m['seed']}/model.zip"  # the README's run folders
        out.append({"grid": grid, "controller": run, "kind": "dagger",
                    "variant": VARIANTS.get(m["variant"], m["variant"]), "seed": int(m["seed"]),
                    "lco_free_rate": float(s["suppression_rate"]), "mean_effort": effort, "peak_hub_accel_g": peak,
                    "rms_hub_accel_g": float(s["rms_hub_accel_g"]), "front_effort": f, "front_law": law,
                    "target_ratio": effort / f if f == f else math.nan})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tuning", type=Path, required=True, help="evaluate --json output on the tuning grid")
    ap.add_argument("--heldout", type=Path, required=True, help="evaluate --json output on the held-out grid")
    ap.add_argument("--out", type=Path, default=HERE, help="folder of results.csv and the figure")
    args = ap.parse_args()
    rows = [*rows_of("tuning", json.loads(args.tuning.read_text())),
            *rows_of("heldout", json.loads(args.heldout.read_text()))]
    # the residual study's rule and report, with this study's seeds (kind "dagger"): a variant
    # needs 3 seeds, a ratio below the whole front counts as 0, and peaks far above the laws' show
    report(rows, args.out, "dagger", FIELDS, figure_kw={"label": "DAgger", "zoom": False},
           choice_kw={"min_seeds": 3, "nan_ratio": 0.0, "nothing": "no student"},
           table_kw={"label": "DAgger", "nan_text": "below the front"})


if __name__ == "__main__":
    main()
