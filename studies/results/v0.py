"""The README's results table, generated from an evaluation's ``summary.json``.

``python -m agents.readme_results [pretrained/eval/summary.json]`` prints the markdown block
that README.md shows between ``<!-- results-table -->`` markers (a test keeps them equal).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from agents import REPO

#: The shipped policy's evaluation summary (in the repository, not in the package).
DEFAULT = REPO / "pretrained" / "eval" / "summary.json"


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
