"""Command-line interface: ``shimmy-env`` (or ``python -m shimmy_env``): the parser and the entry point.

Subcommands
-----------
``critical-speed``
    Linear critical shimmy speed from eigenvalues (steering locked and free).
``simulate``
    One run with the Newmark-beta integrator; steady metrics over the last second,
    optional time-history figure.
``sweep``
    A (speed x free play x C_Sh) grid in one batched call; tidy CSV and figures.
``validate``
    The paper's checks as a markdown table (PASS/FAIL) plus the paper-style figures.
``params``
    The parameter set (paper Table 1) with units and derived quantities.
``train``
    Train a stable-baselines3 agent from a packaged config (``ppo``, ``sac``, ``td3``) or a
    YAML file (needs the ``[train]`` extra).
``evaluate``
    Damping controllers (passive, speed-scheduled, on-off, clipped-optimal, saved SB3
    models) over a grid of speeds x free plays x initial conditions in the batched
    environment; tidy CSV, summary JSON, markdown report and plots.
``lco-branches``
    Limit-cycle branches against speed at one C_Sh (exact shooting + continuation):
    stable / unstable pieces, folds, the coexistence zone, describing-function estimate and
    simulator dots; JSON and figure.
``coexistence-map``
    The fold curves over a list of C_Sh: the (V, C_Sh) zone where a large limit cycle
    coexists with another attractor; JSON and figure.
``study``
    Training studies: seeds x config overrides, each trained and evaluated on the held-out
    grid, locally or as Ray tasks (the ``[scale]`` extra).
``tune``
    Hyperparameter search (Optuna TPE with pruning) on suppression and effort.
``warmup``
    Compile the numba kernels into the on-disk cache (first run only, about 20 s).

Units on the command line: speeds in km/h, free play in rad, C_Sh in N m s/rad, times in
s; ``--initial-state`` and ``--param`` values are SI.  Lists are comma-separated values and
ranges: a range ``start:stop:step`` (seeds: ``A:B``) includes both ends, in every option.

Examples
--------
::

    shimmy-env critical-speed --c-sh 75 --json
    shimmy-env simulate --speed 120 --free-play 2e-3 --c-sh 50 --t-end 20 --json --plot run.png
    shimmy-env sweep --speeds 10:350:5 --free-play 5e-4,1e-3 --c-sh 50,100 --out sweep_out
    shimmy-env validate --out validation
    shimmy-env evaluate --controllers passive:50,passive:150,scheduled,onoff,clipped --speeds 60,140,220 --json
    shimmy-env lco-branches --c-sh 50 --out lco --json
    shimmy-env coexistence-map --c-sh 20:200:5 --out lco

Bad arguments exit with status 2 and one line on stderr naming the bad value.

Adding a subcommand: write ``shimmy_env/cli/<name>.py`` with ``register(subparsers) -> None``
(adds the subparser and ``set_defaults(func=run)``) and ``run(args) -> int`` (the exit
status), then add its name to :data:`SUBCOMMANDS`.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from types import ModuleType

from .args import PROG, Parser, UsageError, join_negative_values, one_line

__all__ = ["SUBCOMMANDS", "build_parser", "main", "subcommand_modules"]

#: The subcommand modules of :mod:`shimmy_env.cli`, in the order of ``shimmy-env --help``;
#: each has ``register(subparsers) -> None`` and ``run(args) -> int``.
SUBCOMMANDS: tuple[str, ...] = ("critical_speed", "simulate", "sweep", "validate", "params", "evaluate", "train",
                                "lco_branches", "coexistence_map", "study", "tune", "warmup")


def subcommand_modules() -> list[ModuleType]:
    """The modules named in :data:`SUBCOMMANDS`, imported."""
    return [importlib.import_module(f"{__package__}.{name}") for name in SUBCOMMANDS]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``shimmy-env`` (all subcommands)."""
    from .. import __version__

    parser = Parser(prog=PROG, description="Nose-wheel landing-gear shimmy with torsional free play: "
                    "stability analysis, simulation, sweeps and the paper's validation.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in subcommand_modules():
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``shimmy-env`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status.

    Returns
    -------
    int
        0 on success, 1 if ``validate`` found a failing check or a runtime failure (an
        output file could not be written, ...), 2 for a bad command line or input (a value
        out of range, a request past the memory / work limits of :mod:`shimmy_env.limits`,
        a missing file), 130 on Ctrl-C; every error is one line on stderr, no traceback.
    """
    try:
        parser = build_parser()
        args = parser.parse_args(join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    except UsageError as e:
        print(one_line(str(e)), file=sys.stderr)
        return 2
    except SystemExit as e:  # --help, --version
        return int(e.code) if isinstance(e.code, int) else (0 if e.code is None else 2)
    try:
        return int(args.func(args))
    except UsageError as e:
        print(one_line(str(e)), file=sys.stderr)
        return 2
    except (ValueError, TypeError, OverflowError, FileNotFoundError) as e:  # bad input (out of range, no such file)
        print(one_line(f"{PROG} {args.command}: error: {e}"), file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (``shimmy-env ... | head``): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:
        print(one_line(f"{PROG} {args.command}: error: {e}"), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - the error contract: one line, status 1, no traceback
        print(one_line(f"{PROG} {args.command}: error: {type(e).__name__}: {e}"), file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
