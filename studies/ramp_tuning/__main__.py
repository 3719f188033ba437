"""``python -m studies.ramp_tuning``: :func:`studies.ramp_tuning.main`."""

import sys

from studies.ramp_tuning import main

sys.exit(main())
