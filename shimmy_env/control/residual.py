"""Residual policies: a classical law's action plus a bounded learned correction.

A residual policy acts with::

    a_env = clip(a_law(obs) + scale * clip(a_policy, -1, 1), -1, 1)

in the env's action space [-1, 1] (``C_Sh = c_min + (a + 1) / 2 (c_max - c_min)``), where
``a_law`` is a law of the controller registry (``"ramp:deadband=0.0175,..."``) evaluated on the
raw, single-frame observation the env returns, and ``a_policy`` the learned policy's action on
its own (normalised, frame-stacked) input.  The correction is bounded by ``scale`` [-] (at most
``scale / 2`` of the damper range either way).  With the policy's action output layer at zero
(:func:`zero_action_output`) the initial deterministic policy is the law, exactly.

One implementation, :class:`ResidualAction`, composes the action everywhere:

* in training, :class:`ResidualVecEnv` wraps the raw SB3 ``VecEnv`` (below VecNormalize and
  VecFrameStack, so the law reads the observation the env returns) and turns the policy's
  actions into the env's (``shimmy_env.train.envs`` applies it when the config's
  ``shimmy_env.residual.controller`` is set);
* in evaluation, :class:`~shimmy_env.control.sb3.SB3Controller` composes its policy's action
  with the law after ``predict``; the model card records the law's canonical spec and the scale
  (``residual``, :class:`~shimmy_env.control.model_card.ResidualSpec`), and
  :func:`~shimmy_env.control.make_controller` / ``shimmy-env evaluate --controllers
  RUN/model.zip`` rebuild the law from it for the card's training env (:func:`law_config`).

The law keeps its own recurrent state where it has one (``clipped_kf``'s Kalman estimate), reset
at episode starts.

Plain Stable-Baselines3 (outside this package's loader): the saved ``model.zip`` is the
correction alone.  Put :class:`ResidualVecEnv` directly over the raw env, under the
normalisation and frame stacking, and step with the policy's action::

    from shimmy_env.control import ModelCard, make_controller
    from shimmy_env.control.residual import ResidualAction, ResidualVecEnv, law_config
    from shimmy_env.policies import sb3_vec_env

    card = ModelCard.read("RUN/model_card.json")
    law = make_controller(card.residual.controller, law_config(card.env_id, card.env_kwargs))
    venv = ResidualVecEnv(sb3_vec_env(card.env_id, card.env_kwargs), ResidualAction(law, card.residual.scale))
    # then VecNormalize (training=False, the card's statistics) and VecFrameStack as for any
    # policy; model.predict(obs) -> venv.step(action) applies law + scale * action.

``shimmy_env.policies.load_sb3`` and ``SB3Controller(path)`` without the law refuse a residual
card (they would run the correction alone).

Imports stable-baselines3 (the ``[train]`` extra); :mod:`shimmy_env.control.sb3` imports this
module only for a residual card.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from stable_baselines3.common.vec_env import VecEnvWrapper

from .base import Controller, ControllerConfig

__all__ = ["MAX_SCALE", "ResidualAction", "ResidualVecEnv", "check_scale", "law_config", "zero_action_output"]

#: Largest correction scale [-]: a correction of 2 spans the whole action box.
MAX_SCALE = 2.0


def check_scale(scale: Any, source: str = "residual") -> float:
    """``scale`` as a float in (0, :data:`MAX_SCALE`] [-]; ValueError naming ``source`` otherwise."""
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not math.isfinite(float(scale)) \
            or not 0.0 < float(scale) <= MAX_SCALE:
        raise ValueError(f"{source}: scale = {scale!r} must be a number in (0, {MAX_SCALE:g}]")
    return float(scale)


def law_config(env_id: str, env_kwargs: Mapping[str, Any]) -> ControllerConfig:
    """The :class:`ControllerConfig` of the env ``gymnasium.make(env_id, **env_kwargs)`` (its
    damper range, observation codec and mode, design parameters): what a residual policy's law
    is built for, in training and in evaluation alike."""
    from ..envs.core import NLGShimmyCore
    from ..envs.realistic import preset_kwargs

    return ControllerConfig.from_env(NLGShimmyCore(1, **{**preset_kwargs(env_id), **dict(env_kwargs)}))


class ResidualAction:
    """``clip(law(obs) + scale * clip(a_policy, -1, 1), -1, 1)`` (the module docstring).

    Parameters
    ----------
    law : Controller
        The base law (acts on the raw, single-frame observation).
    scale : float
        Bound of the correction [-], in (0, :data:`MAX_SCALE`] (action units: the correction
        moves C_Sh by at most ``scale / 2 (c_max - c_min)``).
    """

    def __init__(self, law: Controller, scale: float) -> None:
        if not isinstance(law, Controller):
            raise TypeError(f"residual law = {law!r} must be a law of the controller registry (a Controller)")
        self.law = law
        self.scale = check_scale(scale)

    def __call__(self, observation: ArrayLike, policy_action: ArrayLike, law_state: Any = None,
                 episode_start: NDArray[np.bool_] | None = None) -> tuple[NDArray[np.float32], Any]:
        """The env's actions and the law's new state.

        Parameters
        ----------
        observation : array_like, shape (n_obs,) or (N, n_obs)
            Raw env observation(s) (one frame).
        policy_action : array_like, shape (1,) or (N, 1)
            The policy's action(s), clipped to [-1, 1] here.
        law_state, episode_start
            The law's recurrent state (None to start) and where episodes begin.

        Returns
        -------
        action : ndarray of float32, shape of ``policy_action``'s batch: (1,) or (N, 1)
        law_state : Any
        """
        base, law_state = self.law.predict(observation, state=law_state, episode_start=episode_start,
                                           deterministic=True)
        base = np.asarray(base, dtype=np.float32)
        corr = np.asarray(policy_action, dtype=np.float64).reshape(base.shape)
        out = np.clip(base.astype(np.float64) + self.scale * np.clip(corr, -1.0, 1.0), -1.0, 1.0)
        return out.astype(np.float32), law_state

    @property
    def spec(self) -> str:
        """``"<law spec> + <scale> x policy"`` (for messages)."""
        return f"{self.law.spec} + {self.scale:g} x policy"

    def __repr__(self) -> str:
        return f"ResidualAction({self.law.spec!r}, scale={self.scale:g})"


class ResidualVecEnv(VecEnvWrapper):  # type: ignore[misc]
    """An SB3 ``VecEnvWrapper`` whose actions are a residual policy's corrections.

    ``step(actions)`` steps ``venv`` with ``residual(last observation, actions)``
    (:class:`ResidualAction`); observations, rewards, dones and infos pass unchanged.  Wrap the
    raw env (its observations are what the law reads), under VecNormalize / VecFrameStack.

    Parameters
    ----------
    venv : VecEnv
        A VecEnv of raw, single-frame observations and the 1-d damper action.
    residual : ResidualAction
        The law and the scale.
    """

    def __init__(self, venv: Any, residual: ResidualAction) -> None:
        super().__init__(venv)
        if not isinstance(residual, ResidualAction):
            raise TypeError(f"residual = {residual!r} must be a ResidualAction")
        shape = tuple(getattr(venv.action_space, "shape", ()) or ())
        if shape != (1,):
            raise ValueError(f"ResidualVecEnv needs a 1-d action (the damper command), got shape {shape}")
        self.residual = residual
        self._obs: NDArray[Any] | None = None
        self._law_state: Any = None
        self._start = np.ones(self.num_envs, dtype=bool)

    def reset(self) -> Any:
        obs = self.venv.reset()
        self._obs, self._law_state = np.asarray(obs), None
        self._start = np.ones(self.num_envs, dtype=bool)
        return obs

    def env_actions(self, actions: ArrayLike) -> NDArray[np.float32]:
        """The env's actions (N, 1) for the policy's ``actions`` at the last observation
        (advances the law's state: call once per step)."""
        if self._obs is None:
            raise RuntimeError("ResidualVecEnv: reset() before step()")
        a = np.asarray(actions).reshape(self.num_envs, 1)
        out, self._law_state = self.residual(self._obs, a, self._law_state, self._start)
        return out

    def step_async(self, actions: NDArray[Any]) -> None:
        self.venv.step_async(self.env_actions(actions))

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = np.asarray(obs)
        self._start = np.asarray(dones, dtype=bool).copy()
        return obs, rewards, dones, infos


def zero_action_output(model: Any) -> None:
    """Set the weights and bias of an SB3 model's action output layer to zero (in place), so
    that its deterministic action is 0 for every input: a residual policy then starts as its law.

    PPO / A2C / RecurrentPPO: ``policy.action_net`` (the Gaussian mean; the log-std is left
    alone).  SAC / TD3: the last linear layer of ``actor.mu`` (tanh(0) = 0), copied into
    ``actor_target`` where there is one.

    Raises
    ------
    TypeError
        A model with neither.
    """
    import torch

    with torch.no_grad():
        pol = getattr(model, "policy", None)
        if pol is not None and hasattr(pol, "action_net"):
            layers = [pol.action_net]
        elif hasattr(getattr(model, "actor", None), "mu"):
            mu = model.actor.mu
            layers = [m for m in (mu if isinstance(mu, torch.nn.Sequential) else [mu])
                      if isinstance(m, torch.nn.Linear)][-1:]
        else:
            raise TypeError(f"{type(model).__name__}: no action output layer (policy.action_net or actor.mu)")
        for lin in layers:
            lin.weight.zero_()
            lin.bias.zero_()
        if hasattr(model, "actor_target"):
            model.actor_target.load_state_dict(model.actor.state_dict())
