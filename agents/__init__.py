"""Repository scripts around :mod:`shimmy_env` (not installed with the package).

* ``python -m agents.train``: training (:mod:`shimmy_env.train`);
* ``python -m agents.evaluate``: trained models next to every baseline;
* ``python -m agents.analyze_policy``: what a trained policy does;
* ``python -m agents.readme_results``: the README's results table from ``pretrained/eval``.
* ``python -m agents.realistic_ablation``: the realistic-track ablation table and figure;
* ``python -m agents.training_reward``: controllers scored by a config's own training reward;
* ``python -m agents.free_play_diagnostic``: PPO with and without the free play observed;
* ``python -m agents.realistic_results``: the README's realistic held-out table, targets and
  effort-peak figure;
* ``python -m agents.ramp_tuning``: the ``ramp`` law's rates, chosen on the realistic tuning grid;
* ``python -m agents.law_families``: damper laws of other forms than the ramp, on the tuning grid;
* ``python -m agents.cem_law``: a sensor law found by the cross-entropy method on the true objective;
* ``python -m agents.excitation_replicates``: the held-out peak comparison over excitation seeds.

Run them from the checkout (``python -m`` puts the current directory on the path).
"""

import csv
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path

#: The repository checkout that holds these scripts (``pretrained/``, ``configs/``, ``README.md``).
REPO = Path(__file__).resolve().parent.parent

__all__ = ["REPO", "read_csv_rows", "write_csv_rows"]


def read_csv_rows(path: Path, columns: Collection[str], *, exact: bool = True) -> list[dict[str, str]]:
    """The rows of a results CSV, as written (strings); ValueError unless it has rows and its
    columns are ``columns`` (``exact``) or include them."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    have = set(rows[0]) if rows else set()
    if not rows or (have != set(columns) if exact else not set(columns) <= have):
        raise ValueError(f"{path}: expected columns {sorted(columns)}")
    return rows


def write_csv_rows(path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, object]]) -> Path:
    """Write ``rows`` (header ``columns``) to a results CSV, parent directories created; floats
    as ``%.6g``, everything else as given. Returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return path
