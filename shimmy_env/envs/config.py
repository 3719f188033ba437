"""Configuration of ``NLGShimmy-v0``: :class:`EnvConfig` and the value types it holds.

Every constructor argument of the environments (single, vector, SB3 adapter, batched
core) is a field of :class:`EnvConfig`, validated once in its ``__post_init__`` (a bad
value raises ValueError naming it and its allowed range).  The envs take the same
keyword arguments as ever (``gym.make("NLGShimmy-v0", c_max=300.0)``) and build an
EnvConfig from them; they also take ``config=`` (an EnvConfig), with keyword
arguments overriding its fields.

A variant of the environment (e.g. a realistic-track env with damper lag, sensors and
runway excitation) is a second registration over the same core with other defaults::

    TRACK = EnvConfig(actuator_tau_s=0.01, observation_mode="sensor", disturbance_rate_hz=5.0)
    gymnasium.register("NLGShimmyTrack-v0", entry_point="shimmy_env.envs.nlg_env:NLGShimmyEnv",
                       vector_entry_point="shimmy_env.envs.vector:NLGShimmyVectorEnv",
                       max_episode_steps=1000, kwargs={"config": TRACK})

(or a subclass of EnvConfig with other field defaults, passed the same way).
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..common import check_real
from ..physics import DEFAULT_DTAU, G0, KMH, NLGParams, preset
from . import kernels as kn
from . import layout as lo
from .observation import ObservationCodec
from .profiles import SPEED_PROFILES, SpeedProfile, speed_profile_table

__all__ = ["EnvConfig", "ResetFocus", "RewardWeights", "SensorNoise", "SpeedProfile", "SPEED_PROFILES",
           "THETA_REF_FLOOR", "resolve_params", "speed_profile_table"]

#: Smallest free play used to normalise the swivel angle in the reward [rad]
#: (theta_ref = max(theta_fp, THETA_REF_FLOOR), so theta_fp = 0, the linear model, works).
THETA_REF_FLOOR = 1e-5
#: Largest ``measurement_delay_steps`` [control steps] and ``mr_saturation`` kappa [-].
MAX_DELAY_STEPS = 10
MAX_MR_SATURATION = 20.0
#: Smallest nonzero ``mr_saturation`` kappa [-]: below it the curve is within kappa / 8 < 1.3e-7
#: of the span of linear (write 0), and at kappa < ~1e-308 the curve's 1 / (1 - exp(-kappa))
#: overflows (5e-324 gave NaN observations).
MIN_MR_SATURATION = 1e-6


# ---------------------------------------------------------------------------- validators
def _check_range(name: str, value: Any, lo_: float, hi: float, unit: str, *,
                 positive: bool = False) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} must be a pair (low, high)") from None
    a = check_real(f"{name}[0]", a, lo_, hi, unit, lo_strict=positive)
    b = check_real(f"{name}[1]", b, lo_, hi, unit, lo_strict=positive)
    if a > b:
        raise ValueError(f"{name} = {value!r}: low must be <= high")
    return a, b


def _check_int(name: str, value: Any, lo_: int, hi: int, hi_text: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo_ <= value <= hi:
        raise ValueError(f"{name} = {value!r} must be an integer in [{lo_}, {hi_text}]")
    return int(value)


# ---------------------------------------------------------------------------- value types
@dataclass(frozen=True)
class RewardWeights:
    """Weights and shape constants of the ``NLGShimmy-v0`` reward (see the env docstring).

    Per step::

        rho    = max|theta|_step / theta_ref,   theta_ref = max(theta_fp, 1e-5 rad)
        osc    = clip((rho - deadband) / (cap - deadband), 0, 1)
        acc    = min(max|hub accel|_step [g] / accel_ref_g, 1)
        effort = C_Sh / c_max
        exc    = clip(max|hub accel|_step [g] / accel_limit_g - 1, 0, accel_excess_cap)
        r      = -(w_osc * osc + w_acc * acc + w_eff * effort + w_exc * exc) - failure_term

    with (w_osc, w_acc, w_eff, w_exc) = (oscillation, acceleration, effort, accel_excess), so
    ``-(w_osc + w_acc + w_eff + w_exc * accel_excess_cap) <= r <= 0`` on every non-terminal step.

    Parameters
    ----------
    oscillation : float
        Weight w_osc of the scale-invariant oscillation term [-], in [0, 1e6].
    acceleration : float
        Weight w_acc of the hub-acceleration term [-], in [0, 1e6].
    effort : float
        Weight w_eff of the damping-effort term C_Sh / c_max [-], in [0, 1e6].
    deadband : float
        rho below which the oscillation term is 0 [-] (0.25: the wheel stays well inside
        the free-play gap, the "suppressed" criterion), in [0, cap).
    cap : float
        rho at which the oscillation term saturates at 1 [-], > deadband.
    accel_ref_g : float
        Hub acceleration at which the acceleration term saturates [g], > 0.
    accel_excess : float
        Weight w_exc of the hinge on the hub acceleration above ``accel_limit_g`` [-], in
        [0, 1e6] (default 0: off).  The linear acceleration term prices every g alike; the
        hinge prices only the peaks above a ride-quality limit (0 below it, growing by
        ``w_exc`` per ``accel_limit_g`` above it up to ``accel_excess_cap``), so a policy can
        keep low damping where the response is small and pay for damping where the peaks are.
    accel_limit_g : float
        Hub acceleration where the hinge starts [g], > 0 (default 0.3).
    accel_excess_cap : float
        Saturation of the hinge [-], > 0 (default 1: at twice the limit).  A larger cap keeps
        a gradient on large in-gap oscillations (1-2 g), where a saturated term is flat.
    failure_penalty : float or None
        Penalty subtracted on the step of a physical failure [-], >= 0.  ``None``
        (default) uses ``(oscillation + acceleration + effort + accel_excess *
        accel_excess_cap) * max(failure_horizon - k, 1)``
        with k the steps taken: failing is never cheaper than the worst possible
        remainder of the episode.
    failure_horizon : int
        Horizon of the automatic failure penalty [steps], >= 1 (the default time limit).
    """

    oscillation: float = 1.0
    acceleration: float = 0.1
    effort: float = 0.2
    deadband: float = 0.25
    cap: float = 3.0
    accel_ref_g: float = 1.0
    accel_excess: float = 0.0
    accel_limit_g: float = 0.3
    accel_excess_cap: float = 1.0
    failure_penalty: float | None = None
    failure_horizon: int = 1000

    def __post_init__(self) -> None:
        for name in ("oscillation", "acceleration", "effort", "deadband", "accel_excess"):
            check_real(f"RewardWeights.{name}", getattr(self, name), 0.0, 1e6, "-")
        check_real("RewardWeights.cap", self.cap, 0.0, 1e6, "-", lo_strict=True)
        if not self.cap > self.deadband:
            raise ValueError(f"RewardWeights.cap = {self.cap!r} must exceed deadband = {self.deadband!r}")
        check_real("RewardWeights.accel_ref_g", self.accel_ref_g, 0.0, 1e6, "g", lo_strict=True)
        check_real("RewardWeights.accel_limit_g", self.accel_limit_g, 0.0, 1e6, "g", lo_strict=True)
        check_real("RewardWeights.accel_excess_cap", self.accel_excess_cap, 0.0, 1e6, "-", lo_strict=True)
        if self.failure_penalty is not None:
            check_real("RewardWeights.failure_penalty", self.failure_penalty, 0.0, 1e12, "-")
        if isinstance(self.failure_horizon, (int, np.integer)) and self.failure_horizon > 10**9:
            raise ValueError(f"RewardWeights.failure_horizon = {self.failure_horizon!r} must be <= 1e9")
        if isinstance(self.failure_horizon, bool) or not isinstance(self.failure_horizon, (int, np.integer)) \
                or self.failure_horizon < 1:
            raise ValueError(f"RewardWeights.failure_horizon = {self.failure_horizon!r} must be an integer >= 1")

    @property
    def total(self) -> float:
        """Sum of the term weights: the per-step reward lies in [-total, 0]."""
        return float(self.oscillation + self.acceleration + self.effort + self.accel_excess * self.accel_excess_cap)

    @classmethod
    def from_any(cls, value: RewardWeights | Mapping[str, Any] | None) -> RewardWeights:
        """A RewardWeights from itself, a mapping of its fields (e.g. from YAML) or None."""
        return _dataclass_from_any(cls, value, "reward")


@dataclass(frozen=True)
class ResetFocus:
    """Oversampling of a corner of the reset distribution (a training aid; off by default).

    With probability ``fraction`` an episode's speed, free play and IC scale are drawn from
    this box instead of the env's ``speed_range_kmh``, ``free_play_range_rad`` and
    ``ic_scale_range`` (same laws: uniform speed, log-uniform free play and scale; the IC
    sign stays random).  Rare corners of the operating range are then met often enough for a
    policy to learn them: for example the large limit cycle that coexists with the small one
    at high speed and small free play and is reached from large initial conditions
    (``shimmy-env coexistence-map``; at C_Sh = 150 N m s/rad between 273.6 and 318.3 km/h).

    Parameters
    ----------
    fraction : float
        Probability that an episode is drawn from the box [-], in [0, 1] (0: off).
    speed_range_kmh : (float, float)
        Speed range of the box [km/h], within [0, max_speed_kmh].
    free_play_range_rad : (float, float)
        Free-play range of the box [rad], in (0, theta_limit_rad / 2].
    ic_scale_range : (float, float)
        IC-scale range of the box [-], in (0, 1e3].
    """

    fraction: float = 0.0
    speed_range_kmh: tuple[float, float] = (250.0, 310.0)
    free_play_range_rad: tuple[float, float] = (5e-4, 1.5e-3)
    ic_scale_range: tuple[float, float] = (2.0, 10.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "fraction", check_real("focus.fraction", self.fraction, 0.0, 1.0, ""))
        object.__setattr__(self, "speed_range_kmh",
                           _check_range("focus.speed_range_kmh", self.speed_range_kmh, 0.0, 2000.0, "km/h"))
        object.__setattr__(self, "free_play_range_rad",
                           _check_range("focus.free_play_range_rad", self.free_play_range_rad, 0.0, 0.5, "rad",
                                        positive=True))
        object.__setattr__(self, "ic_scale_range",
                           _check_range("focus.ic_scale_range", self.ic_scale_range, 0.0, 1e3, "", positive=True))

    @classmethod
    def from_any(cls, value: ResetFocus | Mapping[str, Any] | None) -> ResetFocus:
        """A ResetFocus from itself, a mapping of its fields (e.g. from YAML) or None (off)."""
        return _dataclass_from_any(cls, value, "focus")


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the Gaussian sensor noise in ``observation_mode="sensor"``.

    Parameters
    ----------
    hub_accel_g : float
        Hub lateral acceleration noise [g], >= 0.
    theta_rad : float
        Swivel angle noise [rad], >= 0.
    theta_dot_radps : float
        Swivel rate noise [rad/s], >= 0.
    """

    hub_accel_g: float = 0.0
    theta_rad: float = 0.0
    theta_dot_radps: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            check_real(f"SensorNoise.{f.name}", getattr(self, f.name), 0.0, 1e6, "")

    def si(self, name: str) -> float:
        """Standard deviation of field ``name`` in SI units (the hub acceleration in m/s^2)."""
        v = float(getattr(self, name))
        return v * G0 if name == "hub_accel_g" else v

    @classmethod
    def from_any(cls, value: SensorNoise | Mapping[str, Any] | None) -> SensorNoise:
        """A SensorNoise from itself, a mapping of its fields, or None (noise-free)."""
        return _dataclass_from_any(cls, value, "sensor_noise")


_DC = TypeVar("_DC")


def _dataclass_from_any(cls: type[_DC], value: Any, arg: str) -> _DC:
    """``cls`` from an instance, a mapping of its fields (unknown keys are errors) or None."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        bad = sorted(set(value) - names)
        if bad:
            raise ValueError(f"unknown {arg} field(s) {bad}: allowed {sorted(names)}")
        return cls(**dict(value))
    raise ValueError(f"{arg} = {value!r} must be a {cls.__name__}, a mapping of its fields, or None")


def resolve_params(value: NLGParams | str | Mapping[str, Any] | None, base: NLGParams | None = None) -> NLGParams:
    """Parameters from an NLGParams, a preset name, a mapping of field overrides (applied
    to ``base``, default the baseline preset) or None (``base``)."""
    base = preset("baseline") if base is None else base
    if value is None:
        return base
    if isinstance(value, NLGParams):
        return value
    if isinstance(value, str):
        return preset(value)
    if isinstance(value, Mapping):
        overrides = dict(value)
        if "preset" in overrides:
            base = preset(str(overrides.pop("preset")))
        names = {f.name for f in fields(NLGParams)}
        bad = sorted(set(overrides) - names)
        if bad:
            raise ValueError(f"unknown NLGParams field(s) {bad}: allowed {sorted(names)} (and 'preset')")
        try:
            return base.replace(**overrides)
        except TypeError as e:  # NLGParams raises TypeError for a non-number
            raise ValueError(str(e)) from None
    raise ValueError(f"params = {value!r} must be an NLGParams, a preset name, a mapping of fields, or None")


# ---------------------------------------------------------------------------- EnvConfig
@dataclass(frozen=True)
class EnvConfig:
    """Every constructor argument of ``NLGShimmy-v0``, validated (see the env docstring).

    After construction the fields hold normalised values: ``params`` an NLGParams,
    ``sensor_noise`` a SensorNoise, ``reward`` a RewardWeights, numbers as float, ranges
    as (low, high) float tuples.

    Parameters
    ----------
    params : NLGParams, str, mapping or None
        Gear parameters: an NLGParams, a preset name, a mapping of field overrides
        (optionally with ``"preset"``), or None (the paper's Table 1).  ``theta_fp`` is
        replaced by each episode's free play and ``C_Sh`` by the action.
    c_min, c_max : float
        Damper range [N m s/rad], ``0 <= c_min < c_max``, ``1e-3 <= c_max <= 1e7``.
    control_period_s : float
        Control period T [s], in (0, 1].
    dtau : float
        Nondimensional bound of the integrator substep (the paper's step), in [1e-9, 1]; the
        substep is ``T / ceil(T omega_s / dtau)`` (at most 100000 substeps per step).
    actuator_tau_s : float
        First-order lag time constant of the damper [s], in [0, 1e3] (0: ideal).
    rate_limit : float
        Max |dC_Sh/dt| [N m s/rad per s], > 0 (inf: none).
    observation_mode : {"state", "sensor"}
        Full scaled state, or what an aircraft measures (see ``layout.OBS_CHANNELS``).
    sensor_noise : SensorNoise, mapping or None
        Gaussian sensor noise of the sensor mode (stds in g, rad, rad/s).
    reward : RewardWeights, mapping or None
        Reward weights and shape.
    speed_range_kmh : (float, float)
        Reset distribution of the forward speed [km/h], within [0, max_speed_kmh].
    free_play_range_rad : (float, float)
        Log-uniform reset distribution of the free play [rad], in (0, theta_limit_rad / 2].
    ic_scale_range : (float, float)
        Log-uniform reset distribution of the initial-condition scale [-], in (0, 1e3].
    random_ic_sign : bool
        Draw the sign of the initial condition at random.
    focus : ResetFocus, mapping or None
        Oversampling of a box of speed, free play and IC scale at reset (default off).
    speed_profile : str, callable, (times_s, speeds_kmh) or None
        Default speed profile of every episode (:data:`SPEED_PROFILES`, t [s] -> V [km/h],
        a table, or None: constant).
    profile_accel_mps2 : float or None
        Acceleration magnitude of the named profiles [m/s^2], in [0, 1e4] (None: 2.5 / 3).
    max_speed_kmh : float
        Upper speed bound (observation bound) [km/h], in (0, 2000].
    theta_limit_rad : float
        Failure bound of |theta| [rad], in [1e-4, 1].
    y_limit_m : float or None
        Failure bound of |y| [m], in (0, 10] (None: L * theta_limit_rad).
    disturbance_rate_hz : float
        Rate of the Poisson runway disturbances [Hz], in [0, 1e4] (0: none).
    disturbance_y_dot_mps : float
        Std of a disturbance's y' impulse [m/s], in [0, 100].
    disturbance_theta_dot_radps : float
        Std of a disturbance's theta' impulse [rad/s], in [0, 1000].
    profile_steps : int
        Steps tabulated for a speed profile [steps], in [1, 1e7] (later steps hold the last).
    encoder_bits : int
        Bit depth of the absolute swivel-angle encoder of the sensor mode, in [0, 32]: the
        theta reading is quantised to 2 pi / 2^bits [rad] (0: not quantised).
    track_rms_m : float
        Rms lateral runway track irregularity [m], in [0, 1] (0: no track input; see
        ``kernels.track_step``): a continuous random lateral excitation, seeded per episode.
    track_length_m : float
        Correlation length of the track irregularity [m], in (0, 1e4].
    measurement_delay_steps : int
        Measurement delay [control steps], in [0, 10]: the observation's measured channels
        (``layout.DELAYED_COLS``: all but C_Sh) are those of that many steps earlier, in
        either observation mode; the first steps of an episode repeat its reset reading.
        0 (default): none.  One step is the sample-and-hold delay of a digital controller
        that acts on the previous sample.
    mr_saturation : float
        Saturation index kappa of a magnetorheological damper's coefficient-current curve
        [-], 0 or in [1e-6, 20] (:data:`MIN_MR_SATURATION`).  With kappa > 0 the action
        commands the normalised coil current u = (a + 1) / 2; the lag (``actuator_tau_s``)
        and the rate limit act on the current, and the applied coefficient is
        ``c_min + (c_max - c_min) (1 - exp(-kappa u)) / (1 - exp(-kappa))``, concave as the
        fluid's magnetisation saturates.  0 (default): the coefficient is linear in the
        command (the ideal model).
    cost_hub_accel_limit_g : float
        Hub lateral acceleration [g] above which a step pays the ``hub_accel_excess`` cost
        (``info["cost_hub_accel_excess"] = clip(max|hub accel| / limit - 1, 0, 1)``), in
        (0, 100].  Default 0.4 g: the steady peak the project's speed-scheduled laws were
        tuned to stay under on the realistic track, 7 % above passive C_max's worst steady peak
        there (0.374 g on the held-out grid), so a controller as smooth as full damping pays
        (almost) nothing, while a contact limit cycle pays the cap of 1 on most steps (the
        undamped gear's at 200 km/h peaks at about 11 g).  Costs never enter the reward.
    """

    params: Any = None
    c_min: float = 0.0
    c_max: float = 200.0
    control_period_s: float = 2e-3
    dtau: float = DEFAULT_DTAU
    actuator_tau_s: float = 0.0
    rate_limit: float = math.inf
    observation_mode: str = "state"
    sensor_noise: Any = None
    reward: Any = None
    speed_range_kmh: tuple[float, float] = (10.0, 300.0)
    free_play_range_rad: tuple[float, float] = (5e-4, 1e-2)
    ic_scale_range: tuple[float, float] = (0.05, 5.0)
    random_ic_sign: bool = True
    focus: Any = None
    speed_profile: SpeedProfile = None
    profile_accel_mps2: float | None = None
    max_speed_kmh: float = 400.0
    theta_limit_rad: float = 0.5
    y_limit_m: float | None = None
    disturbance_rate_hz: float = 0.0
    disturbance_y_dot_mps: float = 0.05
    disturbance_theta_dot_radps: float = 0.5
    profile_steps: int = 1000
    encoder_bits: int = 0
    track_rms_m: float = 0.0
    track_length_m: float = 1.0
    measurement_delay_steps: int = 0
    mr_saturation: float = 0.0
    cost_hub_accel_limit_g: float = 0.4

    def __post_init__(self) -> None:
        put = self._put
        put("params", resolve_params(self.params))
        c_min_arg, c_max_arg = self.c_min, self.c_max
        put("c_min", check_real("c_min", self.c_min, 0.0, 1e7, "N m s/rad"))
        put("c_max", check_real("c_max", self.c_max, 0.0, 1e7, "N m s/rad", lo_strict=True))
        if self.c_max < 1e-3:  # 1 / c_max must stay finite (a denormal c_max gave non-finite observations)
            raise ValueError(f"c_max = {c_max_arg!r} N m s/rad is out of range: must be in [0.001, 1e+07]")
        if not self.c_max > self.c_min:
            raise ValueError(f"c_max = {c_max_arg!r} must exceed c_min = {c_min_arg!r} N m s/rad")
        T_arg = self.control_period_s
        put("control_period_s", check_real("control_period_s", self.control_period_s, 0.0, 1.0, "s",
                                           lo_strict=True))
        put("dtau", check_real("dtau", self.dtau, 0.0, 1.0, "", lo_strict=True))
        if self.dtau < 1e-9:  # the substep count must stay finite (a denormal dtau overflowed it)
            raise ValueError(f"dtau = {self.dtau!r} is out of range: must be in [1e-09, 1]")
        if self.n_sub > 100_000:
            raise ValueError(f"control_period_s = {T_arg!r} s needs {self.n_sub} substeps (> 100000)")
        put("actuator_tau_s", check_real("actuator_tau_s", self.actuator_tau_s, 0.0, 1e3, "s"))
        put("rate_limit", check_real("rate_limit", self.rate_limit, 0.0, math.inf, "N m s/rad per s",
                                     lo_strict=True))
        if self.observation_mode not in lo.OBSERVATION_MODES:
            raise ValueError(f"observation_mode = {self.observation_mode!r} must be "
                             + " or ".join(repr(m) for m in lo.OBSERVATION_MODES))
        put("sensor_noise", SensorNoise.from_any(self.sensor_noise))
        put("reward", RewardWeights.from_any(self.reward))
        put("max_speed_kmh", check_real("max_speed_kmh", self.max_speed_kmh, 0.0, 2000.0, "km/h", lo_strict=True))
        put("speed_range_kmh", _check_range("speed_range_kmh", self.speed_range_kmh, 0.0, self.max_speed_kmh,
                                            "km/h"))
        put("theta_limit_rad", check_real("theta_limit_rad", self.theta_limit_rad, 1e-4, 1.0, "rad"))
        put("free_play_range_rad", _check_range("free_play_range_rad", self.free_play_range_rad, 0.0,
                                                0.5 * self.theta_limit_rad, "rad", positive=True))
        put("ic_scale_range", _check_range("ic_scale_range", self.ic_scale_range, 0.0, 1e3, "", positive=True))
        if not isinstance(self.random_ic_sign, (bool, np.bool_)):
            raise ValueError(f"random_ic_sign = {self.random_ic_sign!r} must be a bool")
        put("random_ic_sign", bool(self.random_ic_sign))
        put("focus", ResetFocus.from_any(self.focus))
        if (self.focus.speed_range_kmh[1] > self.max_speed_kmh
                or self.focus.free_play_range_rad[1] > 0.5 * self.theta_limit_rad):
            raise ValueError(f"focus = {self.focus!r} is out of range: speeds must be <= max_speed_kmh = "
                             f"{self.max_speed_kmh:g} km/h, free plays <= theta_limit_rad / 2 = "
                             f"{0.5 * self.theta_limit_rad:g} rad")
        if self.y_limit_m is not None:
            put("y_limit_m", check_real("y_limit_m", self.y_limit_m, 0.0, 10.0, "m", lo_strict=True))
        put("disturbance_rate_hz", check_real("disturbance_rate_hz", self.disturbance_rate_hz, 0.0, 1e4, "Hz"))
        put("disturbance_y_dot_mps", check_real("disturbance_y_dot_mps", self.disturbance_y_dot_mps, 0.0, 100.0,
                                                "m/s"))
        put("disturbance_theta_dot_radps", check_real("disturbance_theta_dot_radps",
                                                      self.disturbance_theta_dot_radps, 0.0, 1000.0, "rad/s"))
        put("profile_steps", _check_int("profile_steps", self.profile_steps, 1, 10_000_000, "1e7"))
        put("encoder_bits", _check_int("encoder_bits", self.encoder_bits, 0, 32, "32"))
        put("track_rms_m", check_real("track_rms_m", self.track_rms_m, 0.0, 1.0, "m"))
        put("track_length_m", check_real("track_length_m", self.track_length_m, 0.0, 1e4, "m", lo_strict=True))
        put("measurement_delay_steps", _check_int("measurement_delay_steps", self.measurement_delay_steps, 0,
                                                  MAX_DELAY_STEPS, str(MAX_DELAY_STEPS)))
        put("mr_saturation", check_real("mr_saturation", self.mr_saturation, 0.0, MAX_MR_SATURATION, ""))
        if 0.0 < self.mr_saturation < MIN_MR_SATURATION:
            raise ValueError(f"mr_saturation = {self.mr_saturation!r} is out of range: must be 0 (linear) or in "
                             f"[{MIN_MR_SATURATION:g}, {MAX_MR_SATURATION:g}]")
        put("cost_hub_accel_limit_g", check_real("cost_hub_accel_limit_g", self.cost_hub_accel_limit_g, 0.0, 100.0,
                                                 "g", lo_strict=True))
        if self.profile_accel_mps2 is not None:
            put("profile_accel_mps2", check_real("profile_accel_mps2", self.profile_accel_mps2, 0.0, 1e4, "m/s^2"))
        if self.speed_profile is not None:  # validate now (raises ValueError on a bad spec)
            self.profile_table(self.speed_profile, 0.5 * sum(self.speed_range_kmh) * KMH, self.profile_accel_mps2)

    def _put(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_kwargs(cls, config: EnvConfig | None = None, **kwargs: Any) -> EnvConfig:
        """An EnvConfig from keyword arguments (the env constructors'), over ``config``'s
        values when given (else the class defaults).  Unknown keywords raise TypeError, naming
        the nearest field names."""
        unknown = sorted(set(kwargs) - set(cls.field_names()))
        if unknown:
            hints = {k: difflib.get_close_matches(k, cls.field_names(), n=3) for k in unknown}
            said = "; ".join(f"{k!r}" + (f" (did you mean {', '.join(map(repr, h))}?)" if h else "")
                             for k, h in hints.items())
            raise TypeError(f"unknown env keyword argument(s) {said}; the keywords are EnvConfig's fields: "
                            f"{', '.join(cls.field_names())}")
        if config is None:
            return cls(**kwargs)
        if not isinstance(config, EnvConfig):
            raise ValueError(f"config = {config!r} must be an EnvConfig or None")
        return dataclasses.replace(config, **kwargs) if kwargs else config

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the fields (the env constructors' keyword arguments)."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def signature(cls, *leading: inspect.Parameter) -> inspect.Signature:
        """A call signature ``(*leading, *, <every field with its default>)``: the envs'
        constructors take ``**kwargs`` and advertise their real keywords through it."""
        kw = [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default) for f in fields(cls)]
        return inspect.Signature([*leading, *kw])

    # ------------------------------------------------------------------ derived values
    @property
    def base_params(self) -> NLGParams:
        """The resolved gear parameters."""
        return self.params  # type: ignore[no-any-return]

    @property
    def n_sub(self) -> int:
        """Integrator substeps per control step: the paper's step dtau / omega_s, shortened
        so that a whole number of substeps fills the control period."""
        h_max = self.dtau / self.params.omega_s
        return max(1, int(math.ceil(self.control_period_s / h_max - 1e-9)))

    @property
    def substep_s(self) -> float:
        """Integrator substep h = T / n_sub [s]."""
        return self.control_period_s / self.n_sub

    @property
    def theta_quantum(self) -> float:
        """Quantum of the swivel-angle reading 2 pi / 2^encoder_bits [rad] (0: not quantised)."""
        return 2.0 * math.pi / 2.0 ** self.encoder_bits if self.encoder_bits > 0 else 0.0

    @property
    def y_limit(self) -> float:
        """Failure bound of |y| [m] (``y_limit_m``, default L * theta_limit_rad)."""
        return self.params.L * self.theta_limit_rad if self.y_limit_m is None else float(self.y_limit_m)

    def codec(self) -> ObservationCodec:
        """The observation codec of this configuration."""
        return ObservationCodec(L=self.params.L, c_max=self.c_max, theta_max=self.theta_limit_rad)

    @property
    def v_obs_max(self) -> float:
        """Upper bound of the speed observation V / V_ref [-]."""
        return self.max_speed_kmh * KMH / self.codec().V_ref

    def profile_table(self, spec: SpeedProfile, v0: float, accel: float | None) -> NDArray[np.float64] | None:
        """:func:`speed_profile_table` with this configuration's horizon, period and speeds."""
        return speed_profile_table(spec, v0, accel, steps=self.profile_steps, T=self.control_period_s,
                                   max_speed_kmh=self.max_speed_kmh, v_top_kmh=self.speed_range_kmh[1])

    def current_of_coefficient(self, c_sh: ArrayLike) -> NDArray[np.float64]:
        """The lagged current (in coefficient units, c_min ... c_max) that gives the applied
        coefficient ``c_sh`` [N m s/rad] on the ``mr_saturation`` curve (itself when 0)."""
        c = np.asarray(c_sh, dtype=np.float64)
        if self.mr_saturation == 0.0:
            return c.copy()
        return np.asarray(kn.current_of_coefficient(c, self.c_min, self.c_max, self.mr_saturation))

    def config_vector(self, time_limit: int = 0) -> NDArray[np.float64]:
        """The kernels' config vector (rows ``layout.CFG_NAMES``, then the codec scales)."""
        cfg = np.zeros(lo.N_CFG)
        T = self.control_period_s
        rw: RewardWeights = self.reward
        codec = self.codec()
        cfg[lo.C_CMIN] = self.c_min
        cfg[lo.C_CMAX] = self.c_max
        cfg[lo.C_ALPHA] = 1.0 if self.actuator_tau_s == 0.0 else -math.expm1(-T / self.actuator_tau_s)
        cfg[lo.C_MAXDC] = self.rate_limit * T if math.isfinite(self.rate_limit) else 1e300
        cfg[lo.C_T] = T
        cfg[lo.C_PDIST] = -math.expm1(-self.disturbance_rate_hz * T)
        cfg[lo.C_SIG_YD] = self.disturbance_y_dot_mps
        cfg[lo.C_SIG_TD] = self.disturbance_theta_dot_radps
        cfg[lo.C_W_OSC] = rw.oscillation
        cfg[lo.C_W_ACC] = rw.acceleration
        cfg[lo.C_W_EFF] = rw.effort
        cfg[lo.C_DEAD] = rw.deadband
        cfg[lo.C_CAP] = rw.cap
        cfg[lo.C_AREF] = rw.accel_ref_g
        cfg[lo.C_W_EXC] = rw.accel_excess
        cfg[lo.C_ALIM] = rw.accel_limit_g
        cfg[lo.C_ECAP] = rw.accel_excess_cap
        cfg[lo.C_PEN] = -1.0 if rw.failure_penalty is None else rw.failure_penalty
        cfg[lo.C_HOR] = rw.failure_horizon
        for name, (row, _) in lo.NOISE_SOURCES.items():
            cfg[row] = self.sensor_noise.si(name)
        cfg[lo.C_VREF] = codec.V_ref
        cfg[lo.C_VOBS] = self.v_obs_max
        cfg[lo.C_MODE] = float(lo.OBSERVATION_MODES.index(self.observation_mode))
        cfg[lo.C_TLIM] = float(time_limit)
        cfg[lo.C_QTH] = self.theta_quantum
        cfg[lo.C_TRK_SIG] = self.track_rms_m
        cfg[lo.C_TRK_INVL] = 1.0 / self.track_length_m
        cfg[lo.C_MRSAT] = self.mr_saturation
        cfg[lo.C_COST_ALIM] = self.cost_hub_accel_limit_g
        sc = codec.scales()
        for k, ch in enumerate(lo.LOG_SCALES):
            x0, xm = sc[ch]
            cfg[lo.C_X0 + k] = x0
            cfg[lo.C_ASINH + k] = math.asinh(xm / x0)
        return cfg
