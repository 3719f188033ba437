"""The README's realistic held-out results table, from ``docs/results/realistic/summary.csv``.

Each row of the CSV is one controller scored on the realistic *held-out* grid
(``shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid heldout``: 696 episodes, seed
200001, the passive sweep of 21 dampers over the same episodes), copied from that run's
``summary.json``: a baseline law (``group`` empty) or one training seed of a config
(``group`` = the config's name, ``title`` its label in the table, ``shipped`` 1 for the seed
shipped as ``shimmy_env/policies/ppo_realistic``).  ``measures`` says what the controller
measures.  Columns: ``lco_free_rate``, ``mean_effort``, ``effort_vs_least_passive`` [-],
``least_passive_c_sh`` [N m s/rad], ``rms_hub_accel_g`` and ``peak_hub_accel_g`` (worst
steady, [g]).

``python -m studies.results.realistic [CSV] [--targets] [--plot PNG]`` prints the markdown block
that README.md shows between ``<!-- realistic-heldout -->`` markers (a test keeps them equal): a
line per baseline, then per config the mean (min–max) over its seeds and a line per seed.
``--targets`` prints instead the block between ``<!-- realistic-targets -->`` markers: each
seed against the issue's four held-out targets (:func:`targets_table`); ``--variants`` the block
between ``<!-- realistic-variants -->`` markers from ``variants.csv`` (:func:`variant_table`: the
held-out grid with env arguments no controller was trained or tuned with, such as a measurement
delay or an MR coefficient-current curve; models run with ``--allow-env-mismatch``).  ``--plot`` draws every
row's mean effort against its steady peak with the targets' corner (:func:`plot_front`).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path

from studies.common import REPO, read_csv_rows

DEFAULT = REPO / "docs" / "results" / "realistic" / "summary.csv"
FIGURE = REPO / "docs" / "results" / "realistic" / "front.png"
VARIANTS = REPO / "docs" / "results" / "realistic" / "variants.csv"
VARIANT_COLUMNS = ("controller", "variant", "env_kwargs", "lco_free_rate", "mean_effort", "rms_hub_accel_g",
                   "peak_hub_accel_g")
#: The passive C_max row, the reference of the LCO-free and the peak targets.
REFERENCE = "passive:200"
#: The law the README recommends on this track (a test checks it beats every seed of the
#: shipped config on effort and on peak): the speed-scheduled ramp (measures θ̇ and V).
RECOMMENDED = "ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200"
#: The shipped config's group.
SHIPPED_GROUP = "ppo_realistic"
#: The issue's held-out targets: effort <= 0.6 x the least passive damper's with the same
#: suppression, and >= 10 % below every baseline of equal suppression.
LEAST_PASSIVE_FACTOR = 0.6
BASELINE_FACTOR = 0.9
COLUMNS = ("label", "group", "title", "seed", "shipped", "measures", "lco_free_rate", "mean_effort",
           "least_passive_c_sh", "effort_vs_least_passive", "rms_hub_accel_g", "peak_hub_accel_g")
#: (column, format, scale, unit) of the table's metric columns, in order
METRICS = (("lco_free_rate", "{:.1f}", 100.0, " %"), ("mean_effort", "{:.3f}", 1.0, ""),
           ("least_passive_c_sh", "{:.0f}", 1.0, ""), ("effort_vs_least_passive", "{:.3f}", 1.0, ""),
           ("rms_hub_accel_g", "{:.3f}", 1.0, ""), ("peak_hub_accel_g", "{:.3f}", 1.0, ""))


def read_rows(path: Path = DEFAULT) -> list[dict[str, str]]:
    """The CSV rows, as written (strings)."""
    return read_csv_rows(path, COLUMNS)


def _cell(r: dict[str, str], col: str, fmt: str, scale: float, unit: str) -> str:
    return fmt.format(scale * float(r[col])) + unit


def results_table(rows: Sequence[dict[str, str]]) -> str:
    """Markdown: baselines, then per config its mean (min-max) over seeds and its seeds."""
    lines = ["| controller | measures | LCO-free | mean effort | least passive C_Sh, same suppression | "
             "effort / least passive | rms hub accel [g] | steady peak hub accel [g] |",
             "|---|---|---|---|---|---|---|---|"]
    groups: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        if not r["group"]:
            cells = " | ".join(_cell(r, *m) for m in METRICS)
            lines.append(f"| `{r['label']}` | {r['measures']} | {cells} |")
        else:
            groups.setdefault(r["group"], []).append(r)
    for rs in groups.values():
        rs = sorted(rs, key=lambda r: int(r["seed"]))
        stats = []
        for col, fmt, scale, unit in METRICS:
            xs = [scale * float(r[col]) for r in rs]
            stats.append(f"{fmt.format(statistics.mean(xs))}{unit} ({fmt.format(min(xs))}{unit}–"
                         f"{fmt.format(max(xs))}{unit})")
        lines.append(f"| {rs[0]['title']}, {len(rs)} seeds: mean (min–max) | {rs[0]['measures']} | "
                     + " | ".join(stats) + " |")
        for r in rs:
            tag = " (shipped)" if r["shipped"] == "1" else ""
            lines.append(f"| seed {r['seed']}{tag} |  | " + " | ".join(_cell(r, *m) for m in METRICS) + " |")
    return "\n".join(lines)


def _reference(rows: Sequence[dict[str, str]]) -> dict[str, str]:
    ref = [r for r in rows if r["label"] == REFERENCE]
    if len(ref) != 1:
        raise ValueError(f"the CSV needs exactly one {REFERENCE!r} row (passive C_max, the targets' reference)")
    return ref[0]


def best_baseline(rows: Sequence[dict[str, str]], lco_free_rate: float) -> dict[str, str]:
    """The baseline law (``group`` empty) of least mean effort among those whose LCO-free rate
    equals ``lco_free_rate`` ("each baseline of equal suppression": the binding one)."""
    same = [r for r in rows if not r["group"] and float(r["lco_free_rate"]) == lco_free_rate]
    if not same:
        raise ValueError(f"no baseline has the LCO-free rate {lco_free_rate:g}")
    return min(same, key=lambda r: float(r["mean_effort"]))


def summary_table(rows: Sequence[dict[str, str]]) -> str:
    """Markdown for the README: passive C_max, the speed schedule, the least-effort law of equal
    suppression, the recommended law (:data:`RECOMMENDED`), then the shipped config's mean
    (min–max) over its seeds and the shipped seed (held-out grid)."""
    by = {r["label"]: r for r in rows}
    ref = _reference(rows)
    best = best_baseline(rows, float(ref["lco_free_rate"]))
    cols = (METRICS[0], METRICS[1], METRICS[5])
    lines = ["| realistic held-out grid (696 episodes) | measures | LCO-free | mean effort C_Sh/C_max | "
             "worst steady peak hub accel [g] |", "|---|---|---|---|---|"]
    for label, what in ((REFERENCE, "passive C_max"), ("scheduled", "speed-scheduled passive law"),
                        (best["label"], "least-effort law"), (RECOMMENDED, "**recommended**: speed-scheduled ramp")):
        r = by[label]
        lines.append(f"| `{label}` ({what}) | {r['measures']} | " + " | ".join(_cell(r, *m) for m in cols) + " |")
    rs = sorted((r for r in rows if r["group"] == SHIPPED_GROUP), key=lambda r: int(r["seed"]))
    stats = []
    for col, fmt, scale, unit in cols:
        xs = [scale * float(r[col]) for r in rs]
        stats.append(f"{fmt.format(statistics.mean(xs))}{unit} ({fmt.format(min(xs))}–{fmt.format(max(xs))}{unit})")
    lines.append(f"| `{SHIPPED_GROUP}` config, {len(rs)} seeds: mean (min–max) | {rs[0]['measures']} | "
                 + " | ".join(stats) + " |")
    for r in rs:
        if r["shipped"] == "1":
            lines.append(f"| seed {r['seed']}, shipped as `ppo_realistic` | | "
                         + " | ".join(_cell(r, *m) for m in cols) + " |")
    return "\n".join(lines)


def _verdict(ok: bool) -> str:
    return "met" if ok else "**missed**"


def targets_table(rows: Sequence[dict[str, str]]) -> str:
    """Markdown: each learned seed against the issue's four held-out targets.

    * LCO-free wherever passive C_max is: the seed's LCO-free rate >= C_max's (with both at
      100 % this is the per-episode statement);
    * effort / least passive with the same suppression <= :data:`LEAST_PASSIVE_FACTOR`;
    * effort / the least-effort baseline of equal suppression <= :data:`BASELINE_FACTOR`;
    * worst steady peak hub acceleration / passive C_max's <= 1.
    """
    ref = _reference(rows)
    ref_rate, ref_peak = float(ref["lco_free_rate"]), float(ref["peak_hub_accel_g"])
    order = list(dict.fromkeys(r["group"] for r in rows if r["group"]))  # configs in CSV order
    seeds = sorted((r for r in rows if r["group"]), key=lambda r: (order.index(r["group"]), int(r["seed"])))
    bases = {r["label"]: best_baseline(rows, float(r["lco_free_rate"])) for r in seeds}
    same = {b["label"] for b in bases.values()}
    one = next(iter(bases.values())) if len(same) == 1 else None  # one binding baseline: named once
    of = f" (`{one['label']}`, {float(one['mean_effort']):.3f})" if one else ""
    lines = [f"| config, seed | LCO-free vs passive C_max's {100 * ref_rate:.1f} % | effort / least passive "
             f"(target <= {LEAST_PASSIVE_FACTOR:g}) | effort / least-effort baseline of equal suppression{of} "
             f"(target <= {BASELINE_FACTOR:g}) | steady peak / passive C_max's {ref_peak:.3f} g (target <= 1) |",
             "|---|---|---|---|---|"]
    for r in seeds:
        rate, eff = float(r["lco_free_rate"]), float(r["mean_effort"])
        lp = float(r["effort_vs_least_passive"])
        base = bases[r["label"]]
        vs_base = eff / float(base["mean_effort"])
        which = "" if one else f" of `{base['label']}`'s {float(base['mean_effort']):.3f}"
        peak = float(r["peak_hub_accel_g"]) / ref_peak
        tag = " (shipped)" if r["shipped"] == "1" else ""
        lines.append(f"| `{r['group']}` seed {r['seed']}{tag} | {100 * rate:.1f} %: {_verdict(rate >= ref_rate)} | "
                     f"{lp:.3f}: {_verdict(lp <= LEAST_PASSIVE_FACTOR)} | "
                     f"{vs_base:.3f}{which}: {_verdict(vs_base <= BASELINE_FACTOR)} | "
                     f"{peak:.3f}: {_verdict(peak <= 1.0)} |")
    return "\n".join(lines)


def variant_table(rows: Sequence[dict[str, str]]) -> str:
    """Markdown: a line per controller, per env variant (CSV order) its LCO-free rate, mean
    effort and steady peak; the header names each variant's env arguments."""
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    kwargs = {r["variant"]: r["env_kwargs"] for r in rows}
    by: dict[str, dict[str, dict[str, str]]] = {}
    for r in rows:
        by.setdefault(r["controller"], {})[r["variant"]] = r
    head = " | ".join(f"{v} (`{kwargs[v]}`): LCO-free / effort / peak [g]" for v in variants)
    lines = [f"| controller | {head} |", "|---|" + "---|" * len(variants)]
    for name, per in by.items():
        if set(per) != set(variants):
            raise ValueError(f"{name!r} lacks a row for some of the variants {variants}")
        cells = " | ".join(f"{100 * float(per[v]['lco_free_rate']):.1f} % / {float(per[v]['mean_effort']):.3f} / "
                           f"{float(per[v]['peak_hub_accel_g']):.3f}" for v in variants)
        lines.append(f"| `{name}` | {cells} |")
    return "\n".join(lines)


def plot_front(rows: Sequence[dict[str, str]], path: Path = FIGURE) -> Path:
    """Mean effort (x) against worst steady peak hub acceleration (y), a marker per baseline
    law (labelled) and per learned seed (a colour per config); the shaded corner is where a
    seed meets both the baseline-effort and the peak target (for 100 % LCO-free rows)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shimmy_env.plotstyle import save, series_colors

    ref = _reference(rows)
    ref_peak = float(ref["peak_hub_accel_g"])
    base = best_baseline(rows, float(ref["lco_free_rate"]))
    x_max = BASELINE_FACTOR * float(base["mean_effort"])
    laws = [r for r in rows if not r["group"]]
    groups = list(dict.fromkeys(r["group"] for r in rows if r["group"]))
    colours = series_colors(len(laws) + len(groups))
    fig, ax = plt.subplots(figsize=(13.0, 6.5))
    ax.axhline(ref_peak, color="k", lw=1.0, ls=":")
    ax.axvline(x_max, color="k", lw=1.0, ls=":")
    ax.fill_between([0.0, x_max], 0.0, ref_peak, color="#4daf4a", alpha=0.15,
                    label=f"targets: effort <= {BASELINE_FACTOR:g} x the least-effort law's, peak <= C_max's")
    for r, colour in zip(laws, colours, strict=False):
        ax.plot(float(r["mean_effort"]), float(r["peak_hub_accel_g"]), "s", color=colour, ms=8,
                mec="k", mew=0.5, label=f"law: {r['label']}")
    for g, colour in zip(groups, colours[len(laws):], strict=False):
        rs = [r for r in rows if r["group"] == g]
        ax.plot([float(r["mean_effort"]) for r in rs], [float(r["peak_hub_accel_g"]) for r in rs], "o",
                color=colour, ms=9, mec="k", mew=0.5, label=f"learned: {g} (a seed each)")
        for r in rs:
            if r["shipped"] == "1":
                ax.plot(float(r["mean_effort"]), float(r["peak_hub_accel_g"]), "*", color="k", ms=14,
                        label=f"learned: {g} seed {r['seed']}, shipped")
    peaks = [float(r["peak_hub_accel_g"]) for r in rows]
    ax.set_xlim(0.3, 1.03)
    ax.set_ylim(min(0.3, 0.9 * min(peaks)), 1.08 * max(peaks))
    ax.set_xlabel("mean effort (mean C_Sh / C_max) [-]")
    ax.set_ylabel("worst steady peak hub acceleration [g]")
    ax.set_title("Realistic held-out grid (696 episodes): mean effort against worst steady peak")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    save(fig, path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.results.realistic",
                                 description="Print the README's realistic held-out block (and draw the front).")
    ap.add_argument("csv", nargs="?", type=Path, default=DEFAULT)
    ap.add_argument("--targets", action="store_true", help="print the targets block instead of the results block")
    ap.add_argument("--variants", action="store_true",
                    help="print the env-variants block (from variants.csv)")
    ap.add_argument("--plot", type=Path, default=None, help="also draw effort against steady peak to PNG")
    ns = ap.parse_args(sys.argv[1:] if argv is None else argv)
    if not ns.csv.is_file():
        print(f"realistic_results: {str(ns.csv)!r} does not exist", file=sys.stderr)
        return 2
    rows = read_rows(ns.csv)
    try:
        if ns.variants:
            print(variant_table(read_csv_rows(VARIANTS, VARIANT_COLUMNS)))
        else:
            print(targets_table(rows) if ns.targets else results_table(rows))
        if ns.plot is not None:
            print(f"wrote {plot_front(rows, ns.plot)}", file=sys.stderr)
    except ValueError as e:
        print(f"realistic_results: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
