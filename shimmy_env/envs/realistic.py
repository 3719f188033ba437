"""``NLGShimmyRealistic-v0``: ``NLGShimmy-v0``'s physics and core with a realistic actuator,
sensors and runway excitation (an :class:`~shimmy_env.envs.config.EnvConfig` preset).

``gymnasium.make("NLGShimmyRealistic-v0")`` (:class:`NLGShimmyRealisticEnv`; vector:
:class:`NLGShimmyRealisticVectorEnv`) is ``gymnasium.make("NLGShimmy-v0", **REALISTIC_KWARGS)``
with the same keyword arguments, which override the preset's values.  Its defaults and
their sources:

==========================  ===============================  ==============================================
field                       value                            source / basis
==========================  ===============================  ==============================================
``actuator_tau_s``          0.015 s                          magnetorheological (MR) damper current-to-force
                                                             lag: automotive MR dampers measure 13.9-15.4 ms;
                                                             Dyke et al.'s clipped-optimal MR model filters
                                                             the command at 50 1/s (20 ms)
``c_min``                   20 N m s/rad (10 % of c_max)     MR off-state: the fluid's viscous (zero-field)
                                                             damping does not vanish; a dynamic range
                                                             (on / off) of about 10 is assumed
``observation_mode``        ``"sensor"``                     no full state, no theta_fp: hub lateral
                                                             acceleration, swivel angle, swivel rate, V,
                                                             C_Sh (the damper's model state: known from the
                                                             command history through the known lag)
``encoder_bits``            16 (quantum 9.59e-5 rad)         absolute swivel encoder, 2 pi / 2^16
``sensor_noise.theta_rad``  5e-5 rad                         encoder electrical noise / jitter (assumed)
``sensor_noise``            3e-3 rad/s                       MEMS gyro of ~0.011 deg/s/sqrt(Hz) noise
``.theta_dot_radps``                                         density over the 250 Hz Nyquist band at the
                                                             500 Hz control rate (tactical-grade MEMS class)
``sensor_noise``            5 mg                             MEMS accelerometer of the 290 ug/sqrt(Hz) class:
``.hub_accel_g``                                             290e-6 g sqrt(250 Hz) = 4.6 mg rms
``track_rms_m``             3e-5 m                           lateral runway track irregularity (rms), an
                                                             assumed intensity: small against the tire's
                                                             static deflections, comparable to L theta_fp
                                                             (3.75e-5 m at 5e-4 rad): passive C_max keeps
                                                             the forced swivel response inside the gap
``track_length_m``          1 m                              correlation length of the irregularity
                                                             (1/k^2 spatial PSD above 1/(2 pi) cycles per m,
                                                             the ISO 8608 slope)
``disturbance_rate_hz``     0                                the v0 impulses remain available
==========================  ===============================  ==============================================

Sensors are sampled at the control rate (2 ms), without delay by default: the option
``measurement_delay_steps=1`` (any env) delivers every measured channel one step late, as a
digital controller acting on the previous sample would see it.  The damper's coefficient is
linear in the command by default; ``mr_saturation=kappa`` makes the action a coil current
with a saturating coefficient-current curve (see ``EnvConfig``).  Everything else (gear parameters,
reward, reset distributions, control period) is ``NLGShimmy-v0``'s, and so are the per-step
cost signals of constrained RL (``info["cost"]``, ``info["cost_contact"]``,
``info["cost_hub_accel_excess"]``: the ``NLGShimmy-v0`` docstring's Costs); their
hub-acceleration limit (``cost_hub_accel_limit_g``, 0.4 g) was chosen on this track: just above
passive C_max's worst steady peak on its held-out grid (0.374 g).
"""

from __future__ import annotations

import math
from typing import Any

from .. import ENV_ID, REALISTIC_ENV_ID
from .config import MAX_DELAY_STEPS, MAX_MR_SATURATION, EnvConfig
from .nlg_env import NLGShimmyEnv
from .vector import NLGShimmyVectorEnv

__all__ = ["REALISTIC_ENV_ID", "REALISTIC_KWARGS", "REALISTIC", "NLGShimmyRealisticEnv",
           "NLGShimmyRealisticVectorEnv", "preset_kwargs", "preset_table"]

#: The preset as env keyword arguments (plain JSON values): see the module docstring.
REALISTIC_KWARGS: dict[str, Any] = {
    "actuator_tau_s": 0.015,
    "c_min": 20.0,
    "observation_mode": "sensor",
    "encoder_bits": 16,
    "sensor_noise": {"hub_accel_g": 0.005, "theta_rad": 5e-5, "theta_dot_radps": 3e-3},
    "track_rms_m": 3e-5,
    "track_length_m": 1.0,
}

#: The preset as an EnvConfig (the registration's ``config``).
REALISTIC = EnvConfig(**REALISTIC_KWARGS)


def _e(x: float, digits: int = 0) -> str:
    """``x`` in short scientific notation: 3e-3, 9.6e-5."""
    mant, exp = f"{x:.{digits}e}".split("e")
    return f"{mant}e{int(exp)}"


def preset_table(config: EnvConfig = REALISTIC) -> str:
    """The README's table of the preset (markdown): every value read from ``config``, with its
    source or basis."""
    c, n = config, config.sensor_noise
    rows = [
        ("damper lag `actuator_tau_s`", f"{c.actuator_tau_s * 1e3:g} ms, first order",
         "MR dampers: automotive units measure 13.9-15.4 ms; Dyke et al.'s clipped-optimal MR model filters "
         "at 50 1/s (20 ms)"),
        ("off-state `c_min`", f"{c.c_min:g} N m s/rad ({c.c_min / c.c_max:.0%} of c_max)".replace("%", " %"),
         "MR fluid's zero-field viscous damping; a dynamic range of about 10 (assumed)"),
        ("observation", f"`{c.observation_mode}`: hub lateral accel, θ, θ̇, V, C_Sh",
         "no y, ẏ, Δ, no θ_fp; C_Sh is the damper model's state (command history through the known lag)"),
        ("swivel encoder `encoder_bits`", f"{c.encoder_bits} bit: 2π/2^{c.encoder_bits} = "
         f"{_e(2.0 * math.pi / 2 ** c.encoder_bits, 1)} rad quantum, + {_e(n.theta_rad)} rad noise",
         "absolute encoder; noise assumed"),
        ("gyro noise", f"{_e(n.theta_dot_radps)} rad/s rms",
         "~0.011 °/s/√Hz over the 250 Hz band at the 500 Hz control rate"),
        ("accelerometer noise", f"{n.hub_accel_g * 1e3:g} mg rms", "290 µg/√Hz class: 290e-6 g · √250 Hz = 4.6 mg"),
        ("runway track `track_rms_m`, `track_length_m`",
         f"{_e(c.track_rms_m)} m rms, {c.track_length_m:g} m correlation length",
         "lateral track irregularity, an Ornstein-Uhlenbeck process in distance (1/k² spatial PSD above the "
         "corner, ISO 8608's slope), seeded per episode; intensity assumed, comparable to L θ_fp (3.75e-5 m at "
         "5e-4 rad)"),
        ("measurement delay `measurement_delay_steps`",
         f"{c.measurement_delay_steps} (option: d control steps, ≤ {MAX_DELAY_STEPS})",
         "sensors sampled at the control rate; a digital controller acting on the previous sample sees d = 1"),
        ("coefficient-current curve `mr_saturation`",
         f"{c.mr_saturation:g}: C_Sh linear in the command (option: κ ≤ {MAX_MR_SATURATION:g})",
         "an MR damper's coefficient saturates with the coil current; κ > 0 lags the current and applies "
         "C_Sh = c_min + (c_max − c_min)(1 − e^(−κu))/(1 − e^(−κ))"),
    ]
    return "\n".join(["| setting | value | source / basis |", "|---|---|---|",
                      *(f"| {a} | {b} | {s} |" for a, b, s in rows)])


def preset_kwargs(env_id: str) -> dict[str, Any]:
    """Env keyword arguments that make ``NLGShimmy-v0`` the env ``env_id`` (``{}`` for
    ``NLGShimmy-v0`` itself, :data:`REALISTIC_KWARGS` for ``NLGShimmyRealistic-v0``).

    Raises ValueError for another id."""
    if env_id == ENV_ID:
        return {}
    if env_id == REALISTIC_ENV_ID:
        return {k: (dict(v) if isinstance(v, dict) else v) for k, v in REALISTIC_KWARGS.items()}
    raise ValueError(f"env = {env_id!r}: known environments are {ENV_ID!r} and {REALISTIC_ENV_ID!r}")


class NLGShimmyRealisticEnv(NLGShimmyEnv):
    """``NLGShimmyRealistic-v0``: :class:`~shimmy_env.envs.nlg_env.NLGShimmyEnv` over
    :data:`REALISTIC` (see the module docstring for the defaults and their sources);
    ``config=`` and keyword arguments override it."""

    def __init__(self, render_mode: str | None = None, config: EnvConfig | None = None, **kwargs: Any) -> None:
        super().__init__(render_mode=render_mode, config=REALISTIC if config is None else config, **kwargs)


class NLGShimmyRealisticVectorEnv(NLGShimmyVectorEnv):
    """``gymnasium.make_vec("NLGShimmyRealistic-v0", num_envs=N, vectorization_mode="vector_entry_point")``:
    :class:`~shimmy_env.envs.vector.NLGShimmyVectorEnv` over :data:`REALISTIC`."""

    def __init__(self, num_envs: int = 1, max_episode_steps: int = 1000, render_mode: str | None = None,
                 config: EnvConfig | None = None, **kwargs: Any) -> None:
        super().__init__(num_envs=num_envs, max_episode_steps=max_episode_steps, render_mode=render_mode,
                         config=REALISTIC if config is None else config, **kwargs)
