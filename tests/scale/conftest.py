"""One local Ray (2 CPUs) shared by the scale-out tests; skipped without the [scale] extra."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest


@pytest.fixture(scope="session")
def ray_local() -> Iterator[Any]:
    """A local Ray with 2 CPUs, started for the tests and stopped after them."""
    ray = pytest.importorskip("ray", reason="the [scale] extra (ray) is not installed: pip install -e '.[scale]'")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()
