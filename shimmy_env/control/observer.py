"""Clipped-optimal damping from the sensors: a steady-state Kalman filter on the in-gap linear
model feeding the clipped-optimal law (``clipped_kf``).

The realistic track (``NLGShimmyRealistic-v0``, sensor observations) gives no y, y' or
Delta; this law estimates the full state [y, theta, y', theta', Delta] from what the
aircraft measures and applies :class:`~shimmy_env.control.laws.ClippedOptimalController`'s
law to the estimate.

Model (per speed V and damper C, :func:`shimmy_env.physics.state_matrix`, steering free:
the dynamics inside the free-play gap)::

    x_{k+1} = Ad(V, C) x_k + w_k,     Ad = expm(A(V, C) T)
    z_k     = H(V, C) x_k + v_k,      z = (hub accel y'' + L theta'', theta, theta')

with H's acceleration row ``A[y'] + L A[theta']`` (the derivative rows of A).  Measurement
noise R: the sensor data-sheet values of the realistic preset (5 mg, 5e-5 rad plus the
16-bit encoder's quantisation q^2/12, 3e-3 rad/s), times ``r_scale``.  Process noise Q:
white accelerations of ``proc`` x (the free-play contact torque a limit cycle of one
theta_ref = 1e-3 rad would add, K_theta 1e-3 / I) on theta' and of the runway track
(its rms 3e-5 m per step) on Delta.  The steady-state gains (discrete Riccati equation) are
tabulated every 5 km/h and at 9 damper values from c_min to c_max and used at the nearest
node.  The measurement update uses the applied C_Sh the env reports (the C_Sh channel); the
prediction uses the damper of the coming step, C_Sh + (1 - exp(-T / tau_s)) (command - C_Sh).

Measures: hub lateral acceleration, swivel angle, swivel rate, V and C_Sh (sensor mode);
it never uses theta_fp.  It keeps one estimate per env (``predict`` returns it as the
recurrent state and resets it where ``episode_start`` is set).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm, solve_discrete_are

from ..physics import G0, KMH, STATE_NAMES
from .base import Controller, ControllerConfig
from .design import _affine_state_matrices, lqr_gain_table

__all__ = ["ClippedKalmanController"]

_I = {n: i for i, n in enumerate(STATE_NAMES)}
#: Sensor data-sheet values the filter is designed for (the realistic preset's): accelerometer
#: [m/s^2], encoder noise [rad], encoder quantum (16 bit) [rad], gyro [rad/s].
_SIGMA_ACC, _SIGMA_TH, _Q_TH, _SIGMA_TD = 0.005 * G0, 5e-5, 2.0 * math.pi / 2**16, 3e-3
_N_C = 9


class ClippedKalmanController(Controller):
    """Clipped-optimal law on a steady-state Kalman estimate from the sensors (module docstring).

    Parameters
    ----------
    q : float
        LQR state weight of the clipped-optimal law [-], > 0 (default 0.1).
    proc : float
        Process-noise scale [-], > 0 (default 1).
    r_scale : float
        Measurement-noise scale [-], > 0 (default 1).
    lead_s : float
        Prediction horizon of the law [s], in [0, 1] (default 0.008, about half the realistic
        damper's 15 ms lag, chosen on the tuning speeds and free plays: 0 and 0.015-0.025 lose
        the high speeds): the clipped-optimal law is applied to the estimate propagated
        ``lead_s`` ahead by the in-gap model, so that the lagging damper realises the command
        when it is due.
    tau_s : float
        Damper lag the filter's prediction assumes [s], >= 0 (default 0.015, the realistic
        preset's; 0: ideal damper).
    config : ControllerConfig, optional
        Must be in sensor mode.
    """

    kind = "clipped_kf"
    measures = ("hub_accel", "theta", "theta_dot", "V", "C_Sh")
    supports_batch = True

    def __init__(self, q: float = 0.1, proc: float = 1.0, r_scale: float = 1.0, lead_s: float = 0.008,
                 tau_s: float = 0.015, config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        for name, val in (("q", q), ("proc", proc), ("r_scale", r_scale)):
            if not (math.isfinite(float(val)) and float(val) > 0.0):
                raise ValueError(f"clipped_kf {name} = {val!r} must be a finite number > 0")
        if not (math.isfinite(float(lead_s)) and 0.0 <= float(lead_s) <= 1.0):
            raise ValueError(f"clipped_kf lead_s = {lead_s!r} must be in [0, 1] s")
        if not (math.isfinite(float(tau_s)) and float(tau_s) >= 0.0):
            raise ValueError(f"clipped_kf tau_s = {tau_s!r} must be a finite number >= 0 [s]")
        self.q, self.proc, self.r_scale, self.lead_s = float(q), float(proc), float(r_scale), float(lead_s)
        self.tau_s = float(tau_s)
        cfg = self.config
        p = cfg.params
        self._v_lqr, self._k_lqr = lqr_gain_table(p, cfg.c_min, cfg.c_max, cfg.max_speed_kmh, self.q)
        A0, AV, AC = _affine_state_matrices(p, True)
        T = cfg.control_period_s
        self._alpha = 1.0 if self.tau_s == 0.0 else -math.expm1(-T / self.tau_s)
        self._v_tab = np.r_[1.0, np.arange(5.0, cfg.max_speed_kmh + 5.0, 5.0)]
        self._c_tab = np.linspace(cfg.c_min, cfg.c_max, _N_C)
        nV, nC = self._v_tab.size, self._c_tab.size
        self._Ad = np.zeros((nV, nC, 5, 5))
        self._H = np.zeros((nV, nC, 3, 5))
        self._Kf = np.zeros((nV, nC, 5, 3))
        self._lead = np.zeros((nV, nC, 5, 5))
        R = self.r_scale * np.diag([_SIGMA_ACC**2, _SIGMA_TH**2 + _Q_TH**2 / 12.0, _SIGMA_TD**2])
        Qd = np.zeros((5, 5))
        a_contact = p.K_theta * 1e-3 / p.I  # [rad/s^2]
        Qd[_I["theta_dot"], _I["theta_dot"]] = (self.proc * a_contact * T) ** 2
        Qd[_I["Delta"], _I["Delta"]] = (self.proc * 3e-5) ** 2
        Qd[_I["y_dot"], _I["y_dot"]] = (self.proc * p.L * a_contact * T) ** 2
        Qd += 1e-30 * np.eye(5)
        for i, v in enumerate(self._v_tab):
            for j, c in enumerate(self._c_tab):
                A = A0 + v * KMH * AV + c * AC
                Ad = expm(A * T)
                H = np.zeros((3, 5))
                H[0] = A[_I["y_dot"]] + p.L * A[_I["theta_dot"]]
                H[1, _I["theta"]] = 1.0
                H[2, _I["theta_dot"]] = 1.0
                self._Ad[i, j], self._H[i, j] = Ad, H
                self._lead[i, j] = expm(A * self.lead_s)
                try:
                    P = solve_discrete_are(Ad.T, H.T, Qd, R)
                    self._Kf[i, j] = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
                except (np.linalg.LinAlgError, ValueError):
                    self._Kf[i, j] = np.nan
        bad = ~np.all(np.isfinite(self._Kf), axis=(2, 3))
        if bad.all():
            raise RuntimeError("clipped_kf: the Kalman design failed at every node")
        if bad.any():  # fill a failed node from the nearest good one in the same damper column
            for jc in range(nC):
                good = np.flatnonzero(~bad[:, jc])
                for iv in np.flatnonzero(bad[:, jc]).tolist():
                    self._Kf[iv, jc] = self._Kf[good[np.argmin(np.abs(good - iv))], jc] if good.size else 0.0

    @property
    def spec(self) -> str:
        return (f"clipped_kf:q={self.q:g},proc={self.proc:g},r_scale={self.r_scale:g},lead_s={self.lead_s:g},"
                f"tau_s={self.tau_s:g}")

    def _nodes(self, V: NDArray[np.float64], C: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        iv = np.clip(np.rint((V / KMH - 5.0) / 5.0).astype(np.intp) + 1, 0, self._v_tab.size - 1)
        iv = np.where(V / KMH < 3.0, 0, iv)
        dc = (self._c_tab[-1] - self._c_tab[0]) / (self._c_tab.size - 1)
        ic = np.clip(np.rint((C - self._c_tab[0]) / dc).astype(np.intp), 0, self._c_tab.size - 1)
        return iv, ic

    def estimate(self, phys: dict[str, NDArray[np.float64]], prior: NDArray[np.float64] | None,
                 start: NDArray[np.bool_]) -> NDArray[np.float64]:
        """Posterior estimate x_k (N, 5) from the measurements ``phys`` (taken with the applied
        damper C_Sh of the step that just ended) and the prior of this step (None or rows with
        ``start``: the measured theta, theta' and zeros)."""
        n = phys["V"].shape[0]
        z = np.stack([phys["hub_accel"], phys["theta"], phys["theta_dot"]], axis=-1)
        x0 = np.zeros((n, 5))
        x0[:, _I["theta"]] = phys["theta"]
        x0[:, _I["theta_dot"]] = phys["theta_dot"]
        xm = x0 if prior is None or prior.shape != (n, 5) else np.where(start[:, None], x0, prior)
        iv, ic = self._nodes(phys["V"], phys["C_Sh"])
        H, Kf = self._H[iv, ic], self._Kf[iv, ic]
        innov = z - np.einsum("nij,nj->ni", H, xm)
        return np.asarray(xm + np.einsum("nij,nj->ni", Kf, innov))

    def damping(self, phys: Any) -> NDArray[np.float64]:  # pragma: no cover - predict() is the entry point
        x = self.estimate(phys, None, np.ones(phys["V"].shape[0], dtype=bool))
        return self._clip(x, phys["V"])

    def _clip(self, x: NDArray[np.float64], V: NDArray[np.float64]) -> NDArray[np.float64]:
        v = V / KMH
        K = np.stack([np.interp(v, self._v_lqr, self._k_lqr[:, j]) for j in range(5)], axis=-1)
        u = -np.einsum("nj,nj->n", K, x)
        td = x[:, _I["theta_dot"]]
        cfg = self.config
        same = (u * td > 0.0) & (np.abs(td) > 1e-300)
        c_extra = np.divide(u, td, out=np.zeros_like(u), where=same)
        return np.asarray(np.clip(cfg.c_min + c_extra, cfg.c_min, cfg.c_max))

    def predict(self, observation: ArrayLike, state: Any = None, episode_start: NDArray[np.bool_] | None = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        """Actions (N, 1) for observations (N, n_obs) (or (1,) for one (n_obs,)); ``state`` is the
        (N, 5) prior estimate of every env (None at the start)."""
        o = np.asarray(observation, dtype=np.float64)
        single = o.ndim == 1
        if single:
            o = o[None]
        n = o.shape[0]
        start = np.ones(n, dtype=bool) if episode_start is None else np.asarray(episode_start, dtype=bool).reshape(n)
        phys = self.decode(o)
        x = self.estimate(phys, state if isinstance(state, np.ndarray) else None, start)
        iv, ic = self._nodes(phys["V"], phys["C_Sh"])
        xl = np.einsum("nij,nj->ni", self._lead[iv, ic], x) if self.lead_s > 0.0 else x
        c = self._clip(xl, phys["V"])
        c = np.where(np.isfinite(c), c, self.config.c_max)
        # the damper the next step applies (first-order lag tau_s towards the command) sets the prediction
        c_next = phys["C_Sh"] + self._alpha * (c - phys["C_Sh"])
        iv, ic = self._nodes(phys["V"], c_next)
        prior = np.einsum("nij,nj->ni", self._Ad[iv, ic], x)
        a = self.action_from_c_sh(c)[:, None]
        return (a[0] if single else a), prior
