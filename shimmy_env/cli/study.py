"""``shimmy-env study``: a training config over seeds x overrides, every trial trained and
evaluated on the held-out grid, locally or as Ray tasks (:func:`shimmy_env.scale.study.run_study`;
needs the ``[train]`` extra, and ``[scale]`` for ``--executor ray``)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..evaluation import GRID_NAMES
from ..outlock import output_lock
from .args import RANGE_HELP, config_source, positive_int, real, seed_list, writable_dir
from .executor import add_executor_options, check_executor

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``study`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser(
        "study", help="train a config over seeds x overrides, evaluate every trial on the held-out grid",
        description="Train a config for every seed x override (a trial: a Ray task of 1 CPU with --executor ray), "
                    "evaluate each trial's model on the held-out grid, and write DIR/study.csv, "
                    "DIR/study_summary.json (mean and min-max per variant over seeds) and DIR/study.png. "
                    "A re-run skips finished trials. Example: shimmy-env study --config ppo --seeds 0:7 "
                    "--set 'learning_rate=1.0e-4' --executor ray --out runs/study")
    p.add_argument("--config", required=True,
                   help="a packaged config name (ppo, ppo_realistic, sac, td3) or a YAML file")
    p.add_argument("--seeds", required=True, metavar="SEEDS",
                   type=seed_list(), help=f"seeds: A:B (A ... B: {RANGE_HELP}) and/or a comma list, e.g. 0:7 "
                                          "(8 seeds) or 0,3,7")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE[;KEY=VALUE]",
                   help="one variant of the config per --set (repeatable): ';'-separated assignments of dotted "
                        "config keys (hyperparameter section by default, or shimmy_env.KEY), values in YAML, "
                        "e.g. 'learning_rate=1.0e-4;env_kwargs.reward.effort=0.5'; no --set: the config as is")
    p.add_argument("--n-timesteps", type=positive_int, default=None, metavar="N",
                   help="training budget of every trial [env-steps] (default the config's)")
    p.add_argument("--grid", choices=GRID_NAMES, default="heldout",
                   help="evaluation grid (default heldout: off the grid configs were tuned on)")
    p.add_argument("--t-end", type=real("t-end", "s", 0.0, strict=True), default=None, metavar="S",
                   help="evaluation episode length [s] (default the grid's, 5; the steady window becomes "
                        "min(1 s, S/2))")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="study folder (with --executor ray on a cluster: on storage every node shares)")
    p.add_argument("--json", action="store_true",
                   help="print the trials as JSON: trial, variant, seed, status, suppression_rate, mean_effort, "
                        "wall_time_s, error")
    add_executor_options(p, shards=False)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the study; exit status 0 if every trial finished, 1 if some failed (recorded)."""
    from ..scale.study import run_study

    check_executor(args, "study")
    seeds = list(args.seeds)
    config_source(args, args.config)
    writable_dir(args, "--out", args.out)
    grid: dict[str, Any] = {"name": args.grid}
    if args.t_end is not None:
        grid["t_end_s"] = args.t_end
        grid["steady_window_s"] = min(1.0, args.t_end / 2)

    def progress(row: Any) -> None:
        if row["status"] == "ok":
            msg = (f"suppression {100 * row['suppression_rate']:.1f} %, effort {row['mean_effort']:.3f}, "
                   f"{row['wall_time_s']:.0f} s")
        else:  # FAILED, INTERRUPTED
            msg = f"{str(row['status']).upper()}: {row['error']}"
        print(f"[study] {row['trial']}: {msg}", file=sys.stderr, flush=True)

    kw: dict[str, Any] = {"overrides": args.overrides, "n_timesteps": args.n_timesteps, "grid": grid,
                          "executor": args.executor, "on_result": progress}
    with output_lock(args.out, "shimmy-env study"):  # one writer per folder (exit 2 otherwise)
        if args.executor == "ray":
            from ..scale import ray_session

            with ray_session(args.address):
                rows = run_study(args.config, seeds, args.out, **kw)
        else:
            rows = run_study(args.config, seeds, args.out, **kw)
    keys = ("trial", "variant", "seed", "status", "suppression_rate", "mean_effort", "wall_time_s", "error")
    if args.json:
        print(json.dumps([{k: r.get(k) for k in keys} for r in rows], indent=2))
    else:
        for r in rows:
            if r["status"] == "ok":
                print(f"{r['trial']:<32} suppression {100 * r['suppression_rate']:6.2f} %  effort "
                      f"{r['mean_effort']:.4f}  {r['wall_time_s']:7.1f} s")
            else:
                print(f"{r['trial']:<32} {str(r['status']).upper()} {r.get('error', '')}")
        print(f"study: {sum(r['status'] == 'ok' for r in rows)} / {len(rows)} trials ok; {args.out}/study.csv, "
              "study_summary.json, study.png")
    return 0 if all(r["status"] == "ok" for r in rows) else 1
