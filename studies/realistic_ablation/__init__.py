"""The realistic-track ablation: the study's table and figure from ``studies/realistic_ablation/summary.csv``.

Each row of the CSV is one controller scored on the realistic *tuning* grid
(``shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid tuning``, 900 episodes, seed
100000): the baselines, the packaged ``ppo_realistic`` config and every variant of
``studies/realistic_ablation/configs/`` per training seed (a row per ``(config, seed)``; columns
``lco_free_rate`` [-], ``mean_effort`` [-], ``peak_hub_accel_g`` (worst steady, [g]),
``rms_hub_accel_g`` [g], ``env_steps``, ``wall_time_s`` of the training run [s]).

``python -m studies.realistic_ablation [CSV] [--plot PNG]`` prints the markdown block that
``studies/realistic_rounds/README.md`` shows between ``<!-- realistic-ablation -->`` markers (a test
keeps them equal) and, with ``--plot``, draws effort against LCO-free rate per seed.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from studies.common import read_csv_rows

DEFAULT = Path(__file__).resolve().parent / "summary.csv"
FIGURE = Path(__file__).resolve().parent / "ablation.png"


def read_rows(path: Path = DEFAULT) -> list[dict[str, str]]:
    """The CSV rows, as written (strings)."""
    return read_csv_rows(path, ("config", "kind", "seed", "lco_free_rate", "mean_effort", "peak_hub_accel_g"),
                         exact=False)


def _by_config(rows: Sequence[dict[str, str]]) -> dict[str, list[dict[str, str]]]:
    out: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        if r["kind"] == "policy":
            out.setdefault(r["config"], []).append(r)
    for v in out.values():
        v.sort(key=lambda r: int(r["seed"]))
    return out


def _peak(v: float) -> str:
    return f"{v:.2f}" if v < 10 else f"{v:.0f}"


def ablation_table(rows: Sequence[dict[str, str]]) -> str:
    """Markdown: a line per baseline, then per config its seeds' LCO-free rate, effort and peak."""
    lines = ["| controller / config (`studies/realistic_ablation/configs/`) | seeds | LCO-free per seed | "
             "mean effort per seed (mean) | steady peak hub accel per seed [g] |", "|---|---|---|---|---|"]
    for r in rows:
        if r["kind"] == "baseline":
            lines.append(f"| `{r['config']}` | – | {100 * float(r['lco_free_rate']):.1f} % | "
                         f"{float(r['mean_effort']):.3f} | {_peak(float(r['peak_hub_accel_g']))} |")
    for cfg, rs in _by_config(rows).items():
        lco = " / ".join(f"{100 * float(r['lco_free_rate']):.1f}" for r in rs)
        eff = [float(r["mean_effort"]) for r in rs]
        effs = " / ".join(f"{e:.3f}" for e in eff) + (f" ({sum(eff) / len(eff):.3f})" if len(eff) > 1 else "")
        peak = " / ".join(_peak(float(r["peak_hub_accel_g"])) for r in rs)
        name = f"**`{cfg}`** (shipped)" if cfg == "ppo_realistic" else f"`{cfg}`"
        lines.append(f"| {name} | {', '.join(r['seed'] for r in rs)} | {lco} % | {effs} | {peak} |")
    return "\n".join(lines)


def plot_ablation(rows: Sequence[dict[str, str]], path: Path = FIGURE) -> Path:
    """Two panels, a point per (config, seed): mean effort against the LCO-free rate (left) and
    against the worst steady peak hub acceleration (right, log scale, passive C_max's peak
    dashed); baselines in black, one marker each; the legend below both."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12.0, 9.0), gridspec_kw={"bottom": 0.43, "wspace": 0.22})
    y_floor = 91.5  # rates below are drawn on the floor, with their value
    base_markers = "*PXdh8sp"  # baselines: black, one marker each, named in the legend (they sit close)
    for j, r in enumerate(rr for rr in rows if rr["kind"] == "baseline"):
        x, y = float(r["mean_effort"]), 100 * float(r["lco_free_rate"])
        style = dict(color="k", mfc="none" if j % 2 else "k", ms=11, linestyle="none", zorder=5)
        ax.plot(x, y, base_markers[j % len(base_markers)], label=f"baseline {r['config']}", **style)
        ax2.plot(x, float(r["peak_hub_accel_g"]), base_markers[j % len(base_markers)], **style)
        if r["config"] == "passive:200":
            ax2.axhline(float(r["peak_hub_accel_g"]), color="k", ls="--", lw=0.8, zorder=1)
    floor: list[tuple[float, float]] = []  # (effort, rate) of the points drawn on the floor
    cmap = plt.get_cmap("tab20")
    markers = "os^vD<>ph"
    for i, (cfg, rs) in enumerate(_by_config(rows).items()):
        xs = [float(r["mean_effort"]) for r in rs]
        ys = [100 * float(r["lco_free_rate"]) for r in rs]
        peaks = [min(float(r["peak_hub_accel_g"]), 1e3) for r in rs]
        shipped = cfg == "ppo_realistic"
        style_p: dict[str, Any] = (dict(ms=11, mfc="gold", mec="k", color="k") if shipped
                                   else dict(ms=7, color=cmap(i % 20)))
        marker = "o" if shipped else markers[i % len(markers)]
        ax.plot(xs, [max(y, y_floor) for y in ys], marker, linestyle="none",
                label=f"{cfg} (shipped)" if shipped else cfg, zorder=4 if shipped else 2, **style_p)
        ax2.plot(xs, peaks, marker, linestyle="none", zorder=4 if shipped else 2, **style_p)
        for x, y in zip(xs, ys):
            if y < y_floor:
                floor.append((x, y))
    for k, (x, y) in enumerate(sorted(floor)):  # staggered in effort order, so neighbours stay readable
        ax.annotate(f"{y:.1f} %", (x, y_floor), textcoords="offset points", xytext=(4, 4 + 9 * (k % 4)), fontsize=7)
    ax.set_xlabel("mean effort C_Sh / C_max [-] (lower is better)")
    ax.set_ylabel("LCO-free episodes [%]")
    ax.set_ylim(y_floor - 0.3, 100.6)
    ax2.set_xlabel("mean effort C_Sh / C_max [-] (lower is better)")
    ax2.set_ylabel("worst steady peak hub accel [g] (dashed: passive C_max)")
    ax2.set_yscale("log")
    for a in (ax, ax2):
        a.grid(alpha=0.3)
    fig.legend(*ax.get_legend_handles_labels(), fontsize=7, ncol=3, loc="lower center", frameon=False)
    fig.suptitle("Realistic track, tuning grid (900 episodes): a point per training seed", fontsize=11, y=0.97)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    plot = None
    if "--plot" in args:
        i = args.index("--plot")
        if i + 1 >= len(args):
            print("realistic_ablation: --plot needs a PNG path", file=sys.stderr)
            return 2
        plot = Path(args[i + 1])
        del args[i:i + 2]
    path = Path(args[0]) if args else DEFAULT
    if not path.is_file():
        print(f"realistic_ablation: {str(path)!r} does not exist (the ablation's summary.csv)", file=sys.stderr)
        return 2
    rows = read_rows(path)
    print(ablation_table(rows))
    if plot is not None:
        print(f"figure: {plot_ablation(rows, plot)}", file=sys.stderr)
    return 0

