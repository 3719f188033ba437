"""``python -m shimmy_env.train``: see :mod:`shimmy_env.train.cli`."""

import sys

from shimmy_env.train.cli import main

sys.exit(main())
