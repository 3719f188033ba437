"""Speed profiles of ``NLGShimmy-v0`` episodes: the named profiles and the per-step speed table
of any profile (``EnvConfig.speed_profile``, the reset option ``speed_profile``)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..physics import KMH

__all__ = ["SPEED_PROFILES", "SpeedProfile", "speed_profile_table"]

#: Named speed profiles.
SPEED_PROFILES = ("constant", "takeoff", "landing")
#: A speed profile: a name of :data:`SPEED_PROFILES`, a callable t [s] -> V [km/h], a table
#: (times_s, speeds_kmh), or None (constant speed).
SpeedProfile = str | Callable[[float], float] | tuple[Sequence[float], Sequence[float]] | None


def speed_profile_table(spec: SpeedProfile, v0: float, accel: float | None, *, steps: int, T: float,
                        max_speed_kmh: float, v_top_kmh: float) -> NDArray[np.float64] | None:
    """Speeds [m/s] at the start of steps 0 .. steps-1 of a profile starting at v0 [m/s], or
    None (constant speed).

    ``accel`` [m/s^2] is the magnitude of the named profiles (default 2.5 takeoff, 3
    landing); a takeoff roll accelerates up to ``v_top_kmh``; T is the control period [s].
    Raises ValueError for a bad spec or a speed outside [0, max_speed_kmh].
    """
    if spec is None or (isinstance(spec, str) and spec == "constant"):
        return None
    t = np.arange(steps) * T
    vmax = max_speed_kmh * KMH
    if isinstance(spec, str):
        if spec == "takeoff":  # takeoff roll: constant acceleration up to the range top
            a = 2.5 if accel is None else accel
            v_top = max(v_top_kmh * KMH, v0)
            return np.minimum(v0 + a * t, v_top)
        if spec == "landing":  # landing rollout: constant deceleration down to rest
            a = 3.0 if accel is None else accel
            return np.maximum(v0 - a * t, 0.0)
        raise ValueError(f"speed_profile = {spec!r}: named profiles are {SPEED_PROFILES}")
    if callable(spec):
        try:
            v = np.array([float(spec(float(tk))) for tk in t]) * KMH
        except (TypeError, ValueError) as e:
            raise ValueError(f"speed_profile callable failed: {e}") from None
    else:
        try:
            ts, vs = (np.asarray(a_, dtype=float) for a_ in spec)  # type: ignore[misc]
        except (TypeError, ValueError):
            raise ValueError(
                f"speed_profile = {spec!r} must be a name {SPEED_PROFILES}, a callable t [s] -> "
                "V [km/h], or a table (times_s, speeds_kmh)") from None
        if ts.ndim != 1 or ts.shape != vs.shape or ts.size < 1 or not np.all(np.isfinite(ts)) \
                or np.any(np.diff(ts) <= 0):
            raise ValueError("speed_profile table needs 1-D times_s (finite, strictly increasing) and "
                             f"speeds_kmh of the same length; got shapes {ts.shape}, {vs.shape}")
        v = np.interp(t, ts, vs) * KMH
    bad = ~np.isfinite(v) | (v < 0) | (v > vmax * (1 + 1e-12))
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(f"speed_profile gives V = {v[i] / KMH!r} km/h at t = {t[i]:g} s: "
                         f"must be in [0, {max_speed_kmh:g}]")
    return v
