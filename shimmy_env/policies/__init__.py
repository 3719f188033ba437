"""The shipped trained policies, and their route to plain Stable-Baselines3.

Each sub-folder (``ppo_default/``, ``ppo_realistic/``: :data:`shimmy_env.resources.POLICY_NAMES`)
holds a policy as the training writes it: ``model.zip``, ``model_card.json``,
``vecnormalize.npz`` and ``meta.json`` (see :mod:`shimmy_env.control.model_card`).
:func:`shimmy_env.control.make_controller` runs them as controllers of the evaluation;
:func:`load_sb3` hands one to SB3 code as an SB3 model and the wrapped vector env its
``predict`` expects::

    from shimmy_env.policies import load_sb3

    model, venv = load_sb3("ppo_default", n_envs=4, seed=0)
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    obs, reward, done, info = venv.step(action)

Nothing is unpickled on the way: the model is loaded as
:class:`~shimmy_env.control.sb3.SB3Controller` loads it, and the normalisation statistics
are the ``.npz`` read with ``allow_pickle=False`` (``VecNormalize.load`` would need a pickle).

Imports ``envs`` and ``control`` (the layer beside ``control``); requires the ``[train]``
extra (stable-baselines3, torch).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["load_sb3", "sb3_vec_env"]


def _same_box(a: Any, b: Any) -> bool:
    """Two spaces are the same Box (type, shape, dtype, bounds) or equal otherwise."""
    if type(a) is not type(b):
        return False
    if not hasattr(a, "low"):
        return bool(a == b)
    return (tuple(a.shape) == tuple(b.shape) and a.dtype == b.dtype and np.array_equal(a.low, b.low)
            and np.array_equal(a.high, b.high))


def _as_vec_env(env: Any) -> Any:
    """``env`` as an SB3 VecEnv: a VecEnv as is, a Gymnasium env in a one-env DummyVecEnv."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper, VecFrameStack, VecNormalize

    if isinstance(env, VecEnv):
        inner = env
        while isinstance(inner, VecEnvWrapper):
            if isinstance(inner, (VecNormalize, VecFrameStack)):
                raise ValueError(f"env is already wrapped in {type(inner).__name__}: pass the env without "
                                 "normalisation or frame stacking (load_sb3 adds the policy's own)")
            inner = inner.venv
        return env
    if isinstance(env, gym.vector.VectorEnv):
        raise TypeError(f"env is a Gymnasium vector env ({type(env).__name__}), which SB3 does not take: pass a "
                        "Gymnasium env, an SB3 VecEnv (shimmy_env.envs.sb3_vec.NLGShimmySB3VecEnv), or None")
    if isinstance(env, gym.Env):
        return DummyVecEnv([lambda: env])
    raise TypeError(f"env = {env!r} must be a Gymnasium env, an SB3 VecEnv or None")


def sb3_vec_env(env_id: str, env_kwargs: dict[str, Any] | None = None, n_envs: int = 1,
                seed: int | None = None) -> Any:
    """The native SB3 vector env (:class:`~shimmy_env.envs.sb3_vec.NLGShimmySB3VecEnv`) of a
    registered env id and its keyword arguments.

    Parameters
    ----------
    env_id : str
        One of :data:`shimmy_env.control.model_card.ENV_IDS` (``NLGShimmyRealistic-v0`` is
        ``NLGShimmy-v0`` over its preset, :func:`shimmy_env.envs.realistic.preset_kwargs`).
    env_kwargs : dict, optional
        Env constructor arguments (override the preset's).
    n_envs : int
        Number of envs.
    seed : int, optional
        Env i is seeded with ``seed + i`` on the first reset.

    Returns
    -------
    NLGShimmySB3VecEnv
        Time limit: the registered id's ``max_episode_steps`` [steps].
    """
    import gymnasium as gym

    from ..control.model_card import check_env_id
    from ..envs.realistic import preset_kwargs
    from ..envs.sb3_vec import NLGShimmySB3VecEnv

    check_env_id(env_id, "env_id")
    limit = gym.spec(env_id).max_episode_steps
    kwargs = {**preset_kwargs(env_id), **dict(env_kwargs or {})}
    return NLGShimmySB3VecEnv(num_envs=n_envs, max_episode_steps=1000 if limit is None else int(limit), seed=seed,
                              **kwargs)


def load_sb3(name_or_dir: str | Path, env: Any = None, *, n_envs: int = 1, seed: int | None = None,
             device: str = "cpu") -> tuple[Any, Any]:
    """A saved policy as a plain SB3 model and the vector env its ``predict`` expects.

    Parameters
    ----------
    name_or_dir : str or Path
        A packaged policy name (``"ppo_default"``, ``"ppo_realistic"``), a run folder holding
        ``model.zip`` and ``model_card.json``, or the zip itself.
    env : gymnasium.Env or stable_baselines3 VecEnv, optional
        The env to run the policy in (not normalised, not frame-stacked; a Gymnasium env is put
        in a one-env ``DummyVecEnv``).  Its observation and action spaces must be those of the
        policy's training env.  Default: ``n_envs`` envs of the card's ``env_id`` and
        ``env_kwargs`` (:func:`sb3_vec_env`).
    n_envs : int
        Number of envs when ``env`` is None.
    seed : int, optional
        Seed of the default env (env i gets ``seed + i``); ignored with ``env``.
    device : str
        Torch device of the model.

    Returns
    -------
    model : stable_baselines3 BaseAlgorithm
        The card's algorithm (``PPO``, ``SAC``, ``TD3``, sb3-contrib's ``RecurrentPPO`` for
        ``ppo_lstm``), loaded for prediction (training state is not restored).
    venv : VecEnv
        An SB3 ``VecNormalize`` (``training=False``, ``norm_reward=False``) over the env, with
        the card's statistics, ``clip_obs`` and ``epsilon``; under a ``VecFrameStack`` of the
        card's ``frame_stack`` when that is > 1 (training's order; the VecNormalize is then
        ``venv.venv``).  Rewards are the env's own.  A policy without normalisation gets a
        VecNormalize with ``norm_obs=False`` (observations pass unchanged).

    Raises
    ------
    FileNotFoundError
        No such policy.
    ValueError
        A bad card or model (see :class:`~shimmy_env.control.sb3.SB3Controller`), or an
        ``env`` whose spaces differ from the policy's (the message names both).
    TypeError
        ``env`` is neither a Gymnasium env nor an SB3 VecEnv.
    """
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    from ..control.sb3 import SB3Controller

    ctrl = SB3Controller(name_or_dir, device=device)
    if env is None:
        venv = sb3_vec_env(ctrl.env_id, ctrl.train_env_kwargs, n_envs=n_envs, seed=seed)
    else:
        venv = _as_vec_env(env)
        for what, got, want in (("observation", venv.observation_space, ctrl.frame_observation_space),
                                ("action", venv.action_space, ctrl.action_space)):
            if not _same_box(got, want):
                raise ValueError(f"env's {what} space {got} differs from that of the policy {ctrl.spec!r}'s "
                                 f"training env {ctrl.env_id} with env_kwargs {ctrl.train_env_kwargs} ({want}); "
                                 f"pass an env built with the model card's env_id and env_kwargs, or env=None")
    stats = ctrl.obs_normalizer
    norm = VecNormalize(venv, training=False, norm_obs=stats is not None and stats.norm_obs, norm_reward=False,
                        clip_obs=10.0 if stats is None else stats.clip_obs,
                        epsilon=1e-8 if stats is None else stats.epsilon,
                        gamma=float(getattr(ctrl.model, "gamma", 0.99)))
    if stats is not None:
        obs_rms: Any = norm.obs_rms  # a RunningMeanStd: the observations are a Box
        obs_rms.mean = stats.obs_mean.copy()
        obs_rms.var = stats.obs_var.copy()
        obs_rms.count = stats.obs_count
        norm.ret_rms.mean = stats.ret_mean.copy()
        norm.ret_rms.var = stats.ret_var.copy()
        norm.ret_rms.count = stats.ret_count
    out: Any = norm
    if ctrl.frame_stack > 1:
        out = VecFrameStack(norm, n_stack=ctrl.frame_stack)
    if tuple(out.observation_space.shape) != tuple(ctrl.model.observation_space.shape):
        raise ValueError(f"the wrapped env observes {out.observation_space.shape}, the model "
                         f"{ctrl.model.observation_space.shape}")
    return ctrl.model, out
