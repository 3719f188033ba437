"""Observation scaling of ``NLGShimmy-v0``: a signed-log (asinh) map to O(1).

The swivel angle of interest spans five decades (theta ~ 1e-5 ... 1e-1 rad across the
free-play range and from a suppressed gear to a large limit cycle), so a linear scaling
would either saturate or hide small oscillations.  Each physical channel x is mapped to

    s(x) = asinh(x / x0) / asinh(x_max / x0)        in [-1, 1] for |x| <= x_max

which is linear (s ~ x / (x0 A)) for |x| << x0, logarithmic above, odd and exactly
invertible (:meth:`ObservationCodec.decode`).  ``x0`` is the resolution scale of the
channel (theta0 = 1e-6 rad, and the matching scales of the other channels for a
~20 Hz oscillation of that swivel amplitude); ``x_max`` is where it reaches 1 (the
physical-failure bounds of the environment).  Values beyond x_max are clipped to +-1.

Speed and damper enter linearly: V / V_ref and C_Sh / C_max.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ObservationCodec", "STATE_OBS_NAMES", "SENSOR_OBS_NAMES"]

#: Observation entries in ``observation_mode="state"``.
STATE_OBS_NAMES = ("y", "theta", "y_dot", "theta_dot", "Delta", "V", "C_Sh")
#: Observation entries in ``observation_mode="sensor"``.
SENSOR_OBS_NAMES = ("hub_accel", "theta", "theta_dot", "V", "C_Sh")


@dataclass(frozen=True)
class ObservationCodec:
    """Encode physical values to observations and back.

    Parameters
    ----------
    L : float
        Caster length [m] (sets the lateral scales from the angular ones).
    c_max : float
        Upper damper bound [N m s/rad] (C_Sh observation = C_Sh / c_max).
    theta0 : float
        Resolution scale of theta [rad].
    theta_max : float
        Saturation of theta [rad].
    omega_ref : float
        Reference angular frequency for rate scales [rad/s] (2 pi 20 Hz).
    V_ref : float
        Speed scale [m/s] (V observation = V / V_ref).
    """

    L: float = 0.075
    c_max: float = 200.0
    theta0: float = 1e-6
    theta_max: float = 0.5
    omega_ref: float = 2.0 * math.pi * 20.0
    V_ref: float = 100.0

    def __post_init__(self) -> None:
        for name in ("L", "c_max", "theta0", "theta_max", "omega_ref", "V_ref"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"ObservationCodec.{name} = {v!r} must be finite and > 0")
        if self.theta_max <= self.theta0:
            raise ValueError(f"theta_max = {self.theta_max} must exceed theta0 = {self.theta0}")

    def scales(self) -> dict[str, tuple[float, float]]:
        """(x0, x_max) of every log-scaled channel, in SI units."""
        t0, tm, w, L = self.theta0, self.theta_max, self.omega_ref, self.L
        return {
            "y": (L * t0, L * tm),
            "theta": (t0, tm),
            "y_dot": (L * w * t0, L * w * tm),
            "theta_dot": (w * t0, w * tm),
            "Delta": (L * t0, L * tm),
            "hub_accel": (L * w * w * t0, L * w * w * tm),
        }

    def _x0_A(self, names: tuple[str, ...]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        sc = self.scales()
        x0 = np.array([sc[n][0] for n in names])
        A = np.array([math.asinh(sc[n][1] / sc[n][0]) for n in names])
        return x0, A

    def encode_log(self, x: NDArray[np.float64], names: tuple[str, ...]) -> NDArray[np.float64]:
        """s = clip(asinh(x / x0) / A, -1, 1) for channels ``names`` (last axis of x)."""
        x0, A = self._x0_A(names)
        return np.clip(np.arcsinh(np.asarray(x, dtype=float) / x0) / A, -1.0, 1.0)

    def decode_log(self, s: NDArray[np.floating], names: tuple[str, ...]) -> NDArray[np.float64]:
        """Inverse of :meth:`encode_log` (exact up to float rounding, inside saturation)."""
        x0, A = self._x0_A(names)
        return x0 * np.sinh(np.asarray(s, dtype=float) * A)

    def encode_state(self, x: NDArray[np.float64], V: NDArray[np.float64],
                     c_sh: NDArray[np.float64]) -> NDArray[np.float32]:
        """State-mode observation from states ``x`` (..., 5), V [m/s] and C_Sh [N m s/rad]."""
        x = np.asarray(x, dtype=float)
        out = np.empty(x.shape[:-1] + (7,), dtype=np.float32)
        out[..., :5] = self.encode_log(x, STATE_OBS_NAMES[:5])
        out[..., 5] = np.asarray(V) / self.V_ref
        out[..., 6] = np.asarray(c_sh) / self.c_max
        return out

    def encode_sensor(self, hub_accel: NDArray[np.float64], theta: NDArray[np.float64],
                      theta_dot: NDArray[np.float64], V: NDArray[np.float64],
                      c_sh: NDArray[np.float64]) -> NDArray[np.float32]:
        """Sensor-mode observation from hub lateral acceleration [m/s^2], theta [rad],
        theta' [rad/s], V [m/s] and C_Sh [N m s/rad] (noise-free)."""
        phys = np.stack(np.broadcast_arrays(np.asarray(hub_accel, dtype=float), np.asarray(theta, dtype=float),
                                            np.asarray(theta_dot, dtype=float)), axis=-1)
        out = np.empty(phys.shape[:-1] + (5,), dtype=np.float32)
        out[..., :3] = self.encode_log(phys, SENSOR_OBS_NAMES[:3])
        out[..., 3] = np.asarray(V) / self.V_ref
        out[..., 4] = np.asarray(c_sh) / self.c_max
        return out

    def decode(self, obs: NDArray[np.floating], mode: str = "state") -> dict[str, NDArray[np.float64]]:
        """Physical values (SI) from an observation (or a batch, last axis = entries).

        ``mode="state"`` gives y, theta, y_dot, theta_dot, Delta, V, C_Sh;
        ``mode="sensor"`` gives hub_accel, theta, theta_dot, V, C_Sh.
        """
        if mode not in ("state", "sensor"):
            raise ValueError(f"mode = {mode!r} must be 'state' or 'sensor'")
        o = np.asarray(obs, dtype=np.float64)
        names = STATE_OBS_NAMES if mode == "state" else SENSOR_OBS_NAMES
        if o.shape[-1] != len(names):
            raise ValueError(f"observation has {o.shape[-1]} entries; mode {mode!r} has {len(names)}")
        n_log = len(names) - 2
        phys = self.decode_log(o[..., :n_log], names[:n_log])
        out = {n: phys[..., i] for i, n in enumerate(names[:n_log])}
        out["V"] = o[..., n_log] * self.V_ref
        out["C_Sh"] = o[..., n_log + 1] * self.c_max
        return out
