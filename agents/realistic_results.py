"""The README's realistic held-out results table, from ``pretrained/realistic_heldout/summary.csv``.

Each row of the CSV is one controller scored on the realistic *held-out* grid
(``shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid heldout``: 696 episodes, seed
200001, the passive sweep of 21 dampers over the same episodes), copied from that run's
``summary.json``: a baseline law (``group`` empty) or one training seed of a config
(``group`` = the config's name, ``title`` its label in the table, ``shipped`` 1 for the seed
shipped as ``shimmy_env/policies/ppo_realistic``).  ``measures`` says what the controller
measures.  Columns: ``lco_free_rate``, ``mean_effort``, ``effort_vs_least_passive`` [-],
``least_passive_c_sh`` [N m s/rad], ``rms_hub_accel_g`` and ``peak_hub_accel_g`` (worst
steady, [g]).

``python -m agents.realistic_results [CSV]`` prints the markdown block that README.md shows
between ``<!-- realistic-heldout -->`` markers (a test keeps them equal): a line per baseline,
then per config the mean (min–max) over its seeds and a line per seed.
"""

from __future__ import annotations

import statistics
import sys
from collections.abc import Sequence
from pathlib import Path

from agents import REPO, read_csv_rows

DEFAULT = REPO / "pretrained" / "realistic_heldout" / "summary.csv"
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


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args and args[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    path = Path(args[0]) if args else DEFAULT
    if not path.is_file():
        print(f"realistic_results: {str(path)!r} does not exist", file=sys.stderr)
        return 2
    print(results_table(read_rows(path)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
