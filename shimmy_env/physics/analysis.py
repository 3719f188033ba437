"""Linear stability analysis and steady-state metrics of simulated responses.

* Eigenvalues of the linear model (:func:`eigen_analysis`) and the linear critical
  shimmy speed by bisection (:func:`critical_speed`), steering locked (K_theta) or
  steering free (K_theta = 0: the linearisation inside the free-play gap, whose critical
  speed is the lower edge of the limit-cycle zone, paper section III).
* Steady-state metrics over the last second of a run (amplitudes, peak hub lateral
  acceleration in g, dominant frequency) and the classification of a response as
  ``decay`` / ``lco`` / ``diverge`` / ``unsettled`` from the trend of its envelope.

These functions work on plain arrays, so the simulation results, the sweeps and the
environment's evaluation all measure with the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from .model import state_matrix
from .params import KMH, NLGParams

__all__ = [
    "G0",
    "ModalResult",
    "CriticalSpeed",
    "eigen_analysis",
    "critical_speed",
    "max_growth_rate",
    "dominant_frequency",
    "envelope_trend",
    "classify_envelope",
    "CLASSES",
]

#: Standard gravity [m/s^2], for accelerations in g.
G0 = 9.80665

#: Response classes, in the order used for integer codes.
CLASSES: tuple[str, ...] = ("decay", "lco", "diverge", "unsettled")


@dataclass(frozen=True)
class ModalResult:
    """Eigen-analysis of the linear model at one speed.

    Attributes
    ----------
    eigenvalues : ndarray of complex, shape (5,)
        Eigenvalues of the state matrix [1/s], sorted by decreasing real part.
    frequency_hz : ndarray, shape (5,)
        Damped frequencies |Im(lambda)| / 2 pi [Hz].
    damping_ratio : ndarray, shape (5,)
        -Re(lambda) / |lambda| [-] (negative: growing mode).
    speed_mps : float
        Forward speed [m/s].
    """

    eigenvalues: NDArray[np.complex128]
    frequency_hz: NDArray[np.float64]
    damping_ratio: NDArray[np.float64]
    speed_mps: float

    @property
    def stable(self) -> bool:
        """True if every eigenvalue has a negative real part."""
        return bool(np.all(self.eigenvalues.real < 0.0))

    @property
    def critical_mode(self) -> int:
        """Index of the least-damped oscillatory mode (largest real part)."""
        return 0


@dataclass(frozen=True)
class CriticalSpeed:
    """Linear critical shimmy speed.

    Attributes
    ----------
    speed_mps, speed_kmh : float
        Lowest speed at which an eigenvalue crosses into the right half plane
        [m/s], [km/h]; ``inf`` if none below the search limit.
    frequency_hz : float
        Frequency of the crossing mode [Hz] (nan if none).
    steering_free : bool
        Whether K_theta was set to 0.
    C_Sh : float
        Damper coefficient used [N m s/rad].
    """

    speed_mps: float
    speed_kmh: float
    frequency_hz: float
    steering_free: bool
    C_Sh: float


def eigen_analysis(
    params: NLGParams, V: float, *, C_Sh: float | None = None, steering_free: bool = False
) -> ModalResult:
    """Eigenvalues, frequencies and damping ratios of the linear model at speed ``V`` [m/s]."""
    lam = np.linalg.eigvals(state_matrix(params, V, C_Sh=C_Sh, steering_free=steering_free)).astype(np.complex128)
    order = np.argsort(-lam.real, kind="stable")
    lam = lam[order]
    mag = np.abs(lam)
    zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
    return ModalResult(lam, np.abs(lam.imag) / (2 * math.pi), zeta, float(V))


def max_growth_rate(
    params: NLGParams, V: float, *, C_Sh: float | None = None, steering_free: bool = False
) -> float:
    """Largest real part of the eigenvalues [1/s] at speed ``V`` [m/s]."""
    A = state_matrix(params, V, C_Sh=C_Sh, steering_free=steering_free)
    return float(np.linalg.eigvals(A).real.max())


def critical_speed(
    params: NLGParams,
    *,
    C_Sh: float | None = None,
    steering_free: bool = False,
    v_max_kmh: float = 2000.0,
    grid_kmh: float = 2.0,
    tol_kmh: float = 1e-3,
) -> CriticalSpeed:
    """Linear critical shimmy speed: the lowest speed with a growing eigenvalue.

    The speed range (0, ``v_max_kmh``] is scanned on a grid of ``grid_kmh`` and the first
    stable-to-unstable bracket is refined by Brent's method to ``tol_kmh`` (well inside the
    0.01 km/h the paper comparison needs).

    Parameters
    ----------
    params : NLGParams
    C_Sh : float, optional
        Damper coefficient [N m s/rad]; default ``params.C_Sh``.
    steering_free : bool
        K_theta = 0 (inside the free-play gap).
    v_max_kmh, grid_kmh, tol_kmh : float
        Search limit, scan step and final tolerance [km/h].
    """
    if not (v_max_kmh > 0 and grid_kmh > 0 and tol_kmh > 0):
        raise ValueError(
            f"v_max_kmh={v_max_kmh}, grid_kmh={grid_kmh}, tol_kmh={tol_kmh} must all be > 0"
        )
    c_sh = params.C_Sh if C_Sh is None else float(C_Sh)

    def g(v_kmh: float) -> float:
        return max_growth_rate(params, v_kmh * KMH, C_Sh=c_sh, steering_free=steering_free)

    grid = np.arange(grid_kmh, v_max_kmh + grid_kmh, grid_kmh)
    prev_v, prev_g = 1e-3, g(1e-3)
    if prev_g >= 0.0:
        lam = eigen_analysis(params, prev_v * KMH, C_Sh=c_sh, steering_free=steering_free)
        return CriticalSpeed(prev_v * KMH, prev_v, float(lam.frequency_hz[0]), steering_free, c_sh)
    for v in grid:
        gv = g(float(v))
        if gv >= 0.0:
            vc = brentq(g, prev_v, float(v), xtol=tol_kmh, rtol=1e-12)
            lam = eigen_analysis(params, vc * KMH, C_Sh=c_sh, steering_free=steering_free)
            return CriticalSpeed(vc * KMH, float(vc), float(lam.frequency_hz[0]), steering_free, c_sh)
        prev_v, prev_g = float(v), gv
    return CriticalSpeed(math.inf, math.inf, math.nan, steering_free, c_sh)


# ---------------------------------------------------------------------- time-domain
def dominant_frequency(x: ArrayLike, dt: float) -> float:
    """Dominant frequency [Hz] of a uniformly sampled signal.

    Mean removed, Hann window, zero padding to at least 8x the length, and a parabolic
    fit of the log spectrum around the peak.  Returns nan for a (numerically) constant
    signal or fewer than 8 samples.
    """
    sig: NDArray[np.float64] = np.asarray(x, dtype=np.float64)
    n = sig.size
    if n < 8 or not np.all(np.isfinite(sig)):
        return math.nan
    sig = sig - sig.mean()
    if not np.any(np.abs(sig) > 1e-300):
        return math.nan
    nfft = 1 << int(math.ceil(math.log2(8 * n)))
    spec = np.abs(np.fft.rfft(sig * np.hanning(n), nfft))
    k = int(np.argmax(spec[1:])) + 1
    if spec[k] <= 0.0:
        return math.nan
    if 1 <= k < spec.size - 1 and spec[k - 1] > 0 and spec[k + 1] > 0:
        a, b, c = np.log(spec[k - 1]), np.log(spec[k]), np.log(spec[k + 1])
        den = a - 2 * b + c
        shift = 0.5 * (a - c) / den if den != 0 else 0.0
    else:
        shift = 0.0
    return float((k + shift) / (nfft * dt))


def envelope_trend(t: ArrayLike, env: ArrayLike) -> float:
    """Exponential growth rate [1/s] of an envelope: slope of log(env) against t."""
    t = np.asarray(t, dtype=float)
    e = np.log(np.maximum(np.asarray(env, dtype=float), 1e-300))
    if t.size < 2:
        return math.nan
    tc = t - t.mean()
    den = float(np.dot(tc, tc))
    return float(np.dot(tc, e - e.mean()) / den) if den > 0 else math.nan


def classify_envelope(
    t_block: ArrayLike,
    env_block: ArrayLike,
    *,
    failed: bool = False,
    startup_s: float = 0.25,
    trend_s: float = 4.0,
    rate_tol: float = 0.02,
    rest_ratio: float = 1e-8,
) -> tuple[str, float]:
    """Classify a response from its block envelope (max |theta| per block).

    Parameters
    ----------
    t_block : array
        End time of each envelope block [s].
    env_block : array
        Peak |theta| in each block [rad] (any amplitude measure works).
    failed : bool
        The run left the state bounds (a divergence).
    startup_s : float
        Start-up transient excluded from the trend [s] (docs/physics.md, section "Slow transients near the zone edges").
    trend_s : float
        Length of the final stretch whose envelope trend decides [s]; at most half of
        the run after the start-up is used.
    rate_tol : float
        Growth rates within +-rate_tol [1/s] count as steady.
    rest_ratio : float
        An envelope that fell below ``rest_ratio`` times its maximum is at rest: decay.

    Returns
    -------
    (label, rate) : (str, float)
        One of :data:`CLASSES`, and the fitted growth rate [1/s] over the final stretch.

    Notes
    -----
    The final stretch is split in halves; the label needs both halves to agree with
    the overall trend (both decaying, both steady, or both growing), otherwise the
    response is still in a slow transient and is ``unsettled`` (e.g. near 65 km/h, whose
    growth or decay rates are ~0.3 1/s: docs/physics.md, section "Slow transients near the zone edges").
    """
    t = np.asarray(t_block, dtype=float)
    e = np.asarray(env_block, dtype=float)
    if failed:
        return "diverge", math.nan
    keep = t > startup_s
    t, e = t[keep], e[keep]
    if t.size < 4:
        return "unsettled", math.nan
    emax = float(e.max())
    if emax <= 0.0 or e[-1] <= rest_ratio * emax:
        return "decay", envelope_trend(t[-4:], e[-4:]) if e[-1] > 0 else -math.inf
    span = min(trend_s, 0.5 * (t[-1] - t[0]))
    sel = t >= t[-1] - span
    ts, es = t[sel], e[sel]
    if ts.size < 4:
        ts, es = t[-4:], e[-4:]
    rate = envelope_trend(ts, es)
    half = ts.size // 2
    r1 = envelope_trend(ts[:half + 1], es[:half + 1])
    r2 = envelope_trend(ts[half:], es[half:])

    def cls(r: float) -> int:
        return -1 if r < -rate_tol else (1 if r > rate_tol else 0)

    c, c1, c2 = cls(rate), cls(r1), cls(r2)
    if c == c1 == c2:
        return ("decay", "lco", "diverge")[c + 1], rate
    return "unsettled", rate
