"""``python -m studies.realistic_ablation``: :func:`studies.realistic_ablation.main`."""

import sys

from studies.realistic_ablation import main

sys.exit(main())
