"""Episode sampling of ``NLGShimmy-v0`` at reset: the random draws and the reset options.

:func:`draw_episodes` validates the ``options`` of a reset, draws what they leave open
from each env's own generator and returns the new episodes' values; the batched core
(:meth:`~shimmy_env.envs.core.NLGShimmyCore.reset_rows`) then writes them into its arrays.
Nothing is changed before everything is validated.

Random numbers: each episode draws ``rng.random(5)`` from its env's
``numpy.random.Generator`` (speed, free play, IC scale, IC sign, noise key), so env i of a
batch seeded ``s`` reproduces a single env seeded ``s + i``.  With a reset focus
(``EnvConfig.focus.fraction > 0``) it draws a sixth number, which picks the focus box.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..common import check_real
from ..physics import KMH, NLGParams, pack_coefficients, paper_initial_state
from .config import EnvConfig, resolve_params

__all__ = ["OPTION_KEYS", "Episodes", "draw_episodes"]

#: Keys accepted in ``reset(options=...)``.
OPTION_KEYS = (
    "speed_kmh",
    "free_play_rad",
    "ic_scale",
    "initial_state",
    "params",
    "speed_profile",
    "profile_accel_mps2",
    "c_sh_init",
)
#: Option the vector env consumes itself (which envs to reset).
RESET_MASK = "reset_mask"


@dataclass
class Episodes:
    """The values of n new episodes (row j: the j-th reset env), all validated.

    Attributes
    ----------
    x0 : ndarray (n, 5)
        Initial states (SI).
    coef : ndarray (1 or n, N_COEF)
        Packed coefficients of the episodes' parameters (one row: the base parameters).
    free_play : ndarray (n,)
        Free play theta_fp [rad].
    c0 : ndarray (n,)
        Initial damper coefficient [N m s/rad].
    V0 : ndarray (n,)
        Initial speed [m/s] (a profile's first value where there is one).
    profiles : list of ndarray or None
        Speeds [m/s] per step of each episode's profile (None: constant speed for all).
    key : ndarray (n,)
        Noise keys (53-bit integers as floats).
    ic_scale : ndarray (n,)
        Signed initial-condition scale (NaN with an explicit initial state).
    params : NLGParams or None
        Per-episode parameters from the options (None: the base parameters).
    """

    x0: NDArray[np.float64]
    coef: NDArray[np.float64]
    free_play: NDArray[np.float64]
    c0: NDArray[np.float64]
    V0: NDArray[np.float64]
    profiles: list[NDArray[np.float64]] | None
    key: NDArray[np.float64]
    ic_scale: NDArray[np.float64]
    params: NLGParams | None


def _option_array(options: Mapping[str, Any], name: str, n: int, lo: float, hi: float,
                  unit: str) -> NDArray[np.float64] | None:
    if name not in options or options[name] is None:
        return None
    try:
        arr = np.asarray(options[name], dtype=float) if not isinstance(options[name], bool) else None
    except (TypeError, ValueError):  # e.g. "fast": name the option, not only the value
        arr = None
    if arr is None or arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
        raise ValueError(f"options[{name!r}] = {options[name]!r} must be a number or {n} numbers")
    arr = np.broadcast_to(arr, (n,)).astype(float)
    bad = ~np.isfinite(arr) | (arr < lo) | (arr > hi)
    if np.any(bad):
        raise ValueError(f"options[{name!r}] = {arr[bad][0]!r} {unit} is out of range: must be in "
                         f"[{lo:g}, {hi:g}]")
    return arr


def _initial_state(cfg: EnvConfig, value: Any, n: int) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape not in ((5,), (n, 5)) or not np.all(np.isfinite(arr)):
        raise ValueError(f"options['initial_state'] = {value!r} must be 5 finite numbers "
                         "[y (m), theta (rad), y' (m/s), theta' (rad/s), Delta (m)]"
                         + (f" or an array ({n}, 5)" if n > 1 else ""))
    arr = np.broadcast_to(arr, (n, 5))
    if np.any(np.abs(arr[:, 1]) >= cfg.theta_limit_rad) or np.any(np.abs(arr[:, 0]) >= cfg.y_limit) \
            or np.any(np.abs(arr) > 1e6):
        raise ValueError(f"options['initial_state'] = {value!r} is out of range: need |theta| < "
                         f"{cfg.theta_limit_rad:g} rad, |y| < {cfg.y_limit:g} m, all |x| <= 1e6")
    return arr.copy()


def check_options(options: Mapping[str, Any] | None) -> Mapping[str, Any]:
    """``options`` as a mapping ({} for None); ValueError for a non-mapping or unknown keys."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"options = {options!r} must be a dict")
    bad = sorted(set(options) - set(OPTION_KEYS) - {RESET_MASK})
    if bad:
        raise ValueError(f"unknown reset option(s) {bad}: allowed {list(OPTION_KEYS)}")
    return options


def _row_ranges(pair: tuple[float, float], box: tuple[float, float], in_box: NDArray[np.bool_], *,
                log: bool) -> NDArray[np.float64]:
    """(n, 2) per-episode ranges: ``pair``, or ``box`` where ``in_box``; the logs of the ends if
    ``log`` (taken with math.log as before the focus existed, so the draws without one stay
    bit-equal)."""
    f = math.log if log else float
    out = np.tile([f(pair[0]), f(pair[1])], (in_box.size, 1))
    out[in_box] = (f(box[0]), f(box[1]))
    return out


def draw_episodes(cfg: EnvConfig, base_coef: NDArray[np.float64], base_ic: NDArray[np.float64],
                  rngs: Sequence[np.random.Generator], rows: NDArray[np.intp],
                  options: Mapping[str, Any] | None) -> Episodes:
    """New episodes for envs ``rows``: ``rngs[i].random(5)`` per env (6 with a focus), then ``options``
    (see the env docstring's Starting State).  ``base_coef`` (N_COEF,) and ``base_ic`` (5,)
    are the packed base parameters and their paper initial condition."""
    options = check_options(options)
    n = rows.size
    focus = cfg.focus
    n_draw = 6 if focus.fraction > 0.0 else 5  # the 6th number only with a focus: v0's draws stay
    U = np.empty((n, n_draw))
    for j, i in enumerate(rows.tolist()):
        U[j] = rngs[i].random(n_draw)
    in_box = U[:, 5] < focus.fraction if n_draw == 6 else np.zeros(n, dtype=bool)
    sp = _row_ranges(cfg.speed_range_kmh, focus.speed_range_kmh, in_box, log=False)
    speed_kmh = sp[:, 0] + U[:, 0] * (sp[:, 1] - sp[:, 0])
    lf = _row_ranges(cfg.free_play_range_rad, focus.free_play_range_rad, in_box, log=True)
    fp = np.exp(lf[:, 0] + U[:, 1] * (lf[:, 1] - lf[:, 0]))
    ls = _row_ranges(cfg.ic_scale_range, focus.ic_scale_range, in_box, log=True)
    scale = np.exp(ls[:, 0] + U[:, 2] * (ls[:, 1] - ls[:, 0]))
    if cfg.random_ic_sign:
        scale = np.where(U[:, 3] < 0.5, -scale, scale)
    key = np.floor(U[:, 4] * 9007199254740992.0)  # 53-bit integer

    ep_params: NLGParams | None = None
    v = _option_array(options, "speed_kmh", n, 0.0, cfg.max_speed_kmh, "km/h")
    if v is not None:
        speed_kmh = v
    v = _option_array(options, "free_play_rad", n, 0.0, 0.5 * cfg.theta_limit_rad, "rad")
    if v is not None:
        fp = v
    v = _option_array(options, "ic_scale", n, -1e3, 1e3, "")
    if v is not None:
        scale = v
    if options.get("params") is not None:
        ep_params = resolve_params(options["params"], cfg.base_params)
    coef_rows = base_coef[None] if ep_params is None else pack_coefficients(ep_params)
    ic = base_ic if ep_params is None else paper_initial_state(ep_params)
    x0 = scale[:, None] * ic[None]
    if options.get("initial_state") is not None:
        x0 = _initial_state(cfg, options["initial_state"], n)
        scale = np.full(n, np.nan)
    c0 = np.full(n, cfg.c_min)
    c_opt = _option_array(options, "c_sh_init", n, cfg.c_min, cfg.c_max, "N m s/rad")
    if c_opt is not None:
        c0 = c_opt
    spec = options.get("speed_profile", cfg.speed_profile)
    accel = options.get("profile_accel_mps2", cfg.profile_accel_mps2)
    if accel is not None:
        accel = check_real("profile_accel_mps2", accel, 0.0, 1e4, "m/s^2")
    V0 = speed_kmh * KMH
    profiles = None
    if spec is not None and not (isinstance(spec, str) and spec == "constant"):
        profiles = []
        for j, v0 in enumerate(V0.tolist()):
            prof = cfg.profile_table(spec, v0, accel)
            assert prof is not None
            profiles.append(prof)
            V0[j] = prof[0]
    return Episodes(x0=x0, coef=coef_rows, free_play=fp, c0=c0, V0=V0, profiles=profiles, key=key,
                    ic_scale=scale, params=ep_params)
