"""Suite-wide fixtures."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest


@pytest.fixture(autouse=True, scope="session")
def _sb3_logdir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Keep the loggers of SB3 models built without a log folder out of the system temp dir.

    ``model.learn`` on a model with no ``tensorboard_log`` and no custom logger makes a fresh
    ``SB3-<date>`` folder in the temp dir on every call; ``$SB3_LOGDIR`` redirects them into
    pytest's own temporary tree, which pytest prunes.
    """
    old = os.environ.get("SB3_LOGDIR")
    os.environ["SB3_LOGDIR"] = str(tmp_path_factory.mktemp("sb3_logs"))
    yield
    if old is None:
        os.environ.pop("SB3_LOGDIR", None)
    else:
        os.environ["SB3_LOGDIR"] = old
