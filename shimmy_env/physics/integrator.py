"""TRANSITIONAL shim (issue #10): the old integrator module's names, for the environment's
fused kernel (``shimmy_env/envs/core.py``) until that kernel is removed.

Delete this file at the merge, once nothing imports ``shimmy_env.physics.integrator``.
The integrator now lives in :mod:`.newmark` (step maps, substep), :mod:`.drivers`
(element and block drivers, failure replay) and :mod:`.windows` (``run_windows``,
``bind_windows``); its work-array layout is private to the physics.
"""

from __future__ import annotations

from .drivers import _W_FAIL, _W_STATS, _WK_LEN, _integrate_block
from .jit import _prefer_wide_vectors, entry_point
from .layout import N_REC, N_STATS, REC_NAMES, STAT_NAMES
from .newmark import BK
from .windows import BLOCK_MIN_BATCH, PARALLEL_MIN_BATCH, bind_windows, equilibrium_accel, run_windows
from .windows import _block_work as block_work

integrate_block = _integrate_block
BLOCK_WORK_LEN = _WK_LEN
WK_STATE = 0  # (the lane rows start the work array)
WK_STATS = _W_STATS
WK_FAIL = _W_FAIL

__all__ = ["run_windows", "bind_windows", "entry_point", "N_STATS", "N_REC", "STAT_NAMES", "REC_NAMES",
           "equilibrium_accel", "integrate_block", "block_work", "BK", "BLOCK_WORK_LEN", "BLOCK_MIN_BATCH",
           "PARALLEL_MIN_BATCH", "WK_STATE", "WK_STATS", "WK_FAIL", "_prefer_wide_vectors"]
