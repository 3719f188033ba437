"""``python -m studies.cem_law``: :func:`studies.cem_law.main`."""

import sys

from studies.cem_law import main

sys.exit(main())
