"""Physics names the envs need that this branch's ``shimmy_env.physics`` does not export yet.

Issue #10 makes ``STAT_NAMES``, ``bind_windows``, ``entry_point`` and the numba-callable
``hub_accel(ay, at, L)`` (y'' + L theta'') public at the top level of
:mod:`shimmy_env.physics`.  Until that branch is merged they are taken from the package
top level when present, else from the integrator module, and ``hub_accel`` is defined
here (the one place the envs compute the hub acceleration).  At the merge this module goes:
import these names from ``shimmy_env.physics`` (``kernels.py``, ``layout.py``, ``core.py``).
"""

from __future__ import annotations

from typing import Any

import numba as nb

from .. import physics as _physics

if hasattr(_physics, "bind_windows"):  # the merged physics package
    STAT_NAMES: tuple[str, ...] = getattr(_physics, "STAT_NAMES")  # noqa: B009
    bind_windows: Any = getattr(_physics, "bind_windows")  # noqa: B009
    entry_point: Any = getattr(_physics, "entry_point")  # noqa: B009
else:  # pragma: no cover - depends on the branch
    from ..physics import integrator as _integrator

    STAT_NAMES = _integrator.STAT_NAMES
    bind_windows = _integrator.bind_windows
    entry_point = _integrator.entry_point

if hasattr(_physics, "hub_accel"):
    hub_accel: Any = getattr(_physics, "hub_accel")  # noqa: B009
else:  # pragma: no cover - depends on the branch

    @nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
    def hub_accel(ay, at, L):  # type: ignore[no-untyped-def]
        """Lateral hub acceleration y'' + L theta'' [m/s^2] from y'' [m/s^2], theta'' [rad/s^2], L [m]."""
        return ay + L * at

__all__ = ["STAT_NAMES", "bind_windows", "entry_point", "hub_accel"]
