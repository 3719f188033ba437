"""``shimmy-env evaluate``: damping controllers (passive, speed-scheduled, on-off,
clipped-optimal, saved SB3 models) over a grid of speeds x free plays x initial conditions,
against a passive C_Sh sweep (:func:`shimmy_env.evaluation.evaluate`); tidy CSV, summary
JSON, markdown report and plots.

:func:`main` runs the subcommand alone (``python -m shimmy_env.cli.evaluate [options]``),
raising on a bad command line when given ``argv``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import ENV_ID, REALISTIC_ENV_ID
from ..evaluation import (
    DEFAULT_CONTROLLERS,
    DEFAULT_IC_SCALES,
    GRID_NAMES,
    evaluate,
    named_grid,
    split_controller_specs,
    summary_table,
    write_outputs,
)
from ..outlock import output_lock
from .args import (
    PROG,
    RANGE_HELP,
    Parser,
    add_no_limits,
    evaluate_guard,
    float_list,
    join_negative_values,
    json_object,
    positive_int,
    real,
    seed_int,
    writable_dir,
)
from .executor import add_executor_options, check_executor

__all__ = ["register", "run", "main"]


def register(subparsers: Any) -> None:
    """Add the ``evaluate`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser(
        "evaluate", help="compare damper controllers with passive damping over a speed x free-play grid",
        description="Run controllers (passive:C, scheduled, onoff, clipped, or PATH/model.zip) over a grid of "
                    "speeds x free plays x initial conditions in the batched env, against a passive C_Sh sweep; "
                    "write DIR/episodes.csv, summary.json, report.md and figures.")
    p.add_argument("--controllers", nargs="+", default=None, metavar="SPEC",
                   help="controller specs, comma-separated and/or repeated: passive:50, scheduled[:margin=0.1], "
                        "onoff[:threshold=2e-3,low=0,high=200], clipped[:q=0.1], PATH/model.zip "
                        f"(default {','.join(DEFAULT_CONTROLLERS)})")
    p.add_argument("--grid", choices=GRID_NAMES, default="default",
                   help="standard grid: default (= tuning: what configs were chosen on) or heldout (speeds, "
                        "free plays, ICs and seed off the tuning grid); --speeds/--free-play/--seed override it")
    p.add_argument("--speeds", type=float_list("speeds", "km/h", 0.0), default=None, metavar="LIST",
                   help=f"speeds [km/h], list and/or a:b:step ({RANGE_HELP}; default 10:300:10)")
    p.add_argument("--free-play", type=float_list("free-play", "rad", 0.0), default=None, metavar="LIST",
                   help=f"free plays [rad], list and/or a:b:step ({RANGE_HELP}; default 5e-4,1e-3,2e-3,5e-3,1e-2)")
    p.add_argument("--initial-conditions", type=positive_int, default=None, metavar="N",
                   help=f"use N of the {len(DEFAULT_IC_SCALES)} ICs (paper IC x "
                        f"{','.join(f'{x:g}' for x in DEFAULT_IC_SCALES)}), chosen from the seed (default all)")
    p.add_argument("--t-end", type=real("t-end", "s", 0.0, strict=True), default=5.0, metavar="S",
                   help="episode length [s] (default 5)")
    p.add_argument("--seed", type=seed_int, default=None,
                   help="seed (IC choice, env seeds; default the grid's: 0, heldout 1)")
    p.add_argument("--passive-sweep", type=float_list("passive-sweep", "N m s/rad", 0.0), default=None, metavar="LIST",
                   help=f"passive reference dampers [N m s/rad], list and/or a:b:step ({RANGE_HELP}; default 21 "
                        "values from c_min to c_max)")
    p.add_argument("--control-period", type=real("control-period", "s", 0.0, strict=True), default=None, metavar="S",
                   help="env control period [s], at most 0.05 (default: the env's, 2e-3)")
    p.add_argument("--observation-mode", choices=("state", "sensor"), default=None,
                   help="env observation mode (default state; must match any SB3 model)")
    p.add_argument("--env", default=ENV_ID, choices=(ENV_ID, REALISTIC_ENV_ID), metavar="ID",
                   help=f"environment: {ENV_ID} (default) or {REALISTIC_ENV_ID} (damper lag, sensors, runway "
                        "excitation; its own grid seeds); --env-kwargs override its settings")
    p.add_argument("--allow-env-mismatch", action="store_true",
                   help="run models in an env other than their training env (the report lists the differences)")
    p.add_argument("--env-kwargs", type=json_object, default=None, metavar="JSON",
                   help='more env constructor arguments as a JSON object, e.g. \'{"actuator_tau_s": 0.01}\'')
    p.add_argument("--out", default="runs/evaluate", metavar="DIR", help="output directory (default runs/evaluate)")
    p.add_argument("--no-resume", action="store_true",
                   help="re-run every controller (default: reuse complete results of the same grid in DIR)")
    p.add_argument("--no-plots", action="store_true", help="no figures")
    p.add_argument("--no-traces", action="store_true", help="no representative time histories")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--max-envs", type=positive_int, default=12_000, help="most envs per vector env (default 12000)")
    p.add_argument("--json", action="store_true",
                   help='print {"controllers": {NAME: {suppression_rate, mean_effort, peak_hub_accel_g, ...}}, ...}')
    add_executor_options(p)
    add_no_limits(p)
    p.set_defaults(func=run)


def _command_line(args: argparse.Namespace, specs: Sequence[str]) -> str:
    parts = ["shimmy-env", "evaluate", "--controllers", ",".join(specs)]
    if args.env != ENV_ID:
        parts += ["--env", args.env]
    if args.allow_env_mismatch:
        parts.append("--allow-env-mismatch")
    if args.grid != "default":
        parts += ["--grid", args.grid]
    if args.speeds is not None:
        parts += ["--speeds", ",".join(f"{v:g}" for v in args.speeds)]
    if args.free_play is not None:
        parts += ["--free-play", ",".join(f"{v:g}" for v in args.free_play)]
    if args.initial_conditions is not None:
        parts += ["--initial-conditions", str(args.initial_conditions)]
    parts += ["--t-end", f"{args.t_end:g}"]
    if args.seed is not None:
        parts += ["--seed", str(args.seed)]
    if args.passive_sweep is not None:
        parts += ["--passive-sweep", ",".join(f"{v:g}" for v in args.passive_sweep)]
    if args.control_period is not None:
        parts += ["--control-period", f"{args.control_period:g}"]
    if args.observation_mode is not None:
        parts += ["--observation-mode", args.observation_mode]
    if args.env_kwargs:
        parts += ["--env-kwargs", json.dumps(args.env_kwargs, sort_keys=True)]
    parts += ["--out", str(args.out)]
    if args.no_plots:
        parts.append("--no-plots")
    return " ".join(shlex.quote(p) for p in parts)


def run(args: argparse.Namespace) -> int:
    """Run ``shimmy-env evaluate`` from parsed arguments; returns the exit status (0).

    Raises ValueError on bad input (``shimmy-env`` prints it as one line, status 2).
    """
    specs = split_controller_specs(args.controllers) if args.controllers else list(DEFAULT_CONTROLLERS)
    env_kwargs: dict[str, Any] = dict(args.env_kwargs or {})
    if args.control_period is not None:
        env_kwargs["control_period_s"] = args.control_period
    if args.observation_mode is not None:
        env_kwargs["observation_mode"] = args.observation_mode
    overrides: dict[str, Any] = {"n_initial_conditions": args.initial_conditions, "t_end_s": args.t_end,
                                 "env_kwargs": env_kwargs}
    if args.speeds is not None:
        overrides["speeds_kmh"] = tuple(args.speeds)
    if args.free_play is not None:
        overrides["free_plays_rad"] = tuple(args.free_play)
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.passive_sweep is not None:
        overrides["passive_sweep"] = tuple(args.passive_sweep)
    grid = named_grid(args.grid, env=args.env, **overrides)
    check_executor(args, "evaluate")
    evaluate_guard(args, grid, specs)
    writable_dir(args, "--out", args.out)
    with output_lock(args.out, "shimmy-env evaluate"):  # one writer per folder (exit 2 otherwise)
        cmd = _command_line(args, specs)
        kw: dict[str, Any] = {"out_dir": args.out, "resume": not args.no_resume, "progress": not args.no_progress,
                              "traces": not args.no_traces and not args.no_plots, "max_envs": args.max_envs,
                              "command": cmd, "allow_env_mismatch": args.allow_env_mismatch}
        if args.executor == "ray":
            from ..scale import ray_runner, ray_session

            with ray_session(args.address):
                result = evaluate(specs, grid, runner=ray_runner(args.out, n_shards=args.shards,
                                                                 resume=not args.no_resume), **kw)
        else:
            result = evaluate(specs, grid, **kw)
        for name, diff in result.env_mismatch.items():
            print(f"{PROG} evaluate: note: {name} runs outside its training env ({'; '.join(diff)})", file=sys.stderr)
        write_outputs(result, args.out, plots=not args.no_plots)
        if args.json:
            print(json.dumps(result.summary_dict(), indent=2, allow_nan=False))
        else:
            print(summary_table(result))
            print(f"\n{len(result.controllers)} controllers x {grid.n_points} episodes in {result.elapsed_s:.1f} s; "
                  f"report: {Path(args.out) / 'report.md'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m shimmy_env.cli.evaluate [evaluate options]`` (same as ``shimmy-env evaluate``).

    Returns the exit status.  From the console (``argv`` None) it is ``shimmy-env evaluate``'s
    own error contract (:func:`shimmy_env.cli.main.main`): one line on stderr, status 2 for a
    bad command line, 1 for a runtime failure (a full disk), 130 on Ctrl-C.  Called from
    Python with ``argv``, a bad command line raises (``UsageError`` / ``ValueError``).
    """
    args_in = list(sys.argv[1:] if argv is None else argv)
    if not args_in or args_in[0] != "evaluate":
        args_in = ["evaluate", *args_in]
    if argv is None:
        from .main import main as cli_main

        return cli_main(args_in)
    parser = Parser(prog=PROG)
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    try:
        return run(parser.parse_args(join_negative_values(args_in)))
    except SystemExit as e:  # --help
        return int(e.code) if isinstance(e.code, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
