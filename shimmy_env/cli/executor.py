"""The scale-out command-line options shared by ``evaluate``, ``sweep``, ``study`` and ``tune``
(``--executor``, ``--address``, ``--shards``).  No Ray import here."""

from __future__ import annotations

import argparse
from typing import Any

from .args import positive_int

__all__ = ["EXECUTORS", "add_executor_options", "check_executor"]

#: ``--executor`` choices: ``local`` (this process, the default) or ``ray``.
EXECUTORS: tuple[str, ...] = ("local", "ray")


def add_executor_options(p: argparse.ArgumentParser, *, shards: bool = True) -> None:
    """Add ``--executor``, ``--address`` (and ``--shards``) to a subcommand's parser."""
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="where to run: local (this process, default) or ray (tasks of 1 CPU on a Ray cluster; "
                        "needs the [scale] extra)")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="Ray cluster HOST:PORT or 'auto' (default $RAY_ADDRESS, else a new local Ray); "
                        "only with --executor ray")
    if shards:
        p.add_argument("--shards", type=positive_int, default=None, metavar="N",
                       help="shards (Ray tasks) the work is cut into (default the cluster's CPU count); "
                            "only with --executor ray")


def check_executor(args: Any, command: str) -> None:
    """ValueError naming the option if ``--address`` / ``--shards`` come without ``--executor ray``."""
    if getattr(args, "executor", "local") == "ray":
        return
    for opt in ("address", "shards"):
        if getattr(args, opt, None) is not None:
            raise ValueError(f"--{opt} = {getattr(args, opt)!r} needs --executor ray")
