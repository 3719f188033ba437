"""``shimmy-env warmup``: compile the numba kernels into the on-disk cache now (first run only,
about 20 s), so that the first simulation, env or evaluation starts at once."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``warmup`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser("warmup", help="compile the kernels now (first run only, about 20 s)",
                              description="Compile shimmy_env's numba kernels into the on-disk cache if it is "
                                          "cold (a fresh install), so later commands start without compiling.")
    p.add_argument("--force", action="store_true", help="run the warm-up even if the cache looks warm")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Warm the cache; returns 0."""
    from ..warmup import main

    return main(["--force"] if args.force else [])
