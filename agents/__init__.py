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

import argparse
import csv
import sys
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from shimmy_env.evaluation import EvalGrid, EvaluationResult

#: The repository checkout that holds these scripts (``pretrained/``, ``configs/``, ``README.md``).
REPO = Path(__file__).resolve().parent.parent

__all__ = ["REPO", "law_metrics", "read_csv_rows", "study_main", "write_csv_rows"]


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


def study_main(argv: Sequence[str] | None, *, name: str, default: Path, description: str,
               run: Callable[[argparse.Namespace], Path], show: Callable[[argparse.Namespace], str],
               run_options: Callable[[argparse.ArgumentParser], object] | None = None,
               show_options: Callable[[argparse.ArgumentParser], object] | None = None) -> int:
    """The command line of a study script that writes a results CSV and prints from it.

    ``python -m agents.NAME run [--csv PATH] [--no-progress] [run options]`` calls ``run``
    (which returns the path written); ``python -m agents.NAME [CSV] [show options]`` prints
    ``show``'s text from an existing CSV.  A missing CSV, or a ValueError from ``run`` or
    ``show``, exits with 2 and one line on stderr.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "run":
        ap = argparse.ArgumentParser(prog=f"python -m agents.{name} run")
        ap.add_argument("--csv", type=Path, default=default)
        ap.add_argument("--no-progress", action="store_true")
        if run_options is not None:
            run_options(ap)
        ns = ap.parse_args(args[1:])
        try:
            print(f"wrote {run(ns)}")
        except ValueError as e:
            print(f"{name}: {e}", file=sys.stderr)
            return 2
        return 0
    ap = argparse.ArgumentParser(prog=f"python -m agents.{name}", description=description)
    ap.add_argument("csv", nargs="?", type=Path, default=default)
    if show_options is not None:
        show_options(ap)
    ns = ap.parse_args(args)
    if not ns.csv.is_file():
        print(f"{name}: {str(ns.csv)!r} does not exist (write it with 'run')", file=sys.stderr)
        return 2
    try:
        print(show(ns))
    except ValueError as e:
        print(f"{name}: {e}", file=sys.stderr)
        return 2
    return 0


def law_metrics(laws: Mapping[str, Any] | Sequence[str], grid: "EvalGrid",
                progress: bool = False) -> "tuple[dict[str, dict[str, float]], EvaluationResult]":
    """Evaluate ``laws`` (specs, or name -> policy) on ``grid`` (no traces) and return, per name,
    the three numbers the studies rank by: ``lco_free_rate`` (the suppression rate [-]),
    ``mean_effort`` [-] and ``peak_hub_accel_g`` (worst steady peak [g]); and the result."""
    from shimmy_env.evaluation import evaluate

    res = evaluate(laws, grid, progress=progress, traces=False)
    summ = res.summary_dict()["controllers"]
    return ({k: {"lco_free_rate": float(v["suppression_rate"]), "mean_effort": float(v["mean_effort"]),
                 "peak_hub_accel_g": float(v["peak_hub_accel_g"])} for k, v in summ.items()}, res)
