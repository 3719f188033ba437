"""Physics of the nose-wheel landing-gear free-play shimmy model.

Imports only numpy, scipy, numba and the standard library: nothing here knows about
reinforcement learning (a test enforces it).

Modules: :mod:`.params` (parameters, presets), :mod:`.model` (eqs. 1-5, matrices, packed
coefficients), :mod:`.layout` (named columns of the batched arrays), :mod:`.newmark`
(the Newmark-beta step), :mod:`.drivers` (the block driver), :mod:`.windows`
(``run_windows``, ``bind_windows``), :mod:`.threads` (thread policy), :mod:`.simulation`
(``simulate``, ``simulate_batch``, ``sweep``), :mod:`.results`, :mod:`.analysis`
(eigenvalues, critical speeds, envelopes); limit cycles: the subpackage :mod:`.lco`
(:mod:`.lco.shooting`: exact shooting, Floquet multipliers; :mod:`.lco.continuation`:
continuation in V, folds, ``lco_diagram``; :mod:`.lco.folds`: coexistence zone over C_Sh,
``fold_curves``; :mod:`.lco.describing_function`: ``df_branch``).  The brute-force
simulator cross-checks of the limit cycles (``fold_checks``, ``steady_amplitudes``) are in
:mod:`shimmy_env.validation.brute`.

Examples
--------
>>> from shimmy_env.physics import NLGParams, simulate, critical_speed, KMH
>>> p = NLGParams(theta_fp=5e-4)
>>> round(critical_speed(p).speed_kmh, 1)
266.6
>>> r = simulate(p, V=150 * KMH, t_end=20.0)
>>> m = r.steady_state()          # last 1 s: amplitudes, peak hub acceleration, frequency
>>> d = lco_diagram(p, 50.0)      # limit-cycle branches in theta / theta_fp
>>> [round(f, 1) for f in d.folds_kmh]
[158.2, 179.0]
"""

from . import threads
from .analysis import (
    CLASSES,
    G0,
    CriticalSpeed,
    ModalResult,
    classify_envelope,
    critical_speed,
    dominant_frequency,
    eigen_analysis,
    max_growth_rate,
)
from .jit import entry_point
from .layout import (
    ACC_INDEX,
    ACC_NAMES,
    COEF_INDEX,
    COEF_NAMES,
    N_COEF,
    N_REC,
    N_STATE,
    N_STATS,
    REC_INDEX,
    REC_NAMES,
    STAT_INDEX,
    STAT_NAMES,
    STATE_INDEX,
    STATE_NAMES,
)
from .lco import (
    Branch,
    BranchPoint,
    DFBranch,
    Diagram,
    FoldCurves,
    Orbit,
    OrbitSolveError,
    df_branch,
    fold_curves,
    lco_diagram,
    solve_orbit,
)
from .model import (
    dead_zone,
    derivative,
    hub_acceleration,
    pack_coefficients,
    paper_initial_state,
    state_matrix,
)
from .newmark import hub_accel
from .params import KMH, KMH_PER_MPS, PRESETS, NLGParams, preset
from .results import BatchResult, SimulationResult, SteadyMetrics, SweepResult
from .simulation import DEFAULT_DTAU, simulate, simulate_batch, substep, sweep
from .threads import get_num_threads, set_num_threads
from .windows import BLOCK_MIN_BATCH, bind_windows, equilibrium_accel, run_windows

__all__ = [
    "CLASSES", "G0", "KMH", "KMH_PER_MPS", "PRESETS", "DEFAULT_DTAU",
    "COEF_NAMES", "COEF_INDEX", "N_COEF", "STATE_NAMES", "STATE_INDEX", "N_STATE", "STAT_NAMES", "STAT_INDEX",
    "N_STATS", "REC_NAMES", "REC_INDEX", "N_REC", "ACC_NAMES", "ACC_INDEX",
    "NLGParams", "preset", "CriticalSpeed", "ModalResult", "SteadyMetrics", "SimulationResult",
    "BatchResult", "SweepResult", "classify_envelope", "critical_speed", "dominant_frequency",
    "eigen_analysis", "max_growth_rate", "equilibrium_accel", "run_windows", "bind_windows", "entry_point",
    "BLOCK_MIN_BATCH", "dead_zone", "derivative", "hub_acceleration", "hub_accel",
    "pack_coefficients", "paper_initial_state", "state_matrix", "simulate", "simulate_batch", "substep", "sweep",
    "threads", "set_num_threads", "get_num_threads",
    "lco_diagram", "fold_curves", "df_branch", "solve_orbit",
    "Branch", "BranchPoint", "Diagram", "FoldCurves", "DFBranch", "Orbit", "OrbitSolveError",
]

#: Names this package exported before and where they live now (the brute-force checks of the
#: limit cycles are validation, which the physics does not import).
_MOVED = {"fold_checks": "shimmy_env.validation", "steady_amplitudes": "shimmy_env.validation"}


def __getattr__(name: str) -> object:
    if name in _MOVED:
        raise AttributeError(f"shimmy_env.physics.{name} has moved: use {_MOVED[name]}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
