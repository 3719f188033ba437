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

from studies.common import write_csv_rows
from studies.residual_policy.__main__ import BASE, LAWS, front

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


def _fmt(vals: list[float], pct: bool = False) -> str:
    f = (lambda v: f"{100 * v:.1f} %") if pct else (lambda v: "below the front" if v != v else f"{v:.3f}")
    if len(vals) == 1:
        return f(vals[0])
    mean = sum(vals) / len(vals)
    return f"{f(mean)} ({f(min(vals))}–{f(max(vals))})"


def variant_table(rows: list[dict[str, Any]], grid: str) -> list[str]:
    """Markdown rows: passive:200, the base law, then per variant mean (min-max) over seeds and each seed."""
    lines = ["| controller | LCO-free | mean effort | steady peak [g] | target ratio |", "|---|---|---|---|---|"]
    for r in rows:
        if r["grid"] == grid and r["controller"] in ("passive:200", BASE):
            lines.append(f"| `{r['controller']}` | {100 * r['lco_free_rate']:.1f} % | {r['mean_effort']:.3f} | "
                         f"{r['peak_hub_accel_g']:.3f} | {r['target_ratio']:.3f} |")
    for v in sorted({r["variant"] for r in rows if r["kind"] == "dagger"}):
        sel = sorted((r for r in rows if r["grid"] == grid and r["variant"] == v), key=lambda r: r["seed"])
        if not sel:
            continue
        lines.append(f"| **DAgger {v}**, {len(sel)} seeds: mean (min–max) | "
                     f"{_fmt([r['lco_free_rate'] for r in sel], pct=True)} | {_fmt([r['mean_effort'] for r in sel])} | "
                     f"{_fmt([r['peak_hub_accel_g'] for r in sel])} | {_fmt([r['target_ratio'] for r in sel])} |")
        for r in sel:
            lines.append(f"| seed {r['seed']} | {100 * r['lco_free_rate']:.1f} % | {r['mean_effort']:.3f} | "
                         f"{r['peak_hub_accel_g']:.3f} | {_fmt([r['target_ratio']])} |")
    return lines


def choice(rows: list[dict[str, Any]]) -> str:
    """The README's rule on the tuning grid (a ratio below the whole front, nan, counts as 0)."""
    tun = [r for r in rows if r["grid"] == "tuning"]
    passive = next(r for r in tun if r["controller"] == "passive:200")
    base = next(r for r in tun if r["controller"] == BASE)
    lines = [f"base law on the tuning grid: target ratio {base['target_ratio']:.3f}; passive:200 LCO-free "
             f"{100 * passive['lco_free_rate']:.1f} %"]
    best: tuple[float, str] | None = None
    for v in sorted({r["variant"] for r in tun if r["kind"] == "dagger"}):
        sel = [r for r in tun if r["variant"] == v]
        ok = len(sel) >= 3 and all(r["lco_free_rate"] >= passive["lco_free_rate"] for r in sel)
        ratio = sum(0.0 if r["target_ratio"] != r["target_ratio"] else r["target_ratio"] for r in sel) / len(sel)
        lines.append(f"{v}: {len(sel)} seeds, every seed LCO-free wherever passive C_max is: {ok}; "
                     f"mean target ratio {ratio:.3f}")
        if ok and (best is None or ratio < best[0]):
            best = (ratio, v)
    if best is None or not best[0] < base["target_ratio"]:
        lines.append("choice: no student (no qualifying variant's mean ratio is below the base law's)")
    else:
        sel = sorted((r for r in tun if r["variant"] == best[1]), key=lambda r: r["target_ratio"])
        lines.append(f"choice: {best[1]}; median seed by tuning-grid target ratio: {sel[len(sel) // 2]['seed']}")
    return "\n".join(lines)


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    """Effort against steady peak on the held-out grid: the laws, their front, the seeds."""
    import matplotlib.pyplot as plt

    from shimmy_env.plotstyle import save, series_colors

    held = [r for r in rows if r["grid"] == "heldout"]
    laws = sorted((r for r in held if r["kind"] == "law"), key=lambda r: r["peak_hub_accel_g"])
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    ax.scatter([r["peak_hub_accel_g"] for r in laws], [r["mean_effort"] for r in laws], marker="s", color="0.4",
               label="laws (tuned)", zorder=3)
    xs, ys, best = [], [], math.inf
    for r in laws:  # the front: least effort at a steady peak no higher than x
        best = min(best, r["mean_effort"])
        xs.append(r["peak_hub_accel_g"])
        ys.append(best)
    x_end = max(r["peak_hub_accel_g"] for r in held) * 1.1
    ax.step(xs + [x_end], ys + [ys[-1]], where="post", color="0.4", lw=1.0, label="laws' front")
    ax.step(xs + [x_end], [0.9 * y for y in ys + [ys[-1]]], where="post", color="0.4", lw=0.8, ls=":",
            label="0.9 x front (target)")
    variants = sorted({r["variant"] for r in held if r["kind"] == "dagger"})
    for c, v in zip(series_colors(len(variants) + 1), variants):
        sel = [r for r in held if r["variant"] == v]
        ax.scatter([r["peak_hub_accel_g"] for r in sel], [r["mean_effort"] for r in sel], color=c,
                   label=f"DAgger {v} (seeds)", zorder=4)
    base = next(r for r in held if r["controller"] == BASE)
    ax.annotate("base law", (base["peak_hub_accel_g"], base["mean_effort"]), textcoords="offset points",
                xytext=(6, 6), fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("steady peak hub acceleration [g] (log scale)")
    ax.set_ylabel("mean effort [-]")
    ax.set_title("NLGShimmyRealistic-v0, held-out grid")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tuning", type=Path, required=True, help="evaluate --json output on the tuning grid")
    ap.add_argument("--heldout", type=Path, required=True, help="evaluate --json output on the held-out grid")
    ap.add_argument("--out", type=Path, default=HERE, help="folder of results.csv and the figure")
    args = ap.parse_args()
    rows = [*rows_of("tuning", json.loads(args.tuning.read_text())),
            *rows_of("heldout", json.loads(args.heldout.read_text()))]
    write_csv_rows(args.out / "results.csv", FIELDS, rows)
    figure(rows, args.out / "effort_vs_peak_heldout.png")
    print(choice(rows))
    for g in ("tuning", "heldout"):
        print(f"\n{g}:")
        print("\n".join(variant_table(rows, g)))


if __name__ == "__main__":
    main()
