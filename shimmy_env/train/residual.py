"""Training a residual policy (:mod:`shimmy_env.control.residual`): the config's
``shimmy_env.residual`` block and what the trainer does with it.

A config such as::

    shimmy_env:
      residual:
        controller: "ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200"
        scale: 0.3              # env action = clip(law + 0.3 * clip(policy, -1, 1), -1, 1)
        critic_env_steps: 1.0e+6  # optional: PPO's first env-steps with the actor frozen

makes :func:`~shimmy_env.train.train`

* wrap the raw training and validation envs in
  :class:`~shimmy_env.control.residual.ResidualVecEnv` (under VecNormalize / VecFrameStack:
  :func:`wrap_env`), with the law built for the config's env (:func:`residual_action`);
* zero the policy's action output layer before learning
  (:func:`~shimmy_env.control.residual.zero_action_output`), so the initial deterministic
  policy is the law, exactly;
* freeze the actor for ``critic_env_steps`` (the imitation warm start's
  :func:`~shimmy_env.train.pretrain.freeze_actor`), so the critic learns the law's returns
  before the correction moves;
* record the law's canonical spec and the scale in the model card (:func:`residual_spec`), from
  which the evaluation rebuilds the same composition.

It excludes ``shimmy_env.pretrain`` (cloning) and ``init_action`` (the output starts at zero).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from shimmy_env import ENV_ID

__all__ = ["ResidualSettings", "check_residual", "residual_action", "residual_spec", "wrap_env"]


@dataclass(frozen=True)
class ResidualSettings:
    """The ``shimmy_env.residual`` block of a config.

    Attributes
    ----------
    controller : str or None
        Spec of the base law (``"ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,
        ref_speed_kmh=200"``; a law of the controller registry, not a model); None: off.
    scale : float
        Bound of the correction [-], in (0, 2] (action units: C_Sh moves by at most
        ``scale / 2 (c_max - c_min)``).
    critic_env_steps : int
        The first env-steps with the actor frozen (value-function warm-up on the law), >= 0,
        < ``n_timesteps``; PPO only.
    """

    controller: str | None = None
    scale: float = 0.3
    critic_env_steps: int = 0


def check_residual(settings: Any, n_timesteps: int, source: str, error: type[Exception] = ValueError) -> None:
    """Check the ``shimmy_env.residual`` block of validated ``settings`` (a TrainSettings)
    against the rest of the config; raise ``error`` naming the key (the config's ConfigError)."""
    res = settings.residual
    if res.controller is None:
        return
    from shimmy_env.control.residual import check_scale

    try:
        check_scale(res.scale, f"{source}: shimmy_env.residual")
    except ValueError as e:
        raise error(str(e)) from None
    if settings.pretrain.controller is not None:
        raise error(f"{source}: shimmy_env.residual and shimmy_env.pretrain: a residual policy starts as its "
                    "law (no cloning); use one or the other")
    if settings.init_action is not None:
        raise error(f"{source}: shimmy_env.init_action with shimmy_env.residual: the residual's output starts "
                    "at zero (the law's action); remove init_action")
    if res.critic_env_steps and settings.algo != "ppo":
        raise error(f"{source}: shimmy_env.residual.critic_env_steps is for algo ppo (got {settings.algo!r})")
    if res.critic_env_steps >= n_timesteps:
        raise error(f"{source}: shimmy_env.residual.critic_env_steps = {res.critic_env_steps} must be below "
                    f"n_timesteps = {n_timesteps} (the actor would never train)")


def residual_action(settings: Any, env_kwargs: dict[str, Any]) -> Any:
    """The :class:`~shimmy_env.control.residual.ResidualAction` of a config (its settings and
    ``env_kwargs`` of ``NLGShimmy-v0``), or None when ``residual.controller`` is not set."""
    res = settings.residual
    if res.controller is None:
        return None
    from shimmy_env.control.registry import make_controller
    from shimmy_env.control.residual import ResidualAction, law_config

    return ResidualAction(make_controller(res.controller, law_config(ENV_ID, env_kwargs)),  # type: ignore[arg-type]
                          res.scale)


def wrap_env(venv: Any, settings: Any, env_kwargs: dict[str, Any]) -> Any:
    """``venv`` (raw observations) in a :class:`~shimmy_env.control.residual.ResidualVecEnv`
    for a residual config; unchanged otherwise."""
    action = residual_action(settings, env_kwargs)
    if action is None:
        return venv
    from shimmy_env.control.residual import ResidualVecEnv

    return ResidualVecEnv(venv, action)


def residual_spec(settings: Any, env_kwargs: dict[str, Any]) -> Any:
    """The model card's :class:`~shimmy_env.control.model_card.ResidualSpec` (the law's
    canonical spec and the scale), or None without a residual."""
    action = residual_action(settings, env_kwargs)
    if action is None:
        return None
    from shimmy_env.control.model_card import ResidualSpec

    return ResidualSpec(controller=action.law.spec, scale=action.scale)
