"""Frozen result objects returned by the simulation functions."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .analysis import CLASSES, G0, classify_envelope, dominant_frequency
from .layout import R_THETA, S_DELTA, S_HUB, S_THETA, S_Y
from .params import KMH_PER_MPS, NLGParams

__all__ = ["SteadyMetrics", "SimulationResult", "BatchResult", "SweepResult"]


@dataclass(frozen=True)
class SteadyMetrics:
    """Steady-state metrics of one run over its final window (default the last 1 s).

    Amplitudes are max |x| over the window (exact at substep resolution); ``frequency_hz``
    is the dominant frequency of theta; ``classification`` comes from the envelope trend
    (:func:`shimmy_env.physics.analysis.classify_envelope`).
    """

    classification: str
    y_amplitude_m: float
    theta_amplitude_rad: float
    delta_amplitude_m: float
    hub_accel_peak_g: float
    frequency_hz: float
    growth_rate_per_s: float
    window_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (nan/inf become None)."""
        out: dict[str, Any] = {}
        for k, v in self.__dict__.items():
            if isinstance(v, float) and not math.isfinite(v):
                out[k] = None
            else:
                out[k] = v
        return out


@dataclass(frozen=True)
class BatchResult:
    """Result of a batch of runs (:func:`shimmy_env.physics.simulate_batch`).

    Attributes
    ----------
    dt : float
        Integrator substep [s].
    window_t : ndarray, shape (W,)
        End time of each statistics window [s].
    window_stats : ndarray, shape (B, W, 5)
        Per window: max |y| [m], max |theta| [rad], max |Delta| [m], max |hub accel|
        [m/s^2], integral of theta'^2 dt [rad^2/s] (zero after a failure).
    tail_t : ndarray, shape (R,)
        Times of the recorded tail samples [s].
    tail : ndarray, shape (B, R, 6)
        Recorded samples (y, theta, y', theta', Delta, hub accel) over the tail.
    fail_step : ndarray, shape (B,)
        Substep at which a run left the state bounds, -1 if it did not.
    final_state : ndarray, shape (B, 5)
        State at the end (the last good state of a failed run).
    V, C_Sh, theta_fp : ndarray, shape (B,)
        Speed [m/s], damper [N m s/rad] and free play [rad] of each run (constant runs).
    linear_growth_rate : ndarray, shape (B,)
        Largest real part of the steering-locked linear model's eigenvalues [1/s] at each
        run's V and C_Sh.  While it is negative the free-play response is bounded
        (docs/physics.md, section "Bounded below the linear critical speed"), so a growing
        envelope there is a slow transient toward a larger limit cycle ("unsettled"), not a
        divergence.
    """

    dt: float
    window_t: NDArray[np.float64]
    window_stats: NDArray[np.float64]
    tail_t: NDArray[np.float64]
    tail: NDArray[np.float64]
    fail_step: NDArray[np.int64]
    final_state: NDArray[np.float64]
    V: NDArray[np.float64]
    C_Sh: NDArray[np.float64]
    theta_fp: NDArray[np.float64]
    linear_growth_rate: NDArray[np.float64]

    @property
    def t_end(self) -> float:
        """Simulated time [s]."""
        return float(self.window_t[-1])

    @property
    def failed(self) -> NDArray[np.bool_]:
        """Runs that left the state bounds."""
        return self.fail_step >= 0

    def block_envelope(
        self, block_s: float = 0.25, channel: int = S_THETA
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Envelope (max over blocks of ~``block_s`` [s]) of a statistics channel, shape (B, nb).

        ``channel`` is a column of the window statistics (``STAT_INDEX[name]``); default
        max |theta|.
        """
        W = self.window_t.size
        win = float(self.window_t[0])
        per = max(1, int(round(block_s / win)))
        nb = W // per
        start = W - nb * per
        stats = self.window_stats[:, start:, channel].reshape(self.window_stats.shape[0], nb, per)
        t_b = self.window_t[start:].reshape(nb, per)[:, -1]
        return t_b, stats.max(axis=2)

    def steady_state(self, window_s: float = 1.0, **classify_kwargs: Any) -> list[SteadyMetrics]:
        """Steady metrics of every run over the last ``window_s`` seconds."""
        win = float(self.window_t[0])
        nw = max(1, int(round(window_s / win)))
        last = self.window_stats[:, -nw:, :]
        t_b, env = self.block_envelope()
        tail_sel = self.tail_t >= self.t_end - window_s - 0.5 * self.dt
        tail_dt = float(self.tail_t[1] - self.tail_t[0]) if self.tail_t.size > 1 else self.dt
        out = []
        for i in range(self.window_stats.shape[0]):
            failed = bool(self.fail_step[i] >= 0)
            label, rate = classify_envelope(t_b, env[i], failed=failed, **classify_kwargs)
            if label == "diverge" and not failed and self.linear_growth_rate[i] < 0.0:
                label = "unsettled"  # bounded while the linear system is stable
            if failed:
                out.append(SteadyMetrics(label, math.inf, math.inf, math.inf, math.inf, math.nan, rate,
                                         window_s))
                continue
            freq = dominant_frequency(self.tail[i, tail_sel, R_THETA], tail_dt) if self.tail.shape[1] else math.nan
            out.append(
                SteadyMetrics(
                    classification=label,
                    y_amplitude_m=float(last[i, :, S_Y].max()),
                    theta_amplitude_rad=float(last[i, :, S_THETA].max()),
                    delta_amplitude_m=float(last[i, :, S_DELTA].max()),
                    hub_accel_peak_g=float(last[i, :, S_HUB].max() / G0),
                    frequency_hz=freq,
                    growth_rate_per_s=rate,
                    window_s=window_s,
                )
            )
        return out


@dataclass(frozen=True)
class SimulationResult:
    """Time histories of one run (:func:`shimmy_env.physics.simulate`).

    Arrays are sampled every ``record_every`` substeps from t = 0; a failed run is
    truncated at its last good sample.

    Attributes
    ----------
    t : ndarray [s]
    y : ndarray [m]
        Strut lateral displacement.
    theta : ndarray [rad]
        Wheel swivel angle.
    y_dot : ndarray [m/s]
    theta_dot : ndarray [rad/s]
    Delta : ndarray [m]
        Tire lateral deflection.
    hub_accel : ndarray [m/s^2]
        Lateral acceleration of the wheel hub, y'' + L theta''.
    C_Sh : ndarray [N m s/rad]
        Damper coefficient applied at each sample.
    V : ndarray [m/s]
        Forward speed at each sample.
    params : NLGParams
    dt : float
        Integrator substep [s].
    failed : bool
        True if the run left the state bounds (|theta| > theta_limit, |y| > y_limit,
        or a non-finite value) and was stopped.
    batch : BatchResult
        The underlying window statistics (envelope) of the run.
    """

    t: NDArray[np.float64]
    y: NDArray[np.float64]
    theta: NDArray[np.float64]
    y_dot: NDArray[np.float64]
    theta_dot: NDArray[np.float64]
    Delta: NDArray[np.float64]
    hub_accel: NDArray[np.float64]
    C_Sh: NDArray[np.float64]
    V: NDArray[np.float64]
    params: NLGParams
    dt: float
    failed: bool
    batch: BatchResult = field(repr=False)

    @property
    def t_end(self) -> float:
        """Simulated time [s]."""
        return self.batch.t_end

    @property
    def state(self) -> NDArray[np.float64]:
        """Samples of the state vector, shape (N, 5)."""
        return np.stack([self.y, self.theta, self.y_dot, self.theta_dot, self.Delta], axis=1)

    @property
    def damper_moment(self) -> NDArray[np.float64]:
        """Damper moment C_Sh theta' [N m]."""
        return self.C_Sh * self.theta_dot

    @property
    def damper_power(self) -> NDArray[np.float64]:
        """Power dissipated by the damper C_Sh theta'^2 [W] (>= 0)."""
        return self.C_Sh * self.theta_dot**2

    def steady_state(self, window_s: float = 1.0, **classify_kwargs: Any) -> SteadyMetrics:
        """Steady-state metrics over the last ``window_s`` seconds."""
        return self.batch.steady_state(window_s, **classify_kwargs)[0]


@dataclass(frozen=True)
class SweepResult:
    """A grid of runs over speeds x free plays x damper values.

    Metric arrays have shape ``(n_speeds, n_free_play, n_c_sh)``.
    """

    speeds_mps: NDArray[np.float64]
    free_plays_rad: NDArray[np.float64]
    c_sh: NDArray[np.float64]
    t_end: float
    classification: NDArray[np.str_]
    theta_amplitude_rad: NDArray[np.float64]
    y_amplitude_m: NDArray[np.float64]
    delta_amplitude_m: NDArray[np.float64]
    hub_accel_peak_g: NDArray[np.float64]
    frequency_hz: NDArray[np.float64]
    growth_rate_per_s: NDArray[np.float64]
    params: NLGParams

    @property
    def speeds_kmh(self) -> NDArray[np.float64]:
        """Speeds [km/h]."""
        return self.speeds_mps * KMH_PER_MPS

    @property
    def class_codes(self) -> NDArray[np.int64]:
        """Classification as integer codes into :data:`CLASSES`."""
        lut = {c: i for i, c in enumerate(CLASSES)}
        return np.vectorize(lut.__getitem__)(self.classification).astype(np.int64)

    def rows(self) -> list[dict[str, Any]]:
        """Tidy rows (one per grid point), for CSV output."""
        out = []
        for i, v in enumerate(self.speeds_mps):
            for j, fp in enumerate(self.free_plays_rad):
                for k, c in enumerate(self.c_sh):
                    out.append(
                        {
                            "speed_kmh": float(v * KMH_PER_MPS),
                            "free_play_rad": float(fp),
                            "c_sh": float(c),
                            "classification": str(self.classification[i, j, k]),
                            "theta_amplitude_rad": float(self.theta_amplitude_rad[i, j, k]),
                            "theta_amplitude_over_fp": float(self.theta_amplitude_rad[i, j, k] / fp)
                            if fp > 0
                            else math.nan,
                            "y_amplitude_m": float(self.y_amplitude_m[i, j, k]),
                            "delta_amplitude_m": float(self.delta_amplitude_m[i, j, k]),
                            "hub_accel_peak_g": float(self.hub_accel_peak_g[i, j, k]),
                            "frequency_hz": float(self.frequency_hz[i, j, k]),
                            "growth_rate_per_s": float(self.growth_rate_per_s[i, j, k]),
                        }
                    )
        return out
