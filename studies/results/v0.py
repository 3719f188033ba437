"""The ``NLGShimmy-v0`` results tables, generated from the results data in ``docs/results/v0/``.

* :func:`results_table`: the default grid, from the shipped policy's evaluation ``summary.json``
  (``docs/results/v0.md``, ``<!-- results-table -->``);
* :func:`heldout_table`: the held-out grid, every controller and training seed, from
  ``heldout.csv`` (``<!-- v0-heldout -->``);
* :func:`summary_table`: the README's table, the shipped policy and its config's seeds next to
  passive C_max, the speed schedule and the best classical law (``<!-- v0-summary -->``).

``heldout.csv`` holds a row per controller of the held-out evaluations (``shimmy-env evaluate
--grid heldout``, 696 episodes): a baseline, the shipped policy or the policy shipped before it
(``group`` empty; the shipped one has ``shipped`` 1, the earlier one a label starting with
``ppo_default``) or one training seed of a config (``group`` = the config's name).  Columns: ``suppressed`` and
``episodes`` (counts), ``mean_effort`` [-], ``missed_vs_passive_max`` (episodes passive C_max
suppresses and the controller does not), ``peak_hub_accel_g`` (worst steady peak [g]).

``python -m studies.results.v0 [docs/results/v0/summary.json]`` prints the default-grid table;
``python -m studies.results.blocks`` rewrites every block (a test keeps them equal).
"""

from __future__ import annotations

import json
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from studies.common import REPO, read_csv_rows

#: The shipped policy's evaluation summary (in the repository, not in the package).
DEFAULT = REPO / "docs" / "results" / "v0" / "summary.json"
#: The held-out rows: the baselines, the shipped policy and the training seeds of the configs.
HELDOUT = REPO / "docs" / "results" / "v0" / "heldout.csv"
HELDOUT_COLUMNS = ("label", "group", "seed", "shipped", "suppressed", "episodes", "mean_effort",
                   "missed_vs_passive_max", "peak_hub_accel_g")
#: The shipped policy and the reference rows of the README's table.
SHIPPED, PASSIVE_MAX, SCHEDULED = "ppo_default", "passive:200", "scheduled"
#: The configs whose seeds the README's table shows: the shipped policy's, the packaged ``ppo``.
README_CONFIGS = ("ppo",)
#: How each config is named in the tables.
TITLES = {"ppo": "packaged `ppo` config (trained `ppo_default`)",
          "ppo_v7": "`ppo_v7` config (the packaged `ppo` before 2026-12-24, trained `ppo_default`)",
          "ppo_fs4_focus": "`ppo_fs4_focus` config",
          "ppo_fs4_focus_bounded": "`ppo_fs4_focus_bounded` config (the packaged `ppo` since 2026-12-24; "
                                   "these seeds trained before the block driver change)"}


def results_table(summary: dict[str, Any]) -> str:
    """Markdown table: suppression, effort and effort relative to the least passive damper."""
    lines = [
        "| controller | suppressed | mean effort C_Sh/C_max | least passive C_Sh with the same suppression set |"
        " effort / least passive | effort / per-episode least passive | episodes missed that C_max suppresses |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, c in summary["controllers"].items():
        shipped = name == "ppo_default" or name.endswith("ppo_default/model.zip")
        label = "ppo_default (learned)" if shipped else name
        lines.append(
            f"| `{label}` | {100 * c['suppression_rate']:.1f} % | {c['mean_effort']:.3f} | "
            f"{c['least_passive_c_sh']:g} | {c['effort_vs_least_passive']:.3f} | "
            f"{c['effort_vs_pointwise_least_passive']:.3f} | {c['missed_vs_passive_max']} |"
        )
    return "\n".join(lines)


def read_heldout(path: Path = HELDOUT) -> list[dict[str, str]]:
    """The held-out CSV's rows, as written (strings)."""
    return read_csv_rows(path, HELDOUT_COLUMNS)


def _rate(r: dict[str, str]) -> float:
    return 100.0 * int(r["suppressed"]) / int(r["episodes"])


def _groups(rows: Sequence[dict[str, str]]) -> dict[str, list[dict[str, str]]]:
    out: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        if r["group"]:
            out.setdefault(r["group"], []).append(r)
    return {g: sorted(rs, key=lambda r: int(r["seed"])) for g, rs in out.items()}


def _spread(rs: Sequence[dict[str, str]]) -> tuple[str, str, str, str]:
    """Mean (min-max) over seeds of the rate, the effort and the misses; the mean peak."""
    rates, effs = [_rate(r) for r in rs], [float(r["mean_effort"]) for r in rs]
    missed, peaks = [int(r["missed_vs_passive_max"]) for r in rs], [float(r["peak_hub_accel_g"]) for r in rs]
    return (f"{statistics.mean(rates):.1f} % ({min(rates):.1f}–{max(rates):.1f} %)",
            f"{statistics.mean(effs):.3f} ({min(effs):.3f}–{max(effs):.3f})",
            f"{statistics.mean(missed):.0f} ({min(missed)}–{max(missed)})", f"{statistics.mean(peaks):.3f}")


def _row(r: dict[str, str]) -> str:
    return (f"{_rate(r):.1f} % | {float(r['mean_effort']):.3f} | {r['missed_vs_passive_max']} | "
            f"{float(r['peak_hub_accel_g']):.3f}")


def heldout_table(rows: Sequence[dict[str, str]]) -> str:
    """Markdown: a line per baseline (and the shipped policy), then per config the mean
    (min–max) over its seeds and a line per seed."""
    lines = ["| controller | suppressed | mean effort C_Sh/C_max | episodes missed that C_max suppresses | "
             "peak hub accel [g] |", "|---|---|---|---|---|"]
    lines += [f"| `{r['label']}` | {_row(r)} |" for r in rows if not r["group"]]
    for g, rs in _groups(rows).items():
        lines.append(f"| {TITLES.get(g, f'`{g}` config')}, {len(rs)} seeds: mean (min–max) | "
                     + " | ".join(_spread(rs)) + " |")
        lines += [f"| seed {r['seed']} | {_row(r)} |" for r in rs]
    return "\n".join(lines)


def best_law(rows: Sequence[dict[str, str]]) -> dict[str, str]:
    """The classical law (a baseline, not passive, not a shipped policy of now or before) of least
    mean effort among those that suppress as many episodes as passive C_max."""
    ref = next(r for r in rows if r["label"] == PASSIVE_MAX)
    laws = [r for r in rows if not r["group"] and not r["label"].startswith((SHIPPED, "passive"))
            and r["suppressed"] == ref["suppressed"]]
    if not laws:
        raise ValueError("no classical law suppresses what passive C_max suppresses")
    return min(laws, key=lambda r: float(r["mean_effort"]))


def summary_table(rows: Sequence[dict[str, str]]) -> str:
    """Markdown for the README: passive C_max, the speed schedule, the best classical law, the
    shipped policy, then each config's mean (min–max) over its seeds (held-out grid)."""
    by = {r["label"]: r for r in rows}
    best = best_law(rows)
    lines = ["| held-out grid (696 episodes) | suppressed | mean effort C_Sh/C_max | missed that C_max suppresses | "
             "peak hub accel [g] |", "|---|---|---|---|---|"]
    for label, what in ((PASSIVE_MAX, "passive C_max"), (SCHEDULED, "speed-scheduled passive law"),
                        (best["label"], "best classical law"), (SHIPPED, "**shipped learned policy**")):
        lines.append(f"| `{label}` ({what}) | {_row(by[label])} |")
    for g, rs in _groups(rows).items():
        if g in README_CONFIGS:
            lines.append(f"| {TITLES.get(g, f'`{g}` config')}, {len(rs)} seeds: mean (min–max) | "
                         + " | ".join(_spread(rs)) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args and args[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    path = Path(args[0]) if args else DEFAULT
    if not path.is_file():
        print(f"readme_results: {str(path)!r} does not exist (an evaluation's summary.json)", file=sys.stderr)
        return 2
    print(results_table(json.loads(path.read_text())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
