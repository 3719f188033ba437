"""``python -m studies.law_families``: :func:`studies.law_families.main`."""

import sys

from studies.law_families import main

sys.exit(main())
