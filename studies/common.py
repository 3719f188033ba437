"""Helpers shared by the study scripts (repository only, not installed with the package):
results CSVs (:func:`read_csv_rows`, :func:`write_csv_rows`), the ``run`` / show command line
of a study (:func:`study_main`) and the three numbers the law studies rank by
(:func:`law_metrics`).
"""

import argparse
import csv
import sys
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from shimmy_env.evaluation import EvalGrid, EvaluationResult

#: The repository checkout that holds the studies (``studies/``, ``docs/``, ``README.md``).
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

    ``python -m studies.NAME run [--csv PATH] [--no-progress] [run options]`` calls ``run``
    (which returns the path written); ``python -m studies.NAME [CSV] [show options]`` prints
    ``show``'s text from an existing CSV.  A missing CSV, or a ValueError from ``run`` or
    ``show``, exits with 2 and one line on stderr.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "run":
        ap = argparse.ArgumentParser(prog=f"python -m studies.{name} run")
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
    ap = argparse.ArgumentParser(prog=f"python -m studies.{name}", description=description)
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
