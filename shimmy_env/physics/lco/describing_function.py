"""Describing-function (single-harmonic balance) estimate of the free-play limit cycles.

The dead zone of eq. (3), driven by theta = A sin(w t), has the classic describing function

    N(A) = K_theta (1 - (2/pi) (asin(fp/A) + (fp/A) sqrt(1 - (fp/A)^2)))   for A > fp, else 0,

(``fp`` = theta_fp).  An LCO of amplitude A exists at the speed V where the linear system with
K_theta replaced by N(A) has a pure imaginary pair: V_df(A), the critical speed of the
equivalent linear system.  N rises from 0 (A = fp: the steering-free V_cr) to K_theta
(A -> inf: the linear V_cr).  The LCO is stable where dV_df/dA > 0 (a larger amplitude needs
a higher speed, so at fixed V a perturbation outward meets a stable equivalent system and
decays back), unstable where dV_df/dA < 0; local extrema of V_df(A) are the DF's folds.

The state matrix is linear in K_theta, so the equivalent matrix is
``A_gap + (N / K_theta) (A_out - A_gap)`` (:func:`..model.state_matrix` both ways).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..model import state_matrix
from ..params import KMH, NLGParams
from .continuation import Branch
from .shooting import describing_function

__all__ = ["DFBranch", "df_branch", "df_speed", "df_speed_error"]


@dataclass(frozen=True)
class DFBranch:
    """The describing-function LCO curve at one C_Sh.

    Attributes
    ----------
    theta_amplitude_rel : ndarray
        A / theta_fp [-], increasing.
    V : ndarray
        V_df(A) [m/s] (nan where no crossing was found).
    frequency_hz : ndarray
        Frequency of the critical pair [Hz].
    stable : ndarray of bool
        dV_df / dA > 0.
    folds_kmh : tuple of float
        Local extrema of V_df(A) [km/h].
    C_Sh : float
        Damper [N m s/rad].
    """

    theta_amplitude_rel: NDArray[np.float64]
    V: NDArray[np.float64]
    frequency_hz: NDArray[np.float64]
    stable: NDArray[np.bool_]
    folds_kmh: tuple[float, ...]
    C_Sh: float

    @property
    def speeds_kmh(self) -> NDArray[np.float64]:
        """V_df [km/h]."""
        return self.V / KMH

    def speed_at(self, amp_rel: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """V_df [m/s] at amplitudes ``amp_rel`` (interpolated in log amplitude)."""
        la = np.log(np.asarray(amp_rel, dtype=float) - 1.0 + 1e-300)
        return np.interp(la, np.log(self.theta_amplitude_rel - 1.0), self.V)


class _Equivalent:
    def __init__(self, params: NLGParams, C_Sh: float) -> None:
        self.A0g = state_matrix(params, 0.0, C_Sh=C_Sh, steering_free=True)
        self.A0o = state_matrix(params, 0.0, C_Sh=C_Sh)
        self.dA = state_matrix(params, 1.0, C_Sh=C_Sh) - self.A0o  # affine in V, same for both

    def growth(self, n: float, V: float) -> tuple[float, float]:
        A = self.A0g + n * (self.A0o - self.A0g) + V * self.dA
        lam = np.linalg.eigvals(A)
        k = int(np.argmax(lam.real))
        return float(lam[k].real), float(abs(lam[k].imag))


def df_speed(eq: _Equivalent, n: float, v_lo: float, v_hi: float, step: float) -> tuple[float, float]:
    """Lowest V in [v_lo, v_hi] [m/s] where the equivalent system with N = n K_theta goes unstable."""
    prev_v, prev_g = v_lo, eq.growth(n, v_lo)[0]
    if prev_g >= 0:
        return math.nan, math.nan
    v = v_lo
    while v < v_hi:
        v = min(v_hi, v + step)
        g = eq.growth(n, v)[0]
        if g >= 0:
            vc = brentq(lambda x: eq.growth(n, x)[0], prev_v, v, xtol=1e-9, rtol=1e-13)
            return float(vc), eq.growth(n, vc)[1] / (2 * math.pi)
        prev_v = v
    return math.nan, math.nan


def df_branch(params: NLGParams, C_Sh: float | None = None, *, amp_max: float = 1e3, n_amp: int = 400
              ) -> DFBranch:
    """V_df(A) on a logarithmic grid of A / theta_fp in (1, ``amp_max``].

    Parameters
    ----------
    params : NLGParams
    C_Sh : float, optional
        Damper [N m s/rad]; default ``params.C_Sh``.
    amp_max : float
        Largest amplitude ratio A / theta_fp.
    n_amp : int
        Number of amplitudes (log-spaced in A / theta_fp - 1 from 1e-4).
    """
    c_sh = params.C_Sh if C_Sh is None else float(C_Sh)
    eq = _Equivalent(params, c_sh)
    amps = 1.0 + np.logspace(-4, math.log10(amp_max - 1.0), n_amp)
    V = np.full(n_amp, math.nan)
    f = np.full(n_amp, math.nan)
    v_top = 4000 * KMH
    prev = math.nan
    for i, a in enumerate(amps):
        n = float(describing_function(a))
        if math.isfinite(prev):  # follow the curve: search near the previous root first
            lo = max(0.5 * KMH, prev - 20 * KMH)
            V[i], f[i] = df_speed(eq, n, lo, prev + 20 * KMH, 0.5 * KMH)
        if not math.isfinite(V[i]):
            V[i], f[i] = df_speed(eq, n, 0.5 * KMH, v_top, 2 * KMH)
        prev = V[i]
    dV = np.gradient(V, np.log(amps - 1.0))
    stable = dV > 0
    folds = tuple(float(0.5 * (V[i] + V[i + 1]) / KMH) for i in range(n_amp - 1)
                  if np.isfinite(dV[i]) and np.isfinite(dV[i + 1]) and dV[i] * dV[i + 1] < 0)
    return DFBranch(amps, V, f, stable, folds, c_sh)


def df_speed_error(df: DFBranch, branches: Sequence[Branch]) -> dict[str, NDArray[np.float64]]:
    """Speed error of the describing function at the exact orbits' amplitudes.

    For every point of the symmetric exact branches: ``V_df(A) - V`` [km/h] at the same
    amplitude A (V_df is single-valued in A).

    Returns
    -------
    dict
        ``speeds_kmh`` (exact V), ``theta_amplitude_rel`` and ``error_kmh`` arrays, ordered
        by amplitude.
    """
    V = np.concatenate([b.speeds_kmh for b in branches if b.symmetric] or [np.zeros(0)])
    A = np.concatenate([b.theta_amplitude_rel for b in branches if b.symmetric] or [np.zeros(0)])
    ok = (A > df.theta_amplitude_rel[0]) & (A <= df.theta_amplitude_rel[-1])
    V, A = V[ok], A[ok]
    order = np.argsort(A)
    V, A = V[order], A[order]
    return {"speeds_kmh": V, "theta_amplitude_rel": A, "error_kmh": df.speed_at(A) / KMH - V}
