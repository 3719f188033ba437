"""Value checks of a training config beyond its layout (used by :func:`shimmy_env.train.config.validate`):
every value is checked before any SB3 model or env is built, so a bad config fails in
validation with a :class:`CheckFailed` (re-raised by ``validate`` as its ConfigError) naming
the key, the value and the allowed range.

* :func:`check_env_values`: ``env_kwargs`` build an :class:`~shimmy_env.envs.config.EnvConfig`;
* :func:`check_eval_points`: the validation speeds / free plays / IC scales are inside the env's ranges;
* :func:`check_policy`: ``policy`` is one of the algorithm's policy names, and ``policy_kwargs``
  are keywords of that policy class;
* :func:`check_algo_values`: numeric algorithm keywords (``batch_size``, ``learning_rate``, ...)
  have the right type and range;
* :func:`check_normalize`: the ``normalize`` kwargs pass the model card's own check
  (:meth:`~shimmy_env.control.model_card.NormalizationSpec.from_dict`) and VecNormalize's ranges;
* :func:`check_budget`: ``n_timesteps``, ``n_envs`` and the memory of what the config allocates
  (:func:`shimmy_env.limits.train_cost`) against the limits of :mod:`shimmy_env.limits`
  (skipped inside :func:`shimmy_env.limits.disabled`, the ``--no-limits`` of ``train``).
"""

from __future__ import annotations

import inspect
import math
from typing import Any

__all__ = ["CheckFailed", "check_algo_values", "check_budget", "check_env_values", "check_eval_points",
           "check_normalize", "check_policy", "check_timesteps"]

#: name -> (integer?, low, high, low strict?) of numeric algorithm keywords.
ALGO_RANGES: dict[str, tuple[bool, float, float, bool]] = {
    "learning_rate": (False, 0.0, 10.0, True),
    "n_steps": (True, 1, 1e9, False),
    "batch_size": (True, 1, 1e9, False),
    "n_epochs": (True, 1, 1e6, False),
    "gamma": (False, 0.0, 1.0, False),
    "gae_lambda": (False, 0.0, 1.0, False),
    "clip_range": (False, 0.0, 1e3, True),
    "vf_coef": (False, 0.0, 1e6, False),
    "max_grad_norm": (False, 0.0, 1e9, True),
    "buffer_size": (True, 1, 1e10, False),
    "learning_starts": (True, 0, 1e10, False),
    "tau": (False, 0.0, 1.0, False),
    "gradient_steps": (True, -1, 1e9, False),
    "policy_delay": (True, 1, 1e9, False),
    "target_policy_noise": (False, 0.0, 1e3, False),
    "target_noise_clip": (False, 0.0, 1e3, False),
    "target_update_interval": (True, 1, 1e9, False),
}


class CheckFailed(ValueError):
    """A value out of range (``config.validate`` re-raises it as a ConfigError)."""


def _fail(source: str, msg: str) -> Any:
    raise CheckFailed(f"{source}: {msg}")


def check_algo_values(hp: dict[str, Any], source: str, sec: str) -> None:
    """Type and range of the numeric algorithm keywords in ``hp`` (``lin_<x>`` schedules allowed
    where SB3 takes a schedule)."""
    for key, (integer, lo, hi, strict) in ALGO_RANGES.items():
        if key not in hp:
            continue
        v = hp[key]
        if isinstance(v, str) and v.startswith("lin_") and key in ("learning_rate", "clip_range"):
            try:
                v = float(v.split("_", 1)[1])
            except ValueError:
                _fail(source, f"{sec}.{key} = {hp[key]!r}: a schedule is lin_<number>, e.g. lin_3e-4")
        kind = "an integer" if integer else "a number"
        rng = f"{'(' if strict else '['}{lo:g}, {hi:g}]"
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            _fail(source, f"{sec}.{key} = {hp[key]!r} must be {kind} in {rng}")
        x = float(v)
        if not math.isfinite(x) or x < lo or x > hi or (strict and x <= lo) or (integer and x != int(x)):
            _fail(source, f"{sec}.{key} = {hp[key]!r} must be {kind} in {rng}")


def check_env_values(env_kwargs: dict[str, Any], source: str, sec: str) -> Any:
    """The EnvConfig of ``env_kwargs`` (``render_mode`` aside); ConfigError naming a bad value."""
    from shimmy_env.envs.config import EnvConfig

    kw = {k: v for k, v in env_kwargs.items() if k != "render_mode"}
    mode = env_kwargs.get("render_mode")
    if mode not in (None, "rgb_array", "ansi", "human"):
        _fail(source, f"{sec}.env_kwargs.render_mode = {mode!r} must be null, 'rgb_array', 'ansi' or 'human'")
    try:
        return EnvConfig.from_kwargs(None, **kw)
    except (TypeError, ValueError, OverflowError) as e:
        return _fail(source, f"{sec}.env_kwargs: {e}")


def check_eval_points(ev: Any, env: Any, source: str) -> None:
    """The validation set of ``shimmy_env.eval`` inside the env's ranges (``env`` an EnvConfig)."""
    for v in ev.speeds_kmh:
        if not 0.0 <= v <= env.max_speed_kmh:
            _fail(source, f"shimmy_env.eval.speeds_kmh has {v!r}: every speed must be in "
                          f"[0, {env.max_speed_kmh:g}] km/h (the env's max_speed_kmh)")
    for fp in ev.free_plays_rad:
        if not 0.0 < fp <= 0.5 * env.theta_limit_rad:
            _fail(source, f"shimmy_env.eval.free_plays_rad has {fp!r}: every free play must be in "
                          f"(0, {0.5 * env.theta_limit_rad:g}] rad (half the env's theta_limit_rad)")
    for s in ev.ic_scales:
        if s == 0.0 or abs(s) > 1e3:
            _fail(source, f"shimmy_env.eval.ic_scales has {s!r}: every IC scale must be nonzero with |scale| <= 1000")


def check_policy(hp: dict[str, Any], algo_cls: Any, policy_kwargs: Any, source: str, sec: str) -> None:
    """``policy`` is a policy name of ``algo_cls`` and ``policy_kwargs`` are keywords of it."""
    name = hp.get("policy", "MlpPolicy")
    aliases = dict(getattr(algo_cls, "policy_aliases", {}) or {})
    if not isinstance(name, str) or name not in aliases:
        _fail(source, f"{sec}.policy = {name!r}; allowed for {algo_cls.__name__}: {sorted(aliases)}")
    if policy_kwargs is None:
        return
    params = inspect.signature(aliases[name].__init__).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    allowed = set(params) - {"self", "observation_space", "action_space", "lr_schedule"}
    for k in policy_kwargs:
        if k not in allowed:
            _fail(source, f"unknown key {sec}.policy_kwargs.{k} for {name}; allowed: {sorted(allowed)}")


#: VecNormalize's defaults (stable-baselines3), filled in before the card's check.
_VECNORMALIZE_DEFAULTS = {"training": True, "norm_obs": True, "norm_reward": True, "clip_obs": 10.0,
                          "clip_reward": 10.0, "gamma": 0.99, "epsilon": 1e-8}


def check_normalize(norm: dict[str, Any], source: str, sec: str) -> None:
    """``normalize`` kwargs (keys already checked against VecNormalize) that the run's model card
    will accept: ``norm_obs`` / ``norm_reward`` / ``training`` bools, ``clip_obs`` and
    ``epsilon`` finite and > 0 (the card's own validator), ``clip_reward`` finite and > 0,
    ``gamma`` in [0, 1], ``norm_obs_keys`` null (the observation is a Box)."""
    from shimmy_env.control.model_card import NORMALIZATION_FILE, ModelCardError, NormalizationSpec

    kw = {**_VECNORMALIZE_DEFAULTS, **norm}
    try:
        NormalizationSpec.from_dict({"file": NORMALIZATION_FILE, **{k: kw[k] for k in
                                     ("norm_obs", "norm_reward", "clip_obs", "epsilon")}}, f"{sec}.normalize")
    except ModelCardError as e:
        _fail(source, str(e).replace("normalize: normalization: ", "normalize."))
    if not isinstance(kw["training"], bool):
        _fail(source, f"{sec}.normalize.training = {kw['training']!r} must be true or false")
    for key, lo, hi, strict in (("clip_reward", 0.0, math.inf, True), ("gamma", 0.0, 1.0, False)):
        v = kw[key]
        ok = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi
        if not ok or (strict and v <= lo):
            _fail(source, f"{sec}.normalize.{key} = {v!r} must be a finite number "
                          + ("> 0" if strict else f"in [{lo:g}, {hi:g}]"))
    if norm.get("norm_obs_keys") is not None:
        _fail(source, f"{sec}.normalize.norm_obs_keys = {norm['norm_obs_keys']!r} must be null (a Box observation)")


def check_timesteps(n: int, source: str, key: str) -> None:
    """A training budget ``n`` [env-steps] <= :data:`~shimmy_env.limits.MAX_TRAIN_TIMESTEPS` (``key``
    names it; nothing checked inside :func:`shimmy_env.limits.disabled`)."""
    from shimmy_env import limits

    if limits.enabled() and n > limits.MAX_TRAIN_TIMESTEPS:
        shown = n if n < 1e15 else format(float(n), ".3g")
        _fail(source, f"{key} = {shown} is past the limit {limits.MAX_TRAIN_TIMESTEPS:.3g} env-steps "
                      "(pass --no-limits to train anyway)")


def check_budget(hp: dict[str, Any], settings: Any, env: Any, policy_kwargs: Any, on_policy: bool, source: str,
                 sec: str) -> None:
    """``n_timesteps`` <= :data:`~shimmy_env.limits.MAX_TRAIN_TIMESTEPS`, ``n_envs`` <=
    :data:`~shimmy_env.limits.MAX_TRAIN_ENVS`, and the memory of :func:`~shimmy_env.limits.train_cost`
    within the machine's (``hp`` after the type checks; ``env`` the EnvConfig; nothing
    checked inside :func:`shimmy_env.limits.disabled`; ``policy_kwargs`` the parsed dict or None)."""
    from shimmy_env import limits
    from shimmy_env.envs.layout import N_OBS

    if not limits.enabled():
        return
    check_timesteps(hp["n_timesteps"], source, f"{sec}.n_timesteps")
    if hp["n_envs"] > limits.MAX_TRAIN_ENVS:
        _fail(source, f"{sec}.n_envs = {hp['n_envs']!r} is past the limit {limits.MAX_TRAIN_ENVS} "
                      "(pass --no-limits to train anyway)")
    lstm = (policy_kwargs or {}).get("lstm_hidden_size", 256) if settings.algo == "ppo_lstm" else 0
    if isinstance(lstm, bool) or not isinstance(lstm, int) or not 0 <= lstm <= 1_000_000:
        _fail(source, f"{sec}.policy_kwargs.lstm_hidden_size = {lstm!r} must be an integer in [1, 1000000]")
    pre = settings.pretrain
    cost = limits.train_cost(
        n_envs=int(hp["n_envs"]), obs_size=N_OBS[env.observation_mode], frame_stack=int(hp.get("frame_stack", 1)),
        on_policy=on_policy, n_steps=int(hp.get("n_steps", 2048)),
        batch_size=int(hp.get("batch_size", 64 if on_policy else 256)),
        buffer_size=int(hp.get("buffer_size", 1_000_000)), lstm_hidden=lstm,
        demo_env_steps=int(pre.env_steps) if pre.controller is not None else 0, sec=sec, what=source)
    try:
        limits.check(cost)
    except limits.LimitError as e:
        _fail(source, str(e).replace(f"{source} (", "the config (", 1))
