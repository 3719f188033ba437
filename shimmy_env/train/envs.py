"""The training and validation environments of a config, wrapped as rl-zoo3 does.

Training: the native batched adapter (:class:`~shimmy_env.envs.sb3_vec.NLGShimmySB3VecEnv`)
or a DummyVecEnv of ``NLGShimmy-v0``, under VecMonitor, then VecNormalize and VecFrameStack
when configured.  Validation: one env cycling through a fixed set of (speed, free play,
initial condition) points, with the same wrapper stack so that the normalisation statistics
can be synchronised.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym

from shimmy_env import ENV_ID

from . import config as cfgmod
from .config import TrainConfig
from .residual import wrap_env as _residual

__all__ = ["FixedPointsCycle", "build_eval_env", "build_train_env", "validation_points"]

#: Seed offset of the validation env (the training envs use seed, seed + 1, ...).
EVAL_SEED_OFFSET = 10_000
#: Free play [rad] of the paper's initial condition; the validation IC scales with theta_fp / this.
PAPER_FREE_PLAY_RAD = 5e-4


class FixedPointsCycle(gym.Wrapper):  # type: ignore[type-arg]
    """Reset through a fixed list of option dicts in turn (a deterministic validation set).

    Parameters
    ----------
    env : gymnasium.Env
        The env to wrap.
    points : sequence of dict
        Reset options (``speed_kmh``, ``free_play_rad``, ``initial_state``, ...), used in turn;
        options given to :meth:`reset` override them.
    """

    def __init__(self, env: gym.Env, points: Sequence[dict[str, Any]]) -> None:  # type: ignore[type-arg]
        super().__init__(env)
        self.points = list(points)
        self._i = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):  # type: ignore[override]
        opts = dict(self.points[self._i % len(self.points)])
        self._i += 1
        if options:
            opts.update(options)
        return self.env.reset(seed=seed, options=opts)


def _constrained(venv: Any, settings: Any, price: bool = True) -> Any:
    """``venv`` under the Lagrange multipliers of a constrained config
    (:func:`shimmy_env.train.lagrangian.wrap_env`; stable-baselines3 is imported only then)."""
    if settings.constrained is None:
        return venv
    from .lagrangian import wrap_env

    return wrap_env(venv, settings, price)


def validation_points(cfg: TrainConfig) -> list[dict[str, Any]]:
    """The fixed validation set: speeds x free plays x IC scales, as reset options.

    The initial state is the paper's (at theta_fp = 5e-4 rad) scaled with the free play
    (the model is homogeneous in theta_fp) times the IC scale.
    """
    from shimmy_env.physics import NLGParams, paper_initial_state

    ev = cfg.settings.eval
    base = paper_initial_state(NLGParams())
    pts = []
    for v in ev.speeds_kmh:
        for fp in ev.free_plays_rad:
            for s in ev.ic_scales:
                pts.append({"speed_kmh": float(v), "free_play_rad": float(fp),
                            "initial_state": (base * s * fp / PAPER_FREE_PLAY_RAD).tolist()})
    return pts


def _wrap_obs(venv: Any, cfg: TrainConfig, norm: dict[str, Any] | None, vecnormalize: Path | None = None,
              **norm_overrides: Any) -> Any:
    """VecNormalize (new, or loaded from ``vecnormalize``) then VecFrameStack, in rl-zoo3's order."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    if norm is not None:
        if vecnormalize is not None:
            venv = VecNormalize.load(str(vecnormalize), venv)
        else:
            venv = VecNormalize(venv, **{**norm, **norm_overrides})
    n = cfgmod.frame_stack(cfg)
    if n > 1:
        venv = VecFrameStack(venv, n_stack=n)
    return venv


def env_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """The config's ``env_kwargs`` (keywords of ``gym.make("NLGShimmy-v0", ...)``), a copy."""
    return dict(cfg.hyperparams.get("env_kwargs") or {})


def build_train_env(cfg: TrainConfig, seed: int, vecnormalize: Path | None = None) -> Any:
    """The training VecEnv of a config.

    Parameters
    ----------
    cfg : TrainConfig
        The config (``n_envs``, ``env_kwargs``, ``normalize``, ``frame_stack``, ``vec_env``).
    seed : int
        Env i is seeded with ``seed + i``.
    vecnormalize : Path, optional
        A saved VecNormalize (SB3's pickle, as the checkpoints hold) to continue from, when
        resuming; default: new statistics.

    Returns
    -------
    VecEnv
        The batched adapter or DummyVecEnv, under VecMonitor / VecNormalize / VecFrameStack
        (a residual config: the :class:`~shimmy_env.control.residual.ResidualVecEnv` directly
        over the adapter, so the law reads raw observations; a constrained config: the
        :class:`~shimmy_env.train.lagrangian.LagrangianVecEnv` over VecMonitor, the adapter
        then putting the step's costs into its infos).
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor

    kwargs = env_kwargs(cfg)
    n_envs = int(cfg.hyperparams["n_envs"])
    if cfg.settings.vec_env == "batched":
        from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv

        venv: Any = NLGShimmySB3VecEnv(num_envs=n_envs, max_episode_steps=cfg.settings.max_episode_steps, seed=seed,
                                       **kwargs)
        venv = VecMonitor(_residual(venv, cfg.settings, kwargs))
    else:
        venv = make_vec_env(ENV_ID, n_envs=n_envs, seed=seed,
                            env_kwargs={**kwargs, "max_episode_steps": cfg.settings.max_episode_steps})
        venv = _residual(venv, cfg.settings, kwargs)
    venv = _constrained(venv, cfg.settings)  # reward - lambda . costs; the monitor keeps the env's reward
    return _wrap_obs(venv, cfg, cfgmod.normalize_kwargs(cfg), vecnormalize)


def build_eval_env(cfg: TrainConfig, seed: int) -> tuple[Any, int]:
    """The validation VecEnv (one env cycling through :func:`validation_points`).

    Parameters
    ----------
    cfg : TrainConfig
        The config.
    seed : int
        The training seed; the validation env uses ``seed + 10000``.

    Returns
    -------
    venv : VecEnv
        DummyVecEnv, normalised (statistics frozen, reward raw) and stacked as training is (a
        constrained config: with a :class:`~shimmy_env.train.lagrangian.LagrangianVecEnv` whose
        multipliers stay 0, so the reward is the env's own and the wrapper stacks match).
    n_points : int
        Number of validation episodes (one pass over the set).
    """
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    kwargs = env_kwargs(cfg)
    points = validation_points(cfg)
    batched = cfg.settings.vec_env == "batched"

    def make() -> gym.Env:  # type: ignore[type-arg]
        env = FixedPointsCycle(gym.make(ENV_ID, max_episode_steps=cfg.settings.max_episode_steps, **kwargs), points)
        return env if batched else Monitor(env)

    venv: Any = DummyVecEnv([make])
    venv.seed(seed + EVAL_SEED_OFFSET)
    venv = _residual(venv, cfg.settings, kwargs)
    if batched:
        # same wrapper stack as the training env, so VecNormalize statistics can be synced
        venv = VecMonitor(venv)
    venv = _constrained(venv, cfg.settings, price=False)  # the same depth; its multipliers stay 0
    venv = _wrap_obs(venv, cfg, cfgmod.normalize_kwargs(cfg), training=False, norm_reward=False)
    return venv, len(points)
