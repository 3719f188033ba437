"""A privileged teacher distilled into a sensor-history student by DAgger (Ross, Gordon and
Bagnell, AISTATS 2011): the config's ``shimmy_env.dagger`` block and the loop.

Why: ``mpc_oracle`` (:mod:`shimmy_env.control.mpc`) plans on the env's true state, free play
and speed, which no aircraft measures; a policy on the packaged sensor observation (with its
frame stack) cannot run it, but can learn to imitate it.  Behaviour cloning alone trains on the
teacher's states only, and the student's own small errors take it to states the teacher never
visited; DAgger labels the states the student itself visits with what the teacher would do
there, and fits the student to the aggregate.

A config such as::

    shimmy_env:
      dagger:
        teacher: "mpc_oracle"        # any controller spec of the registry (a law, mpc_oracle), not a model
        iterations: 5                # rollouts 0 .. 4
        steps_per_iteration: 8.0e+4  # env-steps of each rollout, summed over the envs
        beta0: 1.0                   # beta_i = beta0 * beta_decay ** i: the teacher's share in rollout i
        beta_decay: 0.5
        epochs: 20                   # the fit after each rollout, over all labels so far
        batch_size: 2048
        learning_rate: 1.0e-3
        finetune: false              # true: PPO for n_timesteps from the student afterwards

makes :func:`~shimmy_env.train.train`, before learning, run :func:`dagger` on the training envs:

* rollout i steps the training VecEnv (VecNormalize updating its statistics, as in training,
  so they come from the visited observations) for ``steps_per_iteration`` env-steps; at every
  step each env applies the teacher's action with probability ``beta_i`` (independently per
  env and step, a seeded stream), else the student's (the deterministic policy, ``clip(mean,
  -1, 1)``, on the stacked normalised observation it sees); rollout 0 with the default
  ``beta0 = 1`` is the teacher's alone.  The rollouts continue one another (no reset between
  them);
* every visited state is labelled with the teacher's action, which the teacher computes at
  every step whoever acts: a law from the raw sensor frame, ``mpc_oracle`` from the true state
  of the env core (it is attached to the adapter's core, :meth:`~shimmy_env.control.mpc.
  MPCOracle.attach_env`).  ``mpc_oracle`` replans every ``replan`` steps and otherwise applies
  its last plan, so a label between replans is the plan from up to ``replan - 1`` steps
  before, from the state then;
* after each rollout the student's Gaussian mean is fitted (mean squared error, Adam; the
  imitation warm start's :func:`~shimmy_env.train.pretrain.behaviour_clone`, with target scale
  1) to the labels of all rollouts so far, on their policy inputs rebuilt with the current
  normalisation statistics and SB3's frame stacking
  (:func:`~shimmy_env.train.pretrain.policy_inputs`), from the weights of the previous fit.

Threads: ``mpc_oracle``'s planning core (n_envs x samples rows) runs the physics' threaded driver,
numba's OpenMP pool, in the process whose torch then fits the student.  With OpenMP's default
wait policy the pool's threads spin after each parallel region and the fits ran 15x slower (17 s
against 1 s for 12,800 labels, 20 epochs); run with ``OMP_WAIT_POLICY=PASSIVE`` in the
environment (read when the runtime starts, so it cannot be set from here; :func:`dagger` says so
once when it is missing), or ``SHIMMY_ENV_NUM_THREADS=1`` (serial physics: fast fits, slower
labels).

The result is a plain SB3 PPO model with its VecNormalize statistics, saved as any training run
(``model.zip``, ``model_card.json``, ``vecnormalize.npz``, ``meta.json`` with the record of every
rollout under ``dagger``).  With ``finetune: false`` no PPO follows (``n_timesteps`` is not
used); with ``true``, PPO trains ``n_timesteps`` from the student, the actor frozen for the
first ``critic_env_steps``.  A line per rollout goes to stderr.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["DaggerSettings", "Rollout", "adapter_core", "betas", "check_dagger", "dagger", "rollout"]

#: Largest number of labels a run may aggregate (iterations x steps_per_iteration): a few
#: hundred MB of frames and policy inputs.
MAX_LABELS = 5_000_000


@dataclass(frozen=True)
class DaggerSettings:
    """The ``shimmy_env.dagger`` block of a config (see the module docstring).

    Attributes
    ----------
    teacher : str or None
        Controller spec of the teacher (``"mpc_oracle"``, a law such as ``"onoff"``; not a
        model); None: off.
    iterations : int
        Rollouts (each followed by a fit), in [1, 100].
    steps_per_iteration : int
        Env-steps of a rollout, summed over the envs (rounded down to whole vector steps),
        >= ``n_envs``.
    beta0 : float
        The teacher's share of the actions in rollout 0 [-], in [0, 1].
    beta_decay : float
        Factor of the share per rollout [-], in [0, 1]: ``beta_i = beta0 * beta_decay ** i``.
    epochs : int
        Passes over the aggregated labels per fit, >= 1.
    batch_size : int
        Minibatch of the fit [samples], >= 1.
    learning_rate : float
        Adam step size of the fit, > 0.
    finetune : bool
        PPO for ``n_timesteps`` after the distillation (False: none).
    critic_env_steps : int
        With ``finetune``: the first PPO env-steps with the actor frozen, >= 0, < ``n_timesteps``.
    """

    teacher: str | None = None
    iterations: int = 5
    steps_per_iteration: int = 80_000
    beta0: float = 1.0
    beta_decay: float = 0.5
    epochs: int = 20
    batch_size: int = 2048
    learning_rate: float = 1e-3
    finetune: bool = False
    critic_env_steps: int = 0

    def __post_init__(self) -> None:
        if not 1 <= self.iterations <= 100:
            raise ValueError(f"iterations = {self.iterations!r} must be an integer in [1, 100]")
        for name in ("beta0", "beta_decay"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and 0.0 <= v <= 1.0):
                raise ValueError(f"{name} = {getattr(self, name)!r} must be in [0, 1]")
        if not (math.isfinite(float(self.learning_rate)) and self.learning_rate > 0):
            raise ValueError(f"learning_rate = {self.learning_rate!r} must be > 0")
        for name in ("epochs", "batch_size", "steps_per_iteration"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} = {getattr(self, name)!r} must be >= 1")
        if self.iterations * self.steps_per_iteration > MAX_LABELS:
            raise ValueError(f"iterations x steps_per_iteration = {self.iterations * self.steps_per_iteration:,} "
                             f"labels must be <= {MAX_LABELS:,}")
        if self.critic_env_steps and not self.finetune:
            raise ValueError("critic_env_steps is for finetune: true (the PPO after the distillation)")


def check_dagger(settings: Any, n_envs: int, n_timesteps: int, source: str,
                 error: type[Exception] = ValueError) -> None:
    """Check the ``shimmy_env.dagger`` block of validated ``settings`` (a TrainSettings) against
    the rest of the config; raise ``error`` (one line, naming the key)."""
    dg = settings.dagger
    if dg.teacher is None:
        return
    key = f"{source}: shimmy_env.dagger"
    if settings.algo != "ppo":
        raise error(f"{key} is for algo ppo (the student is a PPO actor mean; got {settings.algo!r})")
    if settings.pretrain.controller is not None:
        raise error(f"{key} and shimmy_env.pretrain: the student is fitted by DAgger; remove pretrain")
    if settings.residual.controller is not None:
        raise error(f"{key} and shimmy_env.residual: use one or the other")
    if settings.vec_env != "batched":
        raise error(f"{key} needs vec_env: batched (the teacher reads the batched core's state)")
    if dg.steps_per_iteration < n_envs:
        raise error(f"{key}.steps_per_iteration = {dg.steps_per_iteration} must be >= n_envs = {n_envs}")
    if dg.finetune and dg.critic_env_steps >= n_timesteps:
        raise error(f"{key}.critic_env_steps = {dg.critic_env_steps} must be below n_timesteps = {n_timesteps} "
                    "(the actor would never train)")


def betas(settings: DaggerSettings) -> list[float]:
    """The teacher's share ``beta_i = beta0 * beta_decay ** i`` of every rollout i."""
    return [settings.beta0 * settings.beta_decay ** i for i in range(settings.iterations)]


def adapter_core(venv: Any) -> Any:
    """The :class:`~shimmy_env.envs.core.NLGShimmyCore` under a training VecEnv stack (the batched
    adapter's), or None (a DummyVecEnv)."""
    v = venv
    while v is not None:
        core = v.__dict__.get("core")
        if core is not None:
            return core
        v = getattr(v, "venv", None)
    return None


@dataclass(frozen=True)
class Rollout:
    """One DAgger rollout of ``T`` vector steps of ``n`` envs.

    Attributes
    ----------
    raw : ndarray, shape (T, n, frame_dim)
        Raw (unnormalised, single-frame) observations, float32.
    labels : ndarray, shape (T, n, 1)
        The teacher's actions at those states, float32.
    applied : ndarray, shape (T, n, 1)
        The actions the envs applied (the teacher's or the student's), float32.
    teacher_acted : ndarray, shape (T, n)
        Where the teacher's action was applied.
    done : ndarray, shape (T, n)
        Episode ends.
    stacked : ndarray
        The policy input after the last step (the next rollout continues from it).
    episode_returns : list of float
        Returns of the episodes that ended in the rollout.
    wall_time_s : float
        Time of the rollout [s].
    """

    raw: NDArray[np.float32]
    labels: NDArray[np.float32]
    applied: NDArray[np.float32]
    teacher_acted: NDArray[np.bool_]
    done: NDArray[np.bool_]
    stacked: NDArray[np.float32]
    episode_returns: list[float]
    wall_time_s: float


def rollout(venv: Any, teacher: Any, student: Any, beta: float, T: int, rng: np.random.Generator,
            stacked: NDArray[np.float32], start: NDArray[np.bool_]) -> Rollout:
    """``T`` vector steps of the mixture: each env applies the teacher's action with probability
    ``beta``, else ``student.predict(stacked, deterministic=True)``'s; the teacher's action is
    the label of every step.

    Parameters
    ----------
    venv : VecEnv
        The training env stack (VecNormalize / VecFrameStack over the adapter).
    teacher : PolicyLike
        Acts on the raw frame (laws) or on the attached core's state (``mpc_oracle``).
    student : SB3 model or None
        Its deterministic action on the policy input; None: the teacher acts (beta must be 1).
    beta : float
        The teacher's share, in [0, 1].
    T : int
        Vector steps.
    rng : numpy.random.Generator
        The mixture's stream (drawn only when ``0 < beta < 1``).
    stacked : ndarray
        The current policy input (from ``venv.reset()`` or the previous rollout).
    start : ndarray of bool
        Envs whose episode starts at the first step (the teacher's ``episode_start``).

    Returns
    -------
    Rollout
    """
    from stable_baselines3.common.vec_env import unwrap_vec_normalize

    from .pretrain import frames_of

    t0 = time.perf_counter()
    n = venv.num_envs
    vn = unwrap_vec_normalize(venv)
    n_stack = frames_of(venv)
    frame_dim = stacked.shape[-1] // n_stack
    raw = np.empty((T, n, frame_dim), dtype=np.float32)
    labels = np.empty((T, n, 1), dtype=np.float32)
    applied = np.empty((T, n, 1), dtype=np.float32)
    acted = np.ones((T, n), dtype=bool)
    done = np.zeros((T, n), dtype=bool)
    returns: list[float] = []
    state: Any = None
    if student is None and beta < 1.0:
        raise ValueError("a rollout without a student needs beta = 1")
    for t in range(T):
        frame = vn.get_original_obs() if vn is not None else stacked[:, -frame_dim:]
        raw[t] = frame
        a, state = teacher.predict(frame, state=state, episode_start=start, deterministic=True)
        labels[t] = np.asarray(a, dtype=np.float32).reshape(n, 1)
        applied[t] = labels[t]
        if beta < 1.0:
            if beta > 0.0:
                acted[t] = rng.random(n) < beta
            else:
                acted[t] = False
            if not acted[t].all():
                s, _ = student.predict(stacked, deterministic=True)
                applied[t] = np.where(acted[t][:, None], labels[t], np.asarray(s, dtype=np.float32).reshape(n, 1))
        stacked, _, done[t], infos = venv.step(applied[t])
        start = done[t]
        if start.any():
            returns.extend(float(infos[i]["episode"]["r"]) for i in np.flatnonzero(start) if "episode" in infos[i])
    return Rollout(raw=raw, labels=labels, applied=applied, teacher_acted=acted, done=done, stacked=stacked,
                   episode_returns=returns, wall_time_s=time.perf_counter() - t0)


def dagger(model: Any, venv: Any, settings: DaggerSettings, env_kwargs: dict[str, Any], seed: int,
           teacher: Any = None, log: Any = None) -> dict[str, Any]:
    """Distil the teacher into ``model``'s actor mean by DAgger (in place; see the module docstring).

    Parameters
    ----------
    model : stable_baselines3.PPO
        The student, built on ``venv``.
    venv : VecEnv
        The training env stack of the config (its VecNormalize statistics update during the
        rollouts).
    settings : DaggerSettings
    env_kwargs : dict
        ``NLGShimmy-v0`` keywords of the config (the teacher's damper range and codec).
    seed : int
        Seed of the mixture's stream and of the fits' minibatch order.
    teacher : PolicyLike, optional
        Default: ``settings.teacher`` built for the env (:func:`~shimmy_env.train.pretrain.demonstrator`).
    log : file, optional
        Where the line per rollout goes (default stderr).

    Returns
    -------
    dict
        The record for ``meta.json``: the teacher, ``demo_env_steps`` (labelled env-steps),
        the label and fit times [s], ``labels_per_s`` and per rollout its beta, the share of
        teacher actions, the student's agreement with the labels on the rollout's states
        before the fit (fraction within 0.1 and rms), the fit's mse, the mean episode return.
    """
    from stable_baselines3.common.vec_env import unwrap_vec_normalize

    from .pretrain import Demonstrations, behaviour_clone, demonstrator, frames_of, policy_inputs

    out = sys.stderr if log is None else log
    if teacher is None:
        teacher = demonstrator(str(settings.teacher), env_kwargs)
    n = venv.num_envs
    attach = getattr(teacher, "attach_env", None)
    if callable(attach):
        import os

        if os.environ.get("OMP_WAIT_POLICY", "").upper() != "PASSIVE":
            print("[dagger] note: OMP_WAIT_POLICY=PASSIVE is not set: the planner's threaded physics can slow "
                  "the student's fits many times (see shimmy_env/train/dagger.py)", file=out, flush=True)
        core = adapter_core(venv)
        if core is None:
            raise ValueError(f"the teacher {settings.teacher!r} reads the env core's state: use vec_env: batched")
        attach(core, np.arange(n))
    T = max(1, int(settings.steps_per_iteration) // n)
    rng = np.random.default_rng([int(seed), 0xDA66E4])
    stacked = venv.reset()
    start = np.ones(n, dtype=bool)
    raws: list[NDArray[np.float32]] = []
    labels: list[NDArray[np.float32]] = []
    dones: list[NDArray[np.bool_]] = []
    record: list[dict[str, Any]] = []
    label_s = fit_s = 0.0
    t_run = time.perf_counter()
    vn = unwrap_vec_normalize(venv)
    n_stack = frames_of(venv)
    for i, beta in enumerate(betas(settings)):
        ro = rollout(venv, teacher, model if beta < 1.0 else None, beta, T, rng, stacked, start)
        stacked, start = ro.stacked, ro.done[-1]
        label_s += ro.wall_time_s
        raws.append(ro.raw)
        labels.append(ro.labels)
        dones.append(ro.done)
        rec: dict[str, Any] = {"iteration": i, "beta": beta, "env_steps": T * n,
                               "teacher_share": float(ro.teacher_acted.mean()),
                               "mean_label": float(ro.labels.mean()), "rollout_wall_time_s": ro.wall_time_s,
                               "mean_episode_return": (float(np.mean(ro.episode_returns))
                                                       if ro.episode_returns else None)}
        if i > 0:  # the student that drove, on the states of this rollout (before its fit)
            x = policy_inputs(ro.raw, ro.done, vn, n_stack)
            s, _ = model.predict(x, deterministic=True)
            err = np.asarray(s, dtype=np.float32).reshape(-1) - ro.labels.reshape(-1)
            rec["student_agreement"] = float(np.mean(np.abs(err) < 0.1))
            rec["student_rms_error"] = float(np.sqrt(np.mean(err ** 2)))
        raw_all = np.concatenate(raws)
        demos = Demonstrations(obs=policy_inputs(raw_all, np.concatenate(dones), vn, n_stack),
                               actions=np.concatenate(labels).reshape(-1, 1), wall_time_s=0.0)
        fit = behaviour_clone(model, demos, epochs=settings.epochs, batch_size=settings.batch_size,
                              learning_rate=settings.learning_rate, seed=int(seed) + i)
        fit_s += fit["wall_time_s"]
        rec.update({"fit_samples": int(demos.actions.shape[0]), "fit_mse": fit["mse"],
                    "fit_agreement": fit["agreement"], "fit_wall_time_s": fit["wall_time_s"]})
        record.append(rec)
        drove = (f"; the student on these states: {100 * rec['student_agreement']:.1f} % within 0.1, rms "
                 f"{rec['student_rms_error']:.3f}") if i > 0 else ""
        ret = "" if rec["mean_episode_return"] is None else f", mean episode return {rec['mean_episode_return']:.1f}"
        print(f"[dagger] rollout {i + 1}/{settings.iterations}: beta {beta:.3g} "
              f"(teacher {100 * rec['teacher_share']:.1f} % of actions), {T * n:,} labels in "
              f"{ro.wall_time_s:.0f} s ({T * n / max(ro.wall_time_s, 1e-9):,.0f}/s)"
              f"{ret}{drove}; fit on {rec['fit_samples']:,} labels: mse {fit['mse']:.4f}, "
              f"{100 * fit['agreement']:.1f} % within 0.1 ({fit['wall_time_s']:.0f} s); "
              f"{time.perf_counter() - t_run:.0f} s so far", file=out, flush=True)
    total = sum(r["env_steps"] for r in record)
    return {"teacher": getattr(teacher, "spec", settings.teacher), "demo_env_steps": int(total),
            "iterations": record, "label_wall_time_s": label_s, "fit_wall_time_s": fit_s,
            "labels_per_s": total / label_s if label_s > 0 else None, "finetune": settings.finetune,
            "critic_env_steps": settings.critic_env_steps}
