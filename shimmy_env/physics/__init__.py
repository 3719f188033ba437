"""Physics of the nose-wheel landing-gear free-play shimmy model.

Imports only numpy, scipy, numba and the standard library: nothing here knows about
reinforcement learning (a test enforces it).

Quick start
-----------
>>> from shimmy_env.physics import NLGParams, simulate, critical_speed, KMH
>>> p = NLGParams(theta_fp=5e-4)
>>> round(critical_speed(p).speed_kmh, 1)
266.6
>>> r = simulate(p, V=150 * KMH, t_end=20.0)
>>> m = r.steady_state()          # last 1 s: amplitudes, peak hub acceleration, frequency
"""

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
from .integrator import equilibrium_accel, run_windows
from .model import (
    COEF_NAMES,
    STATE_NAMES,
    dead_zone,
    derivative,
    hub_acceleration,
    pack_coefficients,
    paper_initial_state,
    state_matrix,
)
from .params import KMH, PRESETS, NLGParams, preset
from .results import BatchResult, SimulationResult, SteadyMetrics, SweepResult
from .simulation import DEFAULT_DTAU, simulate, simulate_batch, substep, sweep

__all__ = [
    "CLASSES", "G0", "KMH", "PRESETS", "COEF_NAMES", "STATE_NAMES", "DEFAULT_DTAU",
    "NLGParams", "preset", "CriticalSpeed", "ModalResult", "SteadyMetrics", "SimulationResult",
    "BatchResult", "SweepResult", "classify_envelope", "critical_speed", "dominant_frequency",
    "eigen_analysis", "max_growth_rate", "equilibrium_accel", "run_windows", "dead_zone",
    "derivative", "hub_acceleration", "pack_coefficients", "paper_initial_state", "state_matrix",
    "simulate", "simulate_batch", "substep", "sweep",
]
