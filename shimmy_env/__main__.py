"""``python -m shimmy_env``: the ``shimmy-env`` command line (see :mod:`shimmy_env.cli`)."""

from __future__ import annotations

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
