"""Names of every row and column of the arrays the ``NLGShimmy-v0`` kernels share.

The batched core (:mod:`shimmy_env.envs.core`) and its numba kernels
(:mod:`shimmy_env.envs.kernels`) exchange plain float arrays; this module is the one
place that says what each row or column holds.  Everything else uses the named
constants below (numba reads module-level integers and integer tuples as compile-time
constants, so a named index costs nothing in a kernel).  No other env module writes a
raw index number into one of these arrays.

Arrays
------
* config vector ``cfg`` (:data:`N_CFG`,): constants of the run, rows :data:`CFG_NAMES`
  (``C_*``), then the codec's resolution scales x0 of :data:`LOG_SCALES` (``C_X0 + k``)
  and their ``asinh(x_max / x0)`` (``C_ASINH + k``).  Packed by
  :meth:`shimmy_env.envs.config.EnvConfig.config_vector`.
* per-env quantities ``E`` (:data:`N_E`, B): rows :data:`E_NAMES` (``E_*``), one row per
  quantity, contiguous over envs.
* state ``x`` (B, 5): columns ``X_*`` of :data:`shimmy_env.physics.STATE_NAMES`;
  accelerations ``acc`` (B, 2): ``ACC_Y``, ``ACC_THETA``; packed coefficients: ``COEF_*``
  of ``COEF_NAMES``; window statistics (B, 1, 5): ``ST_*`` of ``STAT_NAMES``.
* observation (B, n_obs): channels :data:`OBS_CHANNELS` of each observation mode.
* speed ``V`` and damper ``c_sh`` (B, 1): the physics' window column ``W0``; step flags
  (2, B): rows ``F_TERM`` (terminated), ``F_TRUNC`` (truncated).
* step output ``out`` (:data:`N_OUT`, B): rows :data:`OUT_ROWS` = reward, terminated,
  :data:`INFO_KEYS` (their last rows the cost and its terms :data:`COST_KEYS`), then the
  signed reward terms :data:`REWARD_TERM_KEYS` (``O_*``).

Recipe: add an observation channel (<= 3 files)
-----------------------------------------------
1. ``layout.py``: append an :class:`ObsChannel` to the mode's tuple in
   :data:`OBS_CHANNELS` (name, kind, source).  A log channel of a state component
   (``source=X_...``) or of the hub acceleration (``SRC_HUB``) needs nothing else: names,
   spaces, the kernel's encoding, the codec's ``decode``, the ``n_obs`` everywhere follow
   from the tuple.  A noisy sensor channel names its :class:`SensorNoise` field
   (``noise=``, see :data:`NOISE_SOURCES`).
2. ``observation.py``: only for a log channel with a new scale: its (x0, x_max) in
   ``ObservationCodec.scales()`` and its name in :data:`LOG_SCALES` here.
3. ``kernels.py``: only for a new source (a quantity that is neither a state component
   nor the hub acceleration): a ``SRC_*`` code here and its value in
   ``kernels._log_source``.

Recipe: add a reward term (3 files)
-----------------------------------
1. ``layout.py``: append the term's name to :data:`REWARD_TERMS` (its output row and
   ``info["reward_terms"]`` key follow), add ``O_T_<NAME> = OUT_INDEX["term:<name>"]``,
   and a config row for its weight in :data:`CFG_NAMES` (``C_W_<NAME> = CFG["w_<name>"]``).
2. ``config.py``: the weight as a :class:`RewardWeights` field (default, unit,
   validation in ``__post_init__``) and its row in ``EnvConfig.config_vector``.
3. ``kernels.py``: compute the term in ``_env_values`` (read the weight via
   ``_post_consts``), store it in its row and add it to the reward.

After editing this module, the kernels' numba cache (keyed by ``kernels.py`` only) is
stale; :mod:`shimmy_env.envs.kernels` detects that through :data:`LAYOUT_FINGERPRINT`
(part of its ``BUILD_KEY``) and recompiles.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from ..physics import COEF_NAMES, STAT_NAMES, STATE_NAMES

__all__ = [
    "CFG_NAMES", "E_NAMES", "LOG_SCALES", "ObsChannel", "OBS_CHANNELS", "OBS_NAMES", "STATE_OBS_NAMES",
    "SENSOR_OBS_NAMES", "DELAYED_COLS", "OBSERVATION_MODES", "INFO_FIELDS", "INFO_KEYS", "REWARD_TERMS",
    "REWARD_TERM_KEYS", "COST_TERMS", "COST_KEYS",
    "OUT_ROWS", "OUT_INDEX", "N_OUT", "N_CFG", "N_E", "N_OBS", "observation_bounds", "mode_tables",
    "LAYOUT_FINGERPRINT",
]


def _index(names: tuple[str, ...]) -> dict[str, int]:
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate names in {names}")
    return {n: i for i, n in enumerate(names)}


# ---------------------------------------------------------------------------- physics arrays
_X = _index(STATE_NAMES)
X_Y, X_THETA, X_Y_DOT, X_THETA_DOT, X_DELTA = (_X[n] for n in ("y", "theta", "y_dot", "theta_dot", "Delta"))
#: Columns of the accelerations the physics returns at a window's end: (y'', theta'').
ACC_NAMES = ("y_ddot", "theta_ddot")
ACC_Y, ACC_THETA = 0, 1
_COEF = _index(tuple(COEF_NAMES))
COEF_L = _COEF["L"]  # caster length [m]
COEF_THETA_FP = _COEF["theta_fp"]  # free play [rad]
COEF_M, COEF_I, COEF_LCG, COEF_C_DELTA = (_COEF[n] for n in ("m", "I", "L_cg", "C_Delta"))  # [kg, kg m^2, m, N s/m]
_ST = _index(tuple(STAT_NAMES))
ST_THETA_ABSMAX = _ST["theta_absmax"]  # max |theta| over the window [rad]
ST_HUB_ABSMAX = _ST["hub_accel_absmax"]  # max |hub acceleration| [m/s^2]
ST_THETA_DOT_SQ = _ST["theta_dot_sq_int"]  # integral of theta'^2 [rad^2/s]

#: Window column of the physics' per-window arrays (V, c_sh (B, W); stats (B, W, N_STATS)):
#: an env step is one window.
W0 = 0
#: Rows of a step's (2, B) flags array.
F_TERM, F_TRUNC = 0, 1

# ---------------------------------------------------------------------------- config vector
#: Rows of the config vector (constants of the run; SI units unless noted).
CFG_NAMES = (
    "c_min",  # damper range [N m s/rad]
    "c_max",
    "alpha",  # actuator lag factor per step 1 - exp(-T / tau) (1: ideal) [-]
    "max_dc",  # rate limit per step [N m s/rad]
    "T",  # control period [s]
    "p_dist",  # probability of a runway disturbance per step [-]
    "sigma_y_dot",  # disturbance std of y' [m/s]
    "sigma_theta_dot",  # disturbance std of theta' [rad/s]
    "w_oscillation",  # reward weights [-]
    "w_acceleration",
    "w_effort",
    "deadband",  # oscillation term shape [-]
    "cap",
    "accel_ref_g",  # acceleration term saturation [g]
    "w_accel_excess",  # weight of the hinge on hub acceleration above accel_limit_g [-]
    "accel_limit_g",  # hub acceleration where the excess term starts [g]
    "accel_excess_cap",  # saturation of the excess term [-]
    "failure_penalty",  # fixed failure penalty [-] (< 0: automatic)
    "failure_horizon",  # horizon of the automatic penalty [steps]
    "noise_hub_accel",  # sensor noise std [m/s^2]
    "noise_theta",  # [rad]
    "noise_theta_dot",  # [rad/s]
    "V_ref",  # speed observation scale [m/s]
    "v_obs_max",  # upper bound of the speed observation [-]
    "mode",  # observation mode code (OBSERVATION_MODES index)
    "time_limit",  # truncation horizon [steps] (0: none)
    "theta_quantum",  # swivel encoder quantum 2 pi / 2^bits [rad] (0: none)
    "track_sigma",  # rms lateral track irregularity [m] (0: no runway track input)
    "track_inv_length",  # 1 / correlation length of the track irregularity [1/m]
    "mr_saturation",  # saturation index kappa of the damper's coefficient-current curve [-] (0: linear)
    "cost_hub_accel_limit_g",  # hub acceleration where the hub_accel_excess cost starts [g]
)
CFG = _index(CFG_NAMES)
C_CMIN, C_CMAX, C_ALPHA, C_MAXDC, C_T = (CFG[n] for n in ("c_min", "c_max", "alpha", "max_dc", "T"))
C_PDIST, C_SIG_YD, C_SIG_TD = (CFG[n] for n in ("p_dist", "sigma_y_dot", "sigma_theta_dot"))
C_W_OSC, C_W_ACC, C_W_EFF = (CFG[n] for n in ("w_oscillation", "w_acceleration", "w_effort"))
C_DEAD, C_CAP, C_AREF = (CFG[n] for n in ("deadband", "cap", "accel_ref_g"))
C_W_EXC, C_ALIM, C_ECAP = CFG["w_accel_excess"], CFG["accel_limit_g"], CFG["accel_excess_cap"]
C_PEN, C_HOR = CFG["failure_penalty"], CFG["failure_horizon"]
C_N_HUB, C_N_TH, C_N_TD = (CFG[n] for n in ("noise_hub_accel", "noise_theta", "noise_theta_dot"))
C_VREF, C_VOBS, C_MODE, C_TLIM = (CFG[n] for n in ("V_ref", "v_obs_max", "mode", "time_limit"))
C_QTH, C_TRK_SIG, C_TRK_INVL = (CFG[n] for n in ("theta_quantum", "track_sigma", "track_inv_length"))
C_MRSAT = CFG["mr_saturation"]
C_COST_ALIM = CFG["cost_hub_accel_limit_g"]
#: Log-scaled channels of the observation codec (``ObservationCodec.scales()`` keys): the
#: config vector holds x0 of scale k at ``C_X0 + k`` and asinh(x_max / x0) at ``C_ASINH + k``.
LOG_SCALES = ("y", "theta", "y_dot", "theta_dot", "Delta", "hub_accel")
C_X0 = len(CFG_NAMES)
C_ASINH = C_X0 + len(LOG_SCALES)
N_CFG = C_ASINH + len(LOG_SCALES)

# ---------------------------------------------------------------------------- per-env rows E
#: Rows of E (one column per env).
E_NAMES = (
    "C_Sh_command",  # commanded damper coefficient [N m s/rad]
    "C_Sh",  # applied damper coefficient [N m s/rad]
    "theta_ref",  # reward's swivel reference max(theta_fp, THETA_REF_FLOOR) [rad]
    "V",  # forward speed over the current step [m/s]
    "profile_on",  # 1.0 if the episode follows a speed profile
    "L",  # caster length of the episode [m]
    "noise_key",  # counter-based noise key (an integer < 2^53, exact in float64)
    "step",  # steps taken in the episode
    "track_r",  # lateral position of the runway track irregularity [m] (track input only)
    "current",  # lagged coil current in coefficient units c_min + u (c_max - c_min) [N m s/rad] (mr_saturation > 0)
)
_E = _index(E_NAMES)
E_CCMD, E_CAPP, E_THREF, E_V, E_PROF, E_L, E_KEY, E_STEP, E_TRK, E_CUR = (_E[n] for n in E_NAMES)
N_E = len(E_NAMES)

# ---------------------------------------------------------------------------- observation
#: Channel kinds: signed-log map of a physical value, V / V_ref, C_Sh / c_max.
LOG, SPEED, DAMPER = "log", "speed", "damper"
#: Source of a log channel that is not a state column: the hub lateral acceleration y'' + L theta''.
SRC_HUB = -1
#: Sensor-noise sources: SensorNoise field -> (config row of its std in SI, counter-noise channel).
NOISE_SOURCES = {"hub_accel_g": (C_N_HUB, 3), "theta_rad": (C_N_TH, 4), "theta_dot_radps": (C_N_TD, 5)}
#: Counter-noise channels of the runway disturbance (y', theta' magnitudes; event draw).
NOISE_CH_DIST_YD, NOISE_CH_DIST_TD, NOISE_CH_DIST_EVENT = 0, 1, 12
#: Counter-noise channels of the runway track irregularity (per-step increment; initial value).
NOISE_CH_TRACK, NOISE_CH_TRACK0 = 7, 8
#: Quantised sensor channels: config row name of the quantum -> its row.
QUANTUM_SOURCES = {"theta_quantum": C_QTH}


@dataclass(frozen=True)
class ObsChannel:
    """One observation channel.

    Parameters
    ----------
    name : str
        Channel name (for a log channel also its codec scale, one of :data:`LOG_SCALES`).
    kind : {"log", "speed", "damper"}
        ``log``: ``clip(asinh(v / x0) / asinh(x_max / x0), -1, 1)``, range [-1, 1];
        ``speed``: V / V_ref, range [0, max_speed / V_ref]; ``damper``: C_Sh / c_max, [0, 1].
    source : int
        For a log channel: the state column ``X_*`` or :data:`SRC_HUB`.
    noise : str or None
        SensorNoise field of the channel's Gaussian noise (a key of :data:`NOISE_SOURCES`).
    quantum : str or None
        Config row of the channel's quantisation step (a key of :data:`QUANTUM_SOURCES`):
        the reading is ``q * round((value + noise) / q)`` when that row is > 0.
    """

    name: str
    kind: str = LOG
    source: int = 0
    noise: str | None = None
    quantum: str | None = None


#: Observation channels of each mode, in order.
OBS_CHANNELS: dict[str, tuple[ObsChannel, ...]] = {
    "state": (
        ObsChannel("y", LOG, X_Y),
        ObsChannel("theta", LOG, X_THETA),
        ObsChannel("y_dot", LOG, X_Y_DOT),
        ObsChannel("theta_dot", LOG, X_THETA_DOT),
        ObsChannel("Delta", LOG, X_DELTA),
        ObsChannel("V", SPEED),
        ObsChannel("C_Sh", DAMPER),
    ),
    "sensor": (
        ObsChannel("hub_accel", LOG, SRC_HUB, "hub_accel_g"),
        ObsChannel("theta", LOG, X_THETA, "theta_rad", "theta_quantum"),
        ObsChannel("theta_dot", LOG, X_THETA_DOT, "theta_dot_radps"),
        ObsChannel("V", SPEED),
        ObsChannel("C_Sh", DAMPER),
    ),
}
OBSERVATION_MODES = tuple(OBS_CHANNELS)
MODE_STATE, MODE_SENSOR = OBSERVATION_MODES.index("state"), OBSERVATION_MODES.index("sensor")
OBS_NAMES = {m: tuple(c.name for c in chs) for m, chs in OBS_CHANNELS.items()}
STATE_OBS_NAMES = OBS_NAMES["state"]
SENSOR_OBS_NAMES = OBS_NAMES["sensor"]
N_OBS = {m: len(chs) for m, chs in OBS_CHANNELS.items()}
#: Columns of each mode that a measurement delay (``EnvConfig.measurement_delay_steps``) holds
#: back: every measured channel (log and speed); not the damper channel, which is the
#: controller's own model of the damper (its command history through the known lag).
DELAYED_COLS = {m: tuple(j for j, c in enumerate(chs) if c.kind != DAMPER) for m, chs in OBS_CHANNELS.items()}


def mode_tables(channels: tuple[ObsChannel, ...]) -> tuple[tuple[int, ...], ...]:
    """Kernel tables of a mode's channels: per log channel its (column, source, scale index,
    noise config row, noise channel) as five tuples, then (speed column,), (damper column,).
    ValueError for a log channel without a scale or a mode without one speed and one damper channel."""
    logs = [(j, c) for j, c in enumerate(channels) if c.kind == LOG]
    for _, c in logs:
        if c.name not in LOG_SCALES:
            raise ValueError(f"log channel {c.name!r} has no scale in LOG_SCALES")
    kinds = [c.kind for c in channels]
    if kinds.count(SPEED) != 1 or kinds.count(DAMPER) != 1 or any(k not in (LOG, SPEED, DAMPER) for k in kinds):
        raise ValueError(f"channels {[c.name for c in channels]}: need one speed and one damper channel, "
                         "the rest log channels")
    noise = [NOISE_SOURCES[c.noise] if c.noise else (-1, -1) for _, c in logs]
    return (tuple(j for j, _ in logs), tuple(c.source for _, c in logs),
            tuple(LOG_SCALES.index(c.name) for _, c in logs), tuple(r for r, _ in noise),
            tuple(ch for _, ch in noise), (kinds.index(SPEED),), (kinds.index(DAMPER),))


# Per-mode kernel tables (integer tuples: numba constants).  *_COL: observation column,
# *_SRC: source, *_SCALE: LOG_SCALES index, *_NROW / *_NCH: noise config row / channel (-1: none).
(STATE_LOG_COL, STATE_LOG_SRC, STATE_LOG_SCALE, STATE_LOG_NROW, STATE_LOG_NCH, (STATE_OBS_V,),
 (STATE_OBS_C,)) = mode_tables(OBS_CHANNELS["state"])
(SENSOR_LOG_COL, SENSOR_LOG_SRC, SENSOR_LOG_SCALE, SENSOR_LOG_NROW, SENSOR_LOG_NCH, (SENSOR_OBS_V,),
 (SENSOR_OBS_C,)) = mode_tables(OBS_CHANNELS["sensor"])
#: Config row of each sensor-mode log channel's quantum (-1: not quantised).
SENSOR_LOG_QROW = tuple(QUANTUM_SOURCES[c.quantum] if c.quantum else -1
                        for c in OBS_CHANNELS["sensor"] if c.kind == LOG)
#: Scratch floats per env the observation encoder needs.
N_LOG_MAX = max(len(STATE_LOG_COL), len(SENSOR_LOG_COL))


def observation_bounds(mode: str, v_obs_max: float) -> tuple[list[float], list[float]]:
    """(low, high) of every channel of ``mode`` (by kind: log [-1, 1], speed [0, v_obs_max],
    damper [0, 1]); ``v_obs_max`` = max speed / V_ref [-]."""
    lo = {LOG: -1.0, SPEED: 0.0, DAMPER: 0.0}
    hi = {LOG: 1.0, SPEED: v_obs_max, DAMPER: 1.0}
    chs = OBS_CHANNELS[mode]
    return [lo[c.kind] for c in chs], [hi[c.kind] for c in chs]


# ---------------------------------------------------------------------------- step output rows
#: Named cost terms of constrained RL (Safety-Gymnasium's convention: ``info["cost"]`` is their
#: sum, ``info["cost_<name>"]`` each term; costs never enter the reward): (name, meaning).  Each
#: term is in [0, 1] per step; a step that ends in physical failure costs 1 in each.
COST_TERMS = (
    ("contact", "1.0 if max|theta| over the step > theta_ref = max(theta_fp, 1e-5 rad): the swivel beyond "
                "the free play, at the stops"),
    ("hub_accel_excess", "clip(max|hub accel| / cost_hub_accel_limit_g - 1, 0, 1): the step's hub "
                         "acceleration peak above the limit, relative to it"),
)
COST_KEYS = tuple(f"cost_{k}" for k, _ in COST_TERMS)
#: Per-step ``info`` entries (besides ``reward_terms``): (key, unit, meaning), in row order.
INFO_FIELDS = (
    ("C_Sh", "N m s/rad", "applied damper coefficient over the step"),
    ("C_Sh_command", "N m s/rad", "commanded coefficient (after clipping, before actuator lag)"),
    ("damper_moment", "N m", "C_Sh * theta' at the end of the step"),
    ("damper_power", "W", "mean power dissipated by the damper over the step, >= 0"),
    ("theta_absmax_rad", "rad", "max |theta| over the step"),
    ("theta_absmax_rel", "-", "max |theta| / theta_ref over the step"),
    ("hub_accel_absmax_g", "g", "max |hub lateral acceleration| over the step"),
    ("speed_kmh", "km/h", "forward speed over the step"),
    ("time_s", "s", "episode time at the end of the step"),
    ("failed", "-", "1.0 if the step ended in physical failure"),
    ("cost", "-", "sum of the cost terms of the step (COST_TERMS), in [0, 2]"),
    *((key, "-", meaning) for key, (_, meaning) in zip(COST_KEYS, COST_TERMS)),
)
INFO_KEYS = tuple(k for k, _, _ in INFO_FIELDS)
#: Signed reward terms (``info["reward_terms"]``; they sum to the reward): (key, meaning).
REWARD_TERMS = (
    ("oscillation", "-w_osc * clip((rho - deadband) / (cap - deadband), 0, 1)"),
    ("acceleration", "-w_acc * min(max|hub accel| / accel_ref, 1)"),
    ("effort", "-w_eff * C_Sh / c_max"),
    ("failure", "-penalty on the step of a physical failure"),
    ("accel_excess", "-w_exc * clip(max|hub accel| / accel_limit - 1, 0, accel_excess_cap)"),
)
REWARD_TERM_KEYS = tuple(k for k, _ in REWARD_TERMS)
#: Rows of a step's output array: reward, terminated (1.0 / 0.0), the info values, the terms.
OUT_ROWS = ("reward", "terminated") + INFO_KEYS + tuple(f"term:{k}" for k in REWARD_TERM_KEYS)
OUT_INDEX = _index(OUT_ROWS)
O_REW, O_TERM = OUT_INDEX["reward"], OUT_INDEX["terminated"]
O_INFO = OUT_INDEX[INFO_KEYS[0]]  # first info row; the info rows are O_INFO .. O_TERMS - 1
O_TERMS = OUT_INDEX[f"term:{REWARD_TERM_KEYS[0]}"]  # first term row; the terms run to N_OUT - 1
N_OUT = len(OUT_ROWS)
O_C_SH, O_C_CMD, O_MOMENT, O_POWER = (OUT_INDEX[k] for k in ("C_Sh", "C_Sh_command", "damper_moment",
                                                             "damper_power"))
O_TH_MAX, O_TH_REL, O_ACC_G = (OUT_INDEX[k] for k in ("theta_absmax_rad", "theta_absmax_rel",
                                                      "hub_accel_absmax_g"))
O_SPEED, O_TIME, O_FAILED = (OUT_INDEX[k] for k in ("speed_kmh", "time_s", "failed"))
O_COST = OUT_INDEX["cost"]
O_COST_CONTACT, O_COST_HUB = (OUT_INDEX[k] for k in COST_KEYS)
O_T_OSC, O_T_ACC, O_T_EFF, O_T_FAIL, O_T_EXC = (OUT_INDEX[f"term:{k}"] for k in REWARD_TERM_KEYS)
# the vector env and the SB3 adapter read the rows in this order
assert (O_REW, O_TERM, O_INFO, O_TERMS) == (0, 1, 2, 2 + len(INFO_KEYS))


def _fingerprint() -> int:
    """Hash of every name and index above (63 bits): kernels compiled against another
    layout are detected by it (see :mod:`shimmy_env.envs.kernels`)."""
    items = sorted((k, repr(v)) for k, v in globals().items()
                   if k.isupper() and isinstance(v, (int, tuple, dict, str)))
    return int(hashlib.sha256(repr(items).encode()).hexdigest()[:15], 16)


#: Fingerprint of this layout (compiled into the kernels).
LAYOUT_FINGERPRINT = _fingerprint()
