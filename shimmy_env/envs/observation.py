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
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .layout import LOG, OBS_CHANNELS, OBSERVATION_MODES, SENSOR_OBS_NAMES, SPEED, STATE_OBS_NAMES

__all__ = ["ObservationCodec", "STATE_OBS_NAMES", "SENSOR_OBS_NAMES"]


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

    def encode(self, values: Mapping[str, ArrayLike], mode: str = "state") -> NDArray[np.float32]:
        """Noise-free observation of ``mode`` from the physical values (SI) of its channels,
        by name (:data:`~shimmy_env.envs.layout.OBS_CHANNELS`; arrays broadcast)."""
        chs = OBS_CHANNELS[self._mode(mode)]
        cols = np.broadcast_arrays(*(np.asarray(values[c.name], dtype=float) for c in chs))
        out = np.empty(cols[0].shape + (len(chs),), dtype=np.float32)
        for j, c in enumerate(chs):
            if c.kind == LOG:
                out[..., j] = self.encode_log(cols[j][..., None], (c.name,))[..., 0]
            else:
                out[..., j] = cols[j] / (self.V_ref if c.kind == SPEED else self.c_max)
        return out

    def encode_state(self, x: NDArray[np.float64], V: NDArray[np.float64],
                     c_sh: NDArray[np.float64]) -> NDArray[np.float32]:
        """State-mode observation from states ``x`` (..., 5), V [m/s] and C_Sh [N m s/rad]."""
        x = np.asarray(x, dtype=float)
        values = {n: x[..., i] for i, n in enumerate(("y", "theta", "y_dot", "theta_dot", "Delta"))}
        return self.encode({**values, "V": V, "C_Sh": c_sh}, "state")

    def encode_sensor(self, hub_accel: NDArray[np.float64], theta: NDArray[np.float64],
                      theta_dot: NDArray[np.float64], V: NDArray[np.float64],
                      c_sh: NDArray[np.float64]) -> NDArray[np.float32]:
        """Sensor-mode observation from hub lateral acceleration [m/s^2], theta [rad],
        theta' [rad/s], V [m/s] and C_Sh [N m s/rad] (noise-free)."""
        return self.encode({"hub_accel": hub_accel, "theta": theta, "theta_dot": theta_dot, "V": V, "C_Sh": c_sh},
                           "sensor")

    @staticmethod
    def _mode(mode: str) -> str:
        if mode not in OBSERVATION_MODES:
            raise ValueError(f"mode = {mode!r} must be " + " or ".join(repr(m) for m in OBSERVATION_MODES))
        return mode

    def decode(self, obs: NDArray[np.floating], mode: str = "state") -> dict[str, NDArray[np.float64]]:
        """Physical values (SI) from an observation (or a batch, last axis = entries).

        ``mode="state"`` gives y, theta, y_dot, theta_dot, Delta, V, C_Sh;
        ``mode="sensor"`` gives hub_accel, theta, theta_dot, V, C_Sh (the channel names
        of :data:`~shimmy_env.envs.layout.OBS_CHANNELS`).
        """
        chs = OBS_CHANNELS[self._mode(mode)]
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1] != len(chs):
            raise ValueError(f"observation has {o.shape[-1]} entries; mode {mode!r} has {len(chs)}")
        out = {}
        for j, c in enumerate(chs):
            if c.kind == LOG:
                out[c.name] = self.decode_log(o[..., j: j + 1], (c.name,))[..., 0]
            else:
                out[c.name] = o[..., j] * (self.V_ref if c.kind == SPEED else self.c_max)
        return out
