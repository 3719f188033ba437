"""``python -m agents.train`` in the repository: the training command line of
:mod:`shimmy_env.train` (same options; see ``python -m agents.train --help``).

    python -m agents.train --config ppo [--n-timesteps N] [--seed S] [--run-dir DIR]
    python -m agents.train --resume runs/NLGShimmy-v0__ppo__0__20261213-140000
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from shimmy_env.train.cli import main as _main

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    return _main(argv, prog="python -m agents.train")


if __name__ == "__main__":
    sys.exit(main())
