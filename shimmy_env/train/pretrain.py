"""Imitation warm start of a PPO policy: behaviour cloning of a classical controller, then a
value-function warm-up with the actor frozen, then ordinary PPO.

Why: on the realistic track PPO started from passive C_max settles on policies that score worse
under their own training reward than the tuned ``onoff`` law on the gyro rate (the
repository's studies/realistic_rounds/README.md, "A third round"), i.e. it stops at a local
optimum, not at the reward's.  Starting the actor
from a law that already suppresses everywhere cheaply, and fitting the critic to that actor
before the actor moves (otherwise the first updates follow the advantages of an untrained
value function and undo the imitation), lets PPO improve from there.  This is the recipe of
demonstration-augmented policy gradient (Rajeswaran et al., RSS 2018: behaviour cloning, then
policy-gradient fine-tuning) with the critic warm-up of "jump-start" / offline-to-online RL.

Three steps, configured by :class:`~shimmy_env.train.config.PretrainSettings`:

1. :func:`collect_demonstrations`: the controller drives the training envs for ``env_steps``
   env-steps (VecNormalize's statistics update as in training); the raw frames and its actions
   are recorded and the policy inputs rebuilt afterwards with the final statistics and SB3's
   own frame stacking, so they are exactly what the policy will see.
2. :func:`behaviour_clone`: the Gaussian mean (unclipped; see the function for why) is
   regressed on the controller's actions, times ``target_scale`` (mean squared error, Adam).
3. :func:`freeze_actor`: during the first ``critic_env_steps`` of PPO the actor's parameters
   (and log-std) get no gradient; only the value function learns.

The demonstration steps are env interactions outside ``n_timesteps``; the run's
``meta.json`` records them (``pretrain``).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Demonstrations", "actor_mean", "actor_parameters", "behaviour_clone", "check_pretrain",
           "collect_demonstrations", "demonstrator", "frames_of", "freeze_actor", "policy_inputs",
           "pretrain"]


def check_pretrain(settings: Any, n_timesteps: int, source: str, error: type[Exception] = ValueError) -> None:
    """Check the ``shimmy_env.pretrain`` block of validated ``settings`` (a TrainSettings)
    against the rest of the config; raise ``error`` naming the key (the config's ConfigError)."""
    pre = settings.pretrain
    if pre.controller is None:
        return
    if settings.algo != "ppo":
        raise error(f"{source}: shimmy_env.pretrain is for algo ppo (got {settings.algo!r})")
    if pre.critic_env_steps >= n_timesteps:
        raise error(f"{source}: shimmy_env.pretrain.critic_env_steps = {pre.critic_env_steps} must be "
                    f"below n_timesteps = {n_timesteps} (the actor would never train)")
    if pre.learning_rate <= 0:
        raise error(f"{source}: shimmy_env.pretrain.learning_rate must be > 0")
    if not 1.0 <= pre.target_scale <= 3.0:
        raise error(f"{source}: shimmy_env.pretrain.target_scale = {pre.target_scale!r} must be in [1, 3]")


@dataclass(frozen=True)
class Demonstrations:
    """Policy inputs and the demonstrator's actions.

    Attributes
    ----------
    obs : ndarray, shape (n, n_obs)
        Normalised, frame-stacked observations (the policy's input), float32.
    actions : ndarray, shape (n, 1)
        The demonstrator's actions in [-1, 1], float32.
    wall_time_s : float
        Collection time [s].
    """

    obs: NDArray[np.float32]
    actions: NDArray[np.float32]
    wall_time_s: float


def _vecnormalize(venv: Any) -> Any:
    from stable_baselines3.common.vec_env import unwrap_vec_normalize

    return unwrap_vec_normalize(venv)


def frames_of(venv: Any) -> int:
    """How many observations the policy input of the training env stack ``venv`` stacks (1
    without a ``VecFrameStack`` on top)."""
    from stable_baselines3.common.vec_env import VecFrameStack

    return int(venv.stacked_obs.n_stack) if isinstance(venv, VecFrameStack) else 1


def collect_demonstrations(venv: Any, controller: Any, env_steps: int) -> Demonstrations:
    """Run ``controller`` in the training VecEnv and record what the policy would observe.

    Parameters
    ----------
    venv : VecEnv
        The training env stack (:func:`~shimmy_env.train.envs.build_train_env`): VecNormalize
        and/or VecFrameStack over the adapter.
    controller : PolicyLike
        Acts on the raw (unnormalised, single-frame) env observation, e.g. a law of
        :mod:`shimmy_env.control`.
    env_steps : int
        Demonstration env-steps, summed over the envs (rounded down to whole vector steps, at
        least one).

    Returns
    -------
    Demonstrations
    """
    t0 = time.perf_counter()
    n = venv.num_envs
    vn = _vecnormalize(venv)
    n_stack = frames_of(venv)
    stacked = venv.reset()
    frame_dim = stacked.shape[-1] // n_stack
    T = max(1, int(env_steps) // n)
    raw = np.empty((T, n, frame_dim), dtype=np.float32)
    act = np.empty((T, n, 1), dtype=np.float32)
    done = np.zeros((T, n), dtype=bool)
    start = np.ones(n, dtype=bool)
    state: Any = None
    for t in range(T):
        frame = vn.get_original_obs() if vn is not None else stacked[:, -frame_dim:]
        raw[t] = frame
        a, state = controller.predict(frame, state=state, episode_start=start, deterministic=True)
        act[t] = np.asarray(a, dtype=np.float32).reshape(n, 1)
        stacked, _, done[t], _ = venv.step(act[t])
        start = done[t]
    return Demonstrations(obs=policy_inputs(raw, done, vn, n_stack), actions=act.reshape(T * n, 1),
                          wall_time_s=time.perf_counter() - t0)


def policy_inputs(raw: NDArray[np.float32], done: NDArray[np.bool_], vn: Any, n_stack: int) -> NDArray[np.float32]:
    """The policy inputs of recorded raw frames, as the training env stack would give them.

    Parameters
    ----------
    raw : ndarray, shape (T, n, frame_dim)
        Raw (unnormalised, single-frame) observations of ``n`` envs over ``T`` consecutive
        vector steps, the first one just after a reset of every env.
    done : ndarray, shape (T, n)
        Whether step t ended env i's episode (so frame t + 1 is the first of the next one).
    vn : VecNormalize or None
        The normaliser whose current statistics are applied (None, or ``norm_obs`` off: none).
    n_stack : int
        Frames stacked (SB3's ``VecFrameStack``: zeroed after an episode's end), >= 1.

    Returns
    -------
    ndarray, shape (T * n, frame_dim * n_stack)
        Normalised, frame-stacked inputs, float32, in the order (t, i).
    """
    from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

    T, n, frame_dim = raw.shape
    norm = raw if vn is None or not vn.norm_obs else vn.normalize_obs(raw.reshape(T * n, frame_dim)).reshape(raw.shape)
    obs = np.empty((T, n, frame_dim * n_stack), dtype=np.float32)
    if n_stack > 1:
        from gymnasium import spaces

        frame_space = spaces.Box(-np.inf, np.inf, (frame_dim,), np.float32)
        stacker = StackedObservations(n, n_stack, frame_space)
        obs[0] = stacker.reset(norm[0])
        with warnings.catch_warnings():  # no terminal observations are needed here
            warnings.filterwarnings("ignore", message="VecFrameStack wrapping a VecEnv without terminal")
            for t in range(1, T):  # as VecFrameStack: zeroed where the previous step ended an episode
                obs[t], _ = stacker.update(norm[t], done[t - 1], [{} for _ in range(n)])
    else:
        obs[:] = norm
    return obs.reshape(T * n, -1)


def actor_parameters(model: Any, log_std: bool = True) -> list[Any]:
    """The parameters of a PPO policy's action mean (shared feature extractor excluded) and,
    with ``log_std``, its log-std."""
    pol = model.policy
    params = list(pol.mlp_extractor.policy_net.parameters()) + list(pol.action_net.parameters())
    if pol.share_features_extractor is False:
        params += list(pol.pi_features_extractor.parameters())
    std = getattr(pol, "log_std", None) if log_std else None
    return params + ([std] if std is not None else [])


def actor_mean(model: Any, obs: Any) -> Any:
    """A PPO policy's Gaussian mean action (before the clip to the box) for the policy inputs
    ``obs`` (a tensor, shape (n, n_obs)), with gradient."""
    pol = model.policy
    feat = pol.extract_features(obs, pol.pi_features_extractor)
    return pol.action_net(pol.mlp_extractor.forward_actor(feat))


def behaviour_clone(model: Any, demos: Demonstrations, *, epochs: int, batch_size: int, learning_rate: float,
                    seed: int, target_scale: float = 1.0) -> dict[str, float]:
    """Fit the actor mean of a PPO ``model`` to the demonstrated actions (in place).

    The loss is the mean squared error between the Gaussian mean and the action, on the mean
    itself and not on ``clip(mean, -1, 1)`` (what the env applies): with the clipped mean a
    bang-bang law's +-1 would be fitted by means anywhere beyond the box, where PPO's
    exploration noise no longer changes the applied action and the policy gradient vanishes.
    The log-std and the critic are left alone.  With ``target_scale`` s > 1 the mean is fitted
    to s times the action, so that, clipped, it switches as sharply as a bang-bang law.

    Parameters
    ----------
    model : stable_baselines3.PPO
    demos : Demonstrations
    epochs, batch_size : int
        Passes over the data and minibatch size.
    learning_rate : float
        Adam step size.
    seed : int
        Seed of the minibatch order.
    target_scale : float
        Factor on the actions before the fit (>= 1; 1: the actions themselves).

    Returns
    -------
    dict
        ``mse`` (final, over all samples), ``agreement`` (fraction with |clip(mean) - a| < 0.1,
        i.e. C_Sh within 5 % of the range), ``mean_action`` of the demonstrations and
        ``wall_time_s``.
    """
    import torch

    t0 = time.perf_counter()
    X = torch.as_tensor(demos.obs)
    Y = torch.as_tensor(demos.actions)
    Y_fit = Y * float(target_scale) if target_scale != 1.0 else Y
    opt = torch.optim.Adam(actor_parameters(model, log_std=False), lr=learning_rate)
    g = torch.Generator().manual_seed(int(seed))
    n = X.shape[0]
    model.policy.set_training_mode(True)
    for _ in range(int(epochs)):
        perm = torch.randperm(n, generator=g)
        for i in range(0, n, int(batch_size)):
            idx = perm[i:i + int(batch_size)]
            loss = ((actor_mean(model, X[idx]) - Y_fit[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    model.policy.set_training_mode(False)
    with torch.no_grad():
        err = torch.clamp(actor_mean(model, X), -1.0, 1.0) - Y
    return {"mse": float((err ** 2).mean()), "agreement": float((err.abs() < 0.1).float().mean()),
            "mean_action": float(Y.mean()), "wall_time_s": time.perf_counter() - t0}


def freeze_actor(critic_env_steps: int) -> Any:
    """A callback: no gradient to the actor (mean and log-std) while ``model.num_timesteps <
    critic_env_steps``.

    Checked at the start of every rollout, so each PPO update of the warm-up fits only the
    value function to the returns of the imitated actor.  (Adam skips parameters without a
    gradient; its moments for the actor start when the actor is released.)  The callback's
    ``frozen`` attribute says which phase the last rollout was in.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class FreezeActor(BaseCallback):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__()
            self.critic_env_steps = int(critic_env_steps)
            self.frozen: bool | None = None

        def _on_rollout_start(self) -> None:
            frozen = self.model.num_timesteps < self.critic_env_steps
            if frozen != self.frozen:
                for p in actor_parameters(self.model):
                    p.requires_grad_(not frozen)
                self.frozen = frozen

        def _on_step(self) -> bool:
            return True

    return FreezeActor()


def demonstrator(spec: str, env_kwargs: dict[str, Any]) -> Any:
    """The law of ``spec`` for the env of ``env_kwargs`` (its damper range, codec and mode)."""
    from shimmy_env.control import make_controller
    from shimmy_env.envs.core import NLGShimmyCore

    return make_controller(spec, NLGShimmyCore(1, **env_kwargs))


def pretrain(model: Any, venv: Any, settings: Any, env_kwargs: dict[str, Any], seed: int,
             controller: Any = None) -> dict[str, Any]:
    """Steps 1 and 2 for a config's :class:`~shimmy_env.train.config.PretrainSettings`.

    ``controller`` (default: :func:`demonstrator` of ``settings.controller``) acts on the raw
    frames of ``venv``.  Returns the record for ``meta.json``: the controller spec,
    demonstration env-steps, the cloning statistics and the times [s].
    """
    law = demonstrator(settings.controller, env_kwargs) if controller is None else controller
    demos = collect_demonstrations(venv, law, settings.env_steps)
    stats = behaviour_clone(model, demos, epochs=settings.epochs, batch_size=settings.batch_size,
                            learning_rate=settings.learning_rate, seed=seed,
                            target_scale=settings.target_scale)
    return {"controller": settings.controller, "demo_env_steps": int(demos.actions.shape[0]),
            "demo_wall_time_s": demos.wall_time_s, "critic_env_steps": int(settings.critic_env_steps),
            "target_scale": float(settings.target_scale),
            **{f"bc_{k}": v for k, v in stats.items()}}
