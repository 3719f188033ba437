"""Tables, target ratios and the figure of the residual-policy study (README.md).

Reads the ``--json`` output of one ``shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid
<grid>`` run per grid (every controller of the study, laws and seeds; the run directory
resumes, so a run of all of them after the first ones reuses their rows), writes
``results.csv`` (one row per grid and controller, with the laws' front at its steady peak and
its target ratio) and ``effort_vs_peak_heldout.png``, and prints the README's tables::

    python -m studies.residual_policy --tuning runs/residual/eval_tuning.json \\
        --heldout runs/residual/eval_heldout.json
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path
from typing import Any

from studies.common import write_csv_rows

HERE = Path(__file__).resolve().parent
#: The laws of the front: the law rows of the README's realistic held-out table, tuned parameters.
LAWS = (
    "passive:200", "scheduled", "onoff", "onoff:threshold=0.02", "onoff:threshold=0.02,speed_exponent=0.5",
    "onoff:threshold=0.022,speed_exponent=0.25",
    "onoff:threshold=0.02,speed_exponent=2,ref_speed_kmh=150,max_threshold=0.02", "clipped_kf",
    "ramp:deadband=0.02,saturation=0.035", "ramp:deadband=0.0175,saturation=0.0325",
    "ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200",
)
BASE = LAWS[-1]
SEED_RE = re.compile(r"runs/residual/(?P<variant>s[^/]+)/seed(?P<seed>\d+)/model\.zip$")
FIELDS = ("grid", "controller", "kind", "variant", "seed", "lco_free_rate", "mean_effort", "peak_hub_accel_g",
          "rms_hub_accel_g", "front_effort", "front_law", "target_ratio")


def front(laws: dict[str, dict[str, float]], peak: float) -> tuple[float, str]:
    """Least mean effort of the laws whose steady peak is <= ``peak`` [g] (nan, "" if none)."""
    best, name = math.nan, ""
    for n, s in laws.items():
        if s["peak_hub_accel_g"] <= peak and not (s["mean_effort"] >= best):
            best, name = s["mean_effort"], n
    return best, name


def rows_of(grid: str, summary: dict[str, Any], seed_re: re.Pattern[str] = SEED_RE,
            method: str = "residual") -> list[dict[str, Any]]:
    """One row per controller of an evaluate --json output (kind ``method`` for the study's
    seeds, the model paths ``seed_re`` matches with its ``variant`` and ``seed`` groups)."""
    ctrl = summary["controllers"]
    laws = {n: ctrl[n] for n in LAWS}
    out = []
    for name, s in ctrl.items():
        m = seed_re.search(name)
        kind = "law" if name in LAWS else (method if m else "learned")
        peak, effort = float(s["peak_hub_accel_g"]), float(s["mean_effort"])
        f, law = front(laws, peak)
        out.append({"grid": grid, "controller": name, "kind": kind, "variant": m["variant"] if m else "",
                    "seed": int(m["seed"]) if m else "", "lco_free_rate": float(s["suppression_rate"]),
                    "mean_effort": effort, "peak_hub_accel_g": peak, "rms_hub_accel_g": float(s["rms_hub_accel_g"]),
                    "front_effort": f, "front_law": law, "target_ratio": effort / f if f == f else math.nan})
    return out


def variant_table(rows: list[dict[str, Any]], grid: str, method: str = "residual", *, label: str | None = None,
                  nan_text: str = "nan") -> list[str]:
    """Markdown rows: per variant mean (min-max) over seeds, then each seed (the seeds of kind
    ``method``, named ``label``, default ``method``; an undefined ratio is written ``nan_text``)."""
    lines = ["| controller | LCO-free | mean effort | steady peak [g] | target ratio |", "|---|---|---|---|---|"]
    label = method if label is None else label

    def fmt(vals: list[float], pct: bool = False) -> str:
        f = (lambda v: f"{100 * v:.1f} %") if pct else (lambda v: nan_text if v != v else f"{v:.3f}")
        mean = sum(vals) / len(vals)
        return f"{f(mean)} ({f(min(vals))}–{f(max(vals))})" if len(vals) > 1 else f(mean)

    for r in rows:
        if r["grid"] == grid and r["kind"] != method and r["controller"] in (BASE, "passive:200", "ppo_realistic"):
            lines.append(f"| `{r['controller']}` | {100 * r['lco_free_rate']:.1f} % | {r['mean_effort']:.3f} | "
                         f"{r['peak_hub_accel_g']:.3f} | {r['target_ratio']:.3f} |")
    for v in sorted({r["variant"] for r in rows if r["kind"] == method}):
        sel = sorted((r for r in rows if r["grid"] == grid and r["kind"] == method and r["variant"] == v),
                     key=lambda r: r["seed"])
        if not sel:
            continue
        lines.append(f"| **{label} {v}**, {len(sel)} seeds: mean (min–max) | "
                     f"{fmt([r['lco_free_rate'] for r in sel], pct=True)} | {fmt([r['mean_effort'] for r in sel])} | "
                     f"{fmt([r['peak_hub_accel_g'] for r in sel])} | {fmt([r['target_ratio'] for r in sel])} |")
        for r in sel:
            lines.append(f"| seed {r['seed']} | {100 * r['lco_free_rate']:.1f} % | {r['mean_effort']:.3f} | "
                         f"{r['peak_hub_accel_g']:.3f} | {fmt([r['target_ratio']])} |")
    return lines


def choice(rows: list[dict[str, Any]], method: str = "residual", *, min_seeds: int = 1,
           nan_ratio: float = math.nan, nothing: str | None = None) -> str:
    """The README's rule on the tuning grid (the seeds of kind ``method``): a variant qualifies
    with at least ``min_seeds`` seeds, each LCO-free wherever passive C_max is; an undefined
    ratio (below the whole front) counts as ``nan_ratio``; ``nothing`` names the no-choice
    outcome (default ``no <method>``)."""
    tun = [r for r in rows if r["grid"] == "tuning"]
    passive = next(r for r in tun if r["controller"] == "passive:200")
    base = next(r for r in tun if r["controller"] == BASE)
    lines = [f"base law on the tuning grid: target ratio {base['target_ratio']:.3f}; passive:200 LCO-free "
             f"{100 * passive['lco_free_rate']:.1f} %"]
    best: tuple[float, str] | None = None
    for v in sorted({r["variant"] for r in tun if r["kind"] == method}):
        sel = [r for r in tun if r["kind"] == method and r["variant"] == v]
        ok = len(sel) >= min_seeds and all(r["lco_free_rate"] >= passive["lco_free_rate"] for r in sel)
        ratio = sum(nan_ratio if r["target_ratio"] != r["target_ratio"] else r["target_ratio"] for r in sel) / len(sel)
        lines.append(f"{v}: {len(sel)} seeds, every seed LCO-free wherever passive C_max is: {ok}; "
                     f"mean target ratio {ratio:.3f}")
        if ok and (best is None or ratio < best[0]):
            best = (ratio, v)
    if best is None or not best[0] < base["target_ratio"]:
        lines.append(f"choice: {nothing or 'no ' + method} "
                     "(no qualifying variant's mean ratio is below the base law's)")
    else:
        sel = sorted((r for r in tun if r["kind"] == method and r["variant"] == best[1]),
                     key=lambda r: r["target_ratio"])
        lines.append(f"choice: {best[1]}; median seed by tuning-grid target ratio: {sel[len(sel) // 2]['seed']}")
    return "\n".join(lines)


def figure(rows: list[dict[str, Any]], path: Path, method: str = "residual", *, label: str | None = None,
           zoom: bool = True) -> None:
    """Effort against steady peak on the held-out grid: the laws, their front, the seeds (of kind
    ``method``, named ``label``). ``zoom``: the axes of the laws' region (efforts 0.35-0.56,
    peaks to 2 g, the laws above it listed below); otherwise every point, peaks to 1.1 x the
    largest."""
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
    label = method if label is None else label
    peak_max = max(r["peak_hub_accel_g"] for r in held)
    x_end = peak_max + 0.05 if zoom else 1.1 * peak_max
    ax.step(xs + [x_end], ys + [ys[-1]], where="post", color="0.4", lw=1.0, label="laws' front")
    ax.step(xs + [x_end], [0.9 * y for y in ys + [ys[-1]]], where="post", color="0.4", lw=0.8, ls=":",
            label="0.9 x front (target)")
    variants = sorted({r["variant"] for r in held if r["kind"] == method})
    for c, v in zip(series_colors(len(variants) + 1), variants):
        sel = [r for r in held if r["kind"] == method and r["variant"] == v]
        ax.scatter([r["peak_hub_accel_g"] for r in sel], [r["mean_effort"] for r in sel], color=c,
                   label=f"{label} {v} (seeds)", zorder=4)
    for r in held:
        if r["kind"] == "learned":
            ax.scatter([r["peak_hub_accel_g"]], [r["mean_effort"]], marker="^", color="k", label=r["controller"],
                       zorder=4)
    base = next(r for r in held if r["controller"] == BASE)
    ax.annotate("base law", (base["peak_hub_accel_g"], base["mean_effort"]), textcoords="offset points",
                xytext=(6, 6), fontsize=8)
    y_hi = 0.56
    above = [f"{r['controller']} {r['mean_effort']:.3f} at {r['peak_hub_accel_g']:.3f} g" for r in laws
             if zoom and r["mean_effort"] > y_hi]
    ax.set_xscale("log")
    if zoom:
        ax.set_ylim(0.35, y_hi)
        ax.set_xticks([0.35, 0.4, 0.5, 0.6, 0.8, 1.0, 1.5, 2.0])
        ax.set_xticklabels(["0.35", "0.4", "0.5", "0.6", "0.8", "1", "1.5", "2"])
    ax.set_xlabel("steady peak hub acceleration [g] (log scale)")
    ax.set_ylabel("mean effort [-]")
    ax.set_title("NLGShimmyRealistic-v0, held-out grid")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout(rect=(0.0, 0.04, 1.0, 1.0) if zoom else None)
    if above:
        fig.text(0.01, 0.01, "above the axes: " + "; ".join(above), fontsize=7)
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
    report(rows, args.out)


def report(rows: list[dict[str, Any]], out: Path, method: str = "residual", fields: tuple[str, ...] = FIELDS, *,
           figure_kw: dict[str, Any] | None = None, choice_kw: dict[str, Any] | None = None,
           table_kw: dict[str, Any] | None = None) -> None:
    """What a study of this rule writes and prints from its rows: ``results.csv``, the held-out
    figure, the rule's choice and the per-grid tables (the keyword dicts go to :func:`figure`,
    :func:`choice` and :func:`variant_table`). The DAgger and Lagrangian studies call it too."""
    write_csv_rows(out / "results.csv", fields, rows)
    figure(rows, out / "effort_vs_peak_heldout.png", method, **(figure_kw or {}))
    print(choice(rows, method, **(choice_kw or {})))
    for g in ("tuning", "heldout"):
        print(f"\n{g}:")
        print("\n".join(variant_table(rows, g, method, **(table_kw or {}))))


if __name__ == "__main__":
    main()
