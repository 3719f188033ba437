"""``python -m studies.free_play_diagnostic``: :func:`studies.free_play_diagnostic.main`."""

import sys

from studies.free_play_diagnostic import main

sys.exit(main())
