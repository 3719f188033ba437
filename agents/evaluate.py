"""Evaluate trained models next to every baseline controller.

Usage::

    python -m agents.evaluate RUN_DIR_or_model.zip_or_packaged_name [...] [--out DIR] [--no-baselines] [options]

A run directory stands for its ``model.zip`` (with ``model_card.json`` and
``vecnormalize.npz`` next to it, which the evaluation picks up).  This is a thin wrapper around
``shimmy-env evaluate`` (:mod:`shimmy_env.evaluation`): the controllers are the baselines
(passive 50/100/150/200, scheduled, on-off, clipped-optimal) followed by the given models;
every other option (``--speeds``, ``--free-play``, ``--t-end``, ``--json``, ...) is passed on
unchanged, through ``shimmy-env``'s own entry point (:func:`shimmy_env.cli.main.main`), so
errors follow its contract: one line on stderr, exit 2 for a bad argument or model file, 1 for
a runtime failure, no traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["BASELINES", "model_path", "build_argv", "cli"]

#: The baseline controllers every model is compared with.
BASELINES = ("passive:50", "passive:100", "passive:150", "passive:200", "scheduled", "onoff", "clipped")


def _spec(item: str | Path) -> str:
    """A packaged policy name (``ppo_default``) as is, else the model path."""
    from shimmy_env.resources import POLICY_NAMES

    return str(item) if str(item) in POLICY_NAMES else str(model_path(item))


def model_path(item: str | Path) -> Path:
    """``RUN_DIR`` -> ``RUN_DIR/model.zip``; a ``.zip`` path is returned as is."""
    p = Path(item)
    if p.is_dir():
        p = p / "model.zip"
    if p.suffix != ".zip" or not p.is_file():
        raise FileNotFoundError(f"{str(item)!r} is neither a model .zip nor a run directory holding model.zip")
    return p


def build_argv(models: Sequence[str | Path], rest: Sequence[str] = (), *, baselines: bool = True,
               out: str | None = None) -> list[str]:
    """The ``shimmy-env evaluate`` argument list for these models (see :func:`cli`)."""
    specs = [*(BASELINES if baselines else ()), *(_spec(m) for m in models)]
    if not specs:
        raise ValueError("nothing to evaluate: give a model or keep the baselines")
    argv = ["evaluate", "--controllers", *specs]
    if out is not None:
        argv += ["--out", out]
    return argv + list(rest)


def cli(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in args):
        print(__doc__)
        return 0
    baselines = "--no-baselines" not in args
    args = [a for a in args if a != "--no-baselines"]
    models: list[str] = []
    while args and not args[0].startswith("-"):
        models.append(args.pop(0))
    out = None
    if "--out" not in args:
        out = "runs/evaluate_models"
    try:
        full = build_argv(models, args, baselines=baselines, out=out)
    except (FileNotFoundError, ValueError) as exc:
        print(" ".join(f"error: {exc}".split()), file=sys.stderr)
        return 2
    from shimmy_env.cli.main import main as shimmy_env_main

    return shimmy_env_main(full)  # the CLI's error contract: one line, exit 2 / 1 / 130


if __name__ == "__main__":
    sys.exit(cli())
