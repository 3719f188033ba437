"""``shimmy-env tune``: hyperparameter search (Optuna TPE with pruning) on suppression and
effort over the validation grid, trials run by Optuna storage workers locally or on Ray
(:func:`shimmy_env.scale.tune.run_tune`; needs the ``[train]`` and ``[scale]`` extras)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..outlock import output_lock
from .args import config_source, positive_int, real, seed_int, writable_dir
from .executor import add_executor_options, check_executor

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``tune`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser(
        "tune", help="hyperparameter search (Optuna TPE + pruning) on suppression and effort",
        description="Search a config's hyperparameters with Optuna (TPE sampler, median pruning on intermediate "
                    "evaluations) for the largest suppression_rate - w x mean_effort on the config's validation "
                    "grid; trials run by Optuna storage workers (Ray tasks of 1 CPU with --executor ray). Writes "
                    "DIR/best_config.yaml (for shimmy-env train --config), tune_trials.csv, tune_summary.json. "
                    "A re-run with the same --storage continues the study.")
    p.add_argument("--config", required=True, help="a packaged config name (ppo, sac, td3) or a YAML file")
    p.add_argument("--n-trials", type=positive_int, required=True, metavar="N",
                   help="trials in the study in total (earlier trials in the storage count)")
    p.add_argument("--storage", required=True, metavar="URL_OR_PATH",
                   help="Optuna storage: a journal file path (workers on one machine) or an RDB URL such as "
                        "postgresql://user@host/db (a cluster); SQLite is refused with parallel workers")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (trial runs under DIR/trials)")
    p.add_argument("--space", default=None, metavar="YAML",
                   help="search space file (KEY: {type: float|int|categorical, low, high, log | choices}); "
                        "default the built-in space of the config's algorithm")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE[;KEY=VALUE]",
                   help="fixed config overrides applied before the search (as shimmy-env study --set)")
    p.add_argument("--n-timesteps", type=positive_int, default=None, metavar="N",
                   help="training budget per trial [env-steps] (default the config's)")
    p.add_argument("--stages", type=positive_int, default=3, metavar="K",
                   help="intermediate evaluations (pruning points) per trial (default 3)")
    p.add_argument("--effort-weight", type=real("effort-weight", "", 0.0), default=0.25, metavar="W",
                   help="objective = suppression_rate - W x mean_effort (default 0.25)")
    p.add_argument("--t-end", type=real("t-end", "s", 0.0, strict=True), default=None, metavar="S",
                   help="validation episode length [s] (default 5; the steady window becomes min(1 s, S/2))")
    p.add_argument("--study-name", default=None, help="Optuna study name (default tune-<config>)")
    p.add_argument("--seed", type=seed_int, default=0, help="seed of the samplers and of the trials' training")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="parallel storage workers with --executor ray (default the cluster's CPU count)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_executor_options(p, shards=False)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the search; exit status 0 with a best trial, 1 if no trial completed."""
    from ..scale.tune import run_tune

    check_executor(args, "tune")
    if args.workers is not None and args.executor != "ray":
        raise ValueError(f"--workers = {args.workers} needs --executor ray")
    config_source(args, args.config)
    writable_dir(args, "--out", args.out)
    grid: dict[str, Any] = {}
    if args.t_end is not None:
        grid = {"t_end_s": args.t_end, "steady_window_s": min(1.0, args.t_end / 2)}
    kw: dict[str, Any] = {"overrides": args.overrides, "space": args.space, "study_name": args.study_name,
                          "n_timesteps": args.n_timesteps, "n_stages": args.stages, "grid": grid,
                          "effort_weight": args.effort_weight, "seed": args.seed, "executor": args.executor,
                          "n_workers": args.workers}
    with output_lock(args.out, "shimmy-env tune"):  # one writer per folder (exit 2 otherwise)
        if args.executor == "ray":
            from ..scale import ray_session

            with ray_session(args.address):
                summary = run_tune(args.config, args.n_trials, args.storage, args.out, **kw)
        else:
            summary = run_tune(args.config, args.n_trials, args.storage, args.out, **kw)
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
    else:
        best = summary["best"]
        states = ", ".join(f"{k.lower()} {v}" for k, v in summary["states"].items() if v)
        print(f"tune: {summary['n_trials']} trials ({states}) in {summary['wall_time_s']:.0f} s")
        if best:
            print(f"best: trial {best['number']}, objective {best['value']:.4f} (suppression "
                  f"{100 * best['suppression_rate']:.1f} %, effort {best['mean_effort']:.3f}) {best['params']}")
            print(f"  config: {best['config']}")
    return 0 if summary["best"] else 1
