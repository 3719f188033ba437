"""``python -m studies.training_reward``: :func:`studies.training_reward.main`."""

import sys

from studies.training_reward import main

sys.exit(main())
