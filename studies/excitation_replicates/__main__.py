"""``python -m studies.excitation_replicates``: :func:`studies.excitation_replicates.main`."""

import sys

from studies.excitation_replicates import main

sys.exit(main())
