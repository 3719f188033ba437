"""Command line of training: ``python -m shimmy_env.train``, ``shimmy-env train`` and
``python -m agents.train`` share this one parser definition.

Usage::

    python -m shimmy_env.train --config ppo [--n-timesteps N] [--seed S] [--run-dir DIR] [--no-progress]
                               [--no-limits]
    python -m shimmy_env.train --config my_config.yaml
    python -m shimmy_env.train --resume runs/NLGShimmy-v0__ppo__0__20261213-140000

Numbers are plain ASCII integers (``1_000`` is refused, as by ``shimmy-env``'s other commands).
The config's budgets (``n_timesteps``, ``n_envs``, the memory of its buffers,
:mod:`shimmy_env.limits`) are checked before anything is built; ``--no-limits`` skips them.

Exit status: 0 done, 2 bad argument or config, 1 runtime failure, 130 interrupted (Ctrl-C) and
143 terminated (SIGTERM): the run is saved at its last finished update (continue with
``--resume``), or, before the model exists, its session is recorded in ``meta.json``; one line.

Nothing here imports stable-baselines3 until a run starts, so the parser can be built
without the [train] extra.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from shimmy_env.common import parse_int
from shimmy_env.resources import CONFIG_NAMES

__all__ = ["DESCRIPTION", "add_arguments", "main", "run"]

DESCRIPTION = "Train a stable-baselines3 agent on NLGShimmy-v0 from a YAML config."
EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the training options to ``parser`` (``--config``, ``--resume``, ``--run-dir``,
    ``--n-timesteps``, ``--seed``, ``--no-progress``, ``--no-limits``)."""
    names = ", ".join(CONFIG_NAMES) or "none"
    parser.add_argument("--config", help=f"a packaged config name ({names}) or a YAML file "
                                         "(rl-zoo3 layout + shimmy_env section)")
    parser.add_argument("--resume", help="run directory to resume from the newer of its last checkpoint and its "
                                         "model.zip; reads the run's own SB3 pickles, so resume only runs you wrote")
    parser.add_argument("--run-dir", help="output directory (default runs/{env}__{algo}__{seed}__{time})")
    parser.add_argument("--n-timesteps", type=_int_in("--n-timesteps", 1, 10**12), help="override n_timesteps "
                        "[env-steps], >= 1 (with --resume: the new total)")
    parser.add_argument("--seed", type=_int_in("--seed", 0, 2**32 - 1), help="override the seed, in [0, 2**32 - 1]")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-limits", action="store_true", help="skip the budget checks (n_timesteps, n_envs, "
                        "the memory of the buffers against this machine's)")


def _int_in(option: str, lo: int, hi: int) -> Any:
    """Argument type: a plain integer in [lo, hi] (:func:`shimmy_env.common.parse_int`: no
    ``1_000``; the message names ``option`` and the range)."""
    def conv(text: str) -> int:
        try:
            v = parse_int(text)
        except ValueError:
            v = None
        if v is None or not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"invalid value {text!r}: must be an integer in [{lo}, {hi}]")
        return v

    conv.__name__ = option
    return conv


class _OneLineParser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line on stderr (status 2)."""

    def error(self, message: str) -> Any:  # noqa: D102
        print(_line(f"{self.prog}: error: {message}"), file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def _line(text: str) -> str:
    return " ".join(str(text).split())


def run(args: argparse.Namespace) -> int:
    """Train with parsed options; print the run directory; return the exit status."""
    from shimmy_env import limits

    from .config import ConfigError
    from .core import train

    if not args.config and not args.resume:
        print("error: give --config NAME_OR_FILE or --resume RUN_DIR", file=sys.stderr)
        return EXIT_USAGE
    try:
        with limits.disabled(getattr(args, "no_limits", False)):
            result = train(args.config, run_dir=args.run_dir, resume=args.resume, n_timesteps=args.n_timesteps,
                           seed=args.seed, progress_bar=False if args.no_progress else None)
    except ConfigError as exc:
        print(_line(f"error: {exc}"), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - the error contract: one line, status 1, no traceback
        print(_line(f"error: {type(exc).__name__}: {exc}"), file=sys.stderr)
        return EXIT_FAILURE
    print(result.run_dir)
    return EXIT_INTERRUPTED if result.status == "interrupted" else EXIT_OK


def main(argv: Sequence[str] | None = None, prog: str = "python -m shimmy_env.train") -> int:
    """Command-line entry point; returns the exit status."""
    parser = _OneLineParser(prog=prog, description=DESCRIPTION)
    add_arguments(parser)
    return run(parser.parse_args(argv))
