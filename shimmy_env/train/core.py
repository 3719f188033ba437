"""Train (or resume) a stable-baselines3 agent on ``NLGShimmy-v0`` from a config.

:func:`train` resolves the config, builds the envs (:mod:`shimmy_env.train.envs`) and the SB3
model, runs it with checkpoint / validation / wall-time callbacks and writes the run
directory (:mod:`shimmy_env.train.artifacts`): ``runs/{env}__{algo}__{seed}__{time}/`` by
default.  An interrupted run continues from its last checkpoint with ``resume=RUN_DIR``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from shimmy_env import ENV_ID
from shimmy_env.control.model_card import MODEL_CARD_FILE

from . import artifacts
from . import config as cfgmod
from . import resume as resmod
from .config import ConfigError, TrainConfig
from .constrained import meta_record as constrained_meta
from .envs import build_eval_env, build_train_env, env_kwargs

__all__ = ["EXIT_SIGTERM", "ON_POLICY", "Terminated", "TrainResult", "step_record", "train"]


@dataclass(frozen=True)
class TrainResult:
    """What a :func:`train` call produced.

    Attributes
    ----------
    run_dir : Path
        The run directory.
    status : str
        ``completed`` or ``interrupted`` (Ctrl-C: the model so far is saved; resume it).
    num_timesteps : int
        The model's env-steps after this call (all sessions).
    env_steps : int
        Env-steps of this call.
    wall_time_s : float
        Wall time of this call's learning [s].
    config : TrainConfig
        The resolved config (overrides applied), as written to ``config.yaml``.
    """

    run_dir: Path
    status: str
    num_timesteps: int
    env_steps: int
    wall_time_s: float
    config: TrainConfig

    @property
    def model_path(self) -> Path:
        """``model.zip`` of the run."""
        return self.run_dir / "model.zip"

    @property
    def model_card_path(self) -> Path:
        """``model_card.json`` beside the model."""
        return self.run_dir / MODEL_CARD_FILE


def _init_action(model: Any, a0: float) -> None:
    """Make the initial policy's mean action ~``a0`` in [-1, 1] (the output bias; last-layer
    weights x 0.01)."""
    import torch

    a0 = float(np.clip(a0, -1.0, 1.0))
    with torch.no_grad():
        if hasattr(model.policy, "action_net"):  # PPO / A2C: Gaussian mean, clipped to the box
            layers = [model.policy.action_net]
            bias = a0
        else:  # SAC / TD3: tanh-squashed output
            bias = float(np.arctanh(np.clip(a0, -0.95, 0.95)))
            mu = model.actor.mu
            layers = [m for m in (mu if isinstance(mu, torch.nn.Sequential) else [mu])
                      if isinstance(m, torch.nn.Linear)][-1:]
        for lin in layers:
            lin.weight.mul_(0.01)
            lin.bias.fill_(bias)
        if hasattr(model, "actor_target"):
            model.actor_target.load_state_dict(model.actor.state_dict())


def _callbacks(cfg: TrainConfig, run_path: Path, eval_env: Any, n_eval: int, start_steps: int,
               remaining: int, show_bar: bool) -> Any:
    """Checkpoints, the validation EvalCallback (with the domain metrics and an end-of-run
    point, :class:`~shimmy_env.train.callbacks.DomainEvalCallback`), the wall-time limit and
    (without a progress bar on a terminal) plain progress lines; for an on-policy algorithm
    in an :class:`~shimmy_env.train.callbacks.UpdateBoundary` list. A resumed run (``start_steps``
    > 0) keeps the checkpoints' and evaluations' points of an uninterrupted run."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback

    from .callbacks import DomainEvalCallback, UpdateBoundary

    settings = cfg.settings
    n_envs = int(cfg.hyperparams["n_envs"])

    class WallTime(BaseCallback):
        """Stop training once ``max_wall_time_s`` [s] has passed (the model is then saved as usual)."""

        def __init__(self, limit_s: float) -> None:
            super().__init__()
            self.limit_s = limit_s
            self.t0 = time.perf_counter()

        def _on_step(self) -> bool:
            return not (self.limit_s > 0 and time.perf_counter() - self.t0 > self.limit_s)

    class ProgressLines(BaseCallback):
        """Plain progress lines on stderr when there is no terminal for SB3's progress bar
        (a logged ``make demo``, CI): about every 10 % of the run."""

        def __init__(self, total: int) -> None:
            super().__init__()
            self.total = total
            self.every = max(1, total // 10)
            self.next = 0
            self.t0 = time.perf_counter()

        def _on_step(self) -> bool:
            done = self.model.num_timesteps - start_steps
            if done >= self.next:
                el = time.perf_counter() - self.t0
                rate = done / el if el > 0 else 0.0
                print(f"[train] {self.model.num_timesteps:,} / {start_steps + self.total:,} env-steps, "
                      f"{el:.0f} s, {rate:,.0f} env-steps/s", file=sys.stderr, flush=True)
                self.next += self.every
            return True

    extra: list[BaseCallback] = [] if show_bar or not settings.progress_bar else [ProgressLines(remaining)]
    if settings.pretrain.controller is not None:  # the critic warm-up (also after a resume inside it)
        from .pretrain import freeze_actor

        extra.append(freeze_actor(settings.pretrain.critic_env_steps))
    if settings.residual.controller is not None and settings.residual.critic_env_steps > 0:
        from .pretrain import freeze_actor

        extra.append(freeze_actor(settings.residual.critic_env_steps))  # the critic learns the law's returns
    if settings.dagger.teacher is not None and settings.dagger.critic_env_steps > 0:
        from .pretrain import freeze_actor

        extra.append(freeze_actor(settings.dagger.critic_env_steps))  # the critic learns the student's returns
    if settings.constrained is not None:  # the Lagrange multipliers' updates (train/constrained.py)
        from .lagrangian import LagrangeCallback

        extra.append(LagrangeCallback(settings.constrained, settings.max_episode_steps, run_path))
    if settings.bound_actions:
        from .callbacks import ActionBoundsCallback

        extra.append(ActionBoundsCallback(settings.seed))
    ckpt_every = resmod.checkpoint_interval(settings.checkpoint_freq, int(cfg.hyperparams["n_timesteps"]))
    ckpt_cb = [] if ckpt_every is None else [
        CheckpointCallback(save_freq=max(1, ckpt_every // n_envs),
                           save_path=str(run_path / "checkpoints"), name_prefix="ckpt",
                           save_vecnormalize=True, save_replay_buffer=settings.algo in ("sac", "td3"))]
    eval_cb = [] if settings.eval.freq is None else [
        DomainEvalCallback(eval_env, n_eval_episodes=n_eval, eval_freq=max(1, settings.eval.freq // n_envs),
                     log_path=str(run_path / "eval"), best_model_save_path=str(run_path / "best"),
                     deterministic=True, verbose=0)]
    for cb in eval_cb:  # a resumed run keeps its earlier validation points and best model
        resmod.restore_eval_history(cb, run_path, start_steps)
    periodic: list[BaseCallback] = [*ckpt_cb, *eval_cb]
    for pcb in periodic:  # SB3 counts their period in calls: a resumed run keeps the run's phase
        pcb.n_calls = start_steps // n_envs
    listed = [*ckpt_cb, *eval_cb, WallTime(settings.max_wall_time_s), *extra]
    # on-policy: an interrupt is saved at the last finished update (UpdateBoundary.rewind)
    return UpdateBoundary(listed) if settings.algo in ON_POLICY else CallbackList(listed)


#: Algorithms that collect whole rollouts of ``n_envs * n_steps`` env steps before each update.
ON_POLICY = ("ppo", "ppo_lstm", "a2c")


def step_record(algo: str, cfg: TrainConfig, budget: int, rl_steps: int, demo_steps: int) -> str:
    """The one line ``train`` prints (stderr) on the env steps a run took: RL steps actually
    run against the budget (and why they exceed it), and the demonstration steps apart."""
    n_envs = int(cfg.hyperparams["n_envs"])
    why = ""
    if rl_steps > budget:
        if algo in ON_POLICY:
            n_steps = int(cfg.hyperparams.get("n_steps", 2048))
            why = (f": {algo} runs whole rollouts of n_envs x n_steps = {n_envs} x {n_steps:,} = "
                   f"{n_envs * n_steps:,} env-steps")
        else:
            why = f": {algo} steps all {n_envs} envs at once"
    rl = f"{rl_steps:,} RL env-steps (n_timesteps {budget:,}{why})"
    demo = f" + {demo_steps:,} demonstration env-steps (imitation warm start)" if demo_steps else ""
    return f"[train] ran {rl}{demo}; recorded in {MODEL_CARD_FILE} and meta.json"


#: Exit status after a SIGTERM (128 + 15, as the shell reports a process the signal ended).
EXIT_SIGTERM = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM during :func:`train` (before the run directory is being saved): handled as Ctrl-C
    is (the model at its last finished update, its normalisation and the session are saved; before
    the model exists, the session), after which :func:`train` exits with status 143."""


class _SigtermAsInterrupt:
    """SIGTERM handling of one :func:`train` call (main thread, default handler only: a host
    that installed its own, such as a Ray worker, keeps it).

    Inside :meth:`raising` a SIGTERM raises :class:`Terminated`; after it, until :meth:`finish`,
    a SIGTERM is only remembered (:attr:`received`), so that saving is not cut short;
    :meth:`restore` puts the previous handler back, and :func:`train` then exits with
    :data:`EXIT_SIGTERM` if one came.
    """

    def __init__(self) -> None:
        import signal
        import threading

        self.received = False
        self._raise = False
        self._old: Any = None
        self.active = (threading.current_thread() is threading.main_thread()
                       and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)
        if self.active:
            self._old = signal.signal(signal.SIGTERM, self._handler)

    def _handler(self, signum: int, frame: Any) -> None:
        self.received = True
        if self._raise:
            self._raise = False
            raise Terminated()

    @contextlib.contextmanager
    def raising(self) -> Iterator[None]:
        """SIGTERM raises :class:`Terminated` inside the block."""
        self._raise = True
        try:
            yield
        finally:
            self._raise = False

    def restore(self) -> None:
        """Put the previous SIGTERM handler back (once)."""
        import signal

        if self.active:
            signal.signal(signal.SIGTERM, self._old)
            self.active = False


def _resolve(config: str | Path | TrainConfig | dict[str, Any] | None) -> TrainConfig:
    if config is None:
        raise ConfigError("a config is required (or resume=RUN_DIR)")
    if isinstance(config, TrainConfig):
        return config
    if isinstance(config, dict):
        return cfgmod.validate(config)
    return cfgmod.load(config)


def train(
    config: str | Path | TrainConfig | dict[str, Any] | None = None,
    *,
    n_timesteps: int | None = None,
    seed: int | None = None,
    run_dir: str | Path | None = None,
    resume: str | Path | None = None,
    progress_bar: bool | None = None,
) -> TrainResult:
    """Train (or resume) an agent and write its run directory.

    Ctrl-C (SIGINT) and SIGTERM, from the moment the call starts, stop the run at its last
    finished update (on-policy: the rollout in progress is discarded and collected again on
    resume, :class:`~shimmy_env.train.callbacks.UpdateBoundary`) and save it: ``model.zip``,
    the normalisation, the model card and the session in ``meta.json``. Before the model
    exists (config, envs, imitation warm start) there is nothing to save: the session is
    recorded as interrupted. SIGINT returns a result of status ``interrupted``; SIGTERM then
    raises ``SystemExit(143)``.

    Parameters
    ----------
    config : str, Path, TrainConfig or dict
        A packaged config name (``"ppo"``, ``"sac"``, ``"td3"``), a YAML path, a validated
        config or a raw mapping in file layout (see :mod:`shimmy_env.train.config`); not
        needed with ``resume``.
    n_timesteps : int, optional
        Override of the training budget [env-steps, summed over the vectorised envs].
    seed : int, optional
        Override of the seed.
    run_dir : str or Path, optional
        Where to write; default ``{runs_dir}/{env}__{algo}__{seed}__{YYYYmmdd-HHMMSS}``.
    resume : str or Path, optional
        A run directory to continue from its last checkpoint (its ``config.yaml`` is used;
        ``n_timesteps`` then is the new total).
    progress_bar : bool, optional
        Override of ``shimmy_env.progress_bar``.

    Returns
    -------
    TrainResult

    Raises
    ------
    ConfigError
        An invalid or missing config.
    SystemExit
        Status 143 after a SIGTERM (once the run directory is saved).
    """
    term = _SigtermAsInterrupt()
    try:
        return _train(term, config, n_timesteps=n_timesteps, seed=seed, run_dir=run_dir, resume=resume,
                      progress_bar=progress_bar)
    finally:
        term.restore()


def _budget(cfg: TrainConfig) -> int:
    """The run's PPO budget [env-steps]: ``n_timesteps``, or 0 for DAgger without fine-tuning
    (the student is the distilled teacher; no PPO runs)."""
    if cfg.settings.dagger.teacher is not None and not cfg.settings.dagger.finetune:
        return 0
    return int(cfg.hyperparams["n_timesteps"])


def _before_training(e: KeyboardInterrupt, stage: str, run_path: Path | None, cfg: TrainConfig | None,
                     prior_meta: dict[str, Any], resumed: bool, start_steps: int, wall: float) -> TrainResult:
    """An interrupt before the model exists: nothing to save; one line, and the session in
    ``meta.json`` when the run directory exists. SIGINT returns status ``interrupted`` (or
    re-raises before the run directory exists); SIGTERM raises ``SystemExit(143)``."""
    sigterm = isinstance(e, Terminated)
    what = "terminated (SIGTERM)" if sigterm else "interrupted"
    if run_path is None or cfg is None or not (run_path / "meta.json").is_file():
        if not sigterm:
            raise e  # the caller's one line ("interrupted", status 130)
        print(f"{what} while {stage}, before training started: nothing to save", file=sys.stderr, flush=True)
        raise SystemExit(EXIT_SIGTERM)
    prior = prior_meta.get("status")
    artifacts.update_meta(run_path, {"status": prior if resumed and prior == "completed" else "interrupted"}, {
        "started_from_steps": int(start_steps), "env_steps": 0, "wall_time_s": wall, "env_steps_per_s": None,
        "ended": time.strftime("%Y-%m-%dT%H:%M:%S"), "stopped_by": "SIGTERM" if sigterm else "SIGINT",
        "stopped_while": stage})
    if resumed:
        print(f"{what} while {stage}, before training resumed: nothing new to save, {run_path} is as it was "
              "(resume with --resume)", file=sys.stderr, flush=True)
    else:
        print(f"{what} while {stage}, before training started: no model yet, nothing to save; the session is "
              f"recorded in {run_path / 'meta.json'} (start again with --config)", file=sys.stderr, flush=True)
    if sigterm:
        raise SystemExit(EXIT_SIGTERM)
    return TrainResult(run_dir=run_path, status="interrupted", num_timesteps=int(start_steps), env_steps=0,
                       wall_time_s=wall, config=cfg)


def _train(term: _SigtermAsInterrupt, config: str | Path | TrainConfig | dict[str, Any] | None, *,
           n_timesteps: int | None, seed: int | None, run_dir: str | Path | None, resume: str | Path | None,
           progress_bar: bool | None) -> TrainResult:
    """:func:`train` with its SIGTERM handling ``term`` installed."""
    from .callbacks import UpdateBoundary

    t_call = time.perf_counter()
    stage = "reading the config"
    run_path: Path | None = None
    cfg: TrainConfig | None = None
    model: Any = None  # set once the model is whole (loaded, or built and warm-started)
    callbacks: Any = None
    learning = False
    ckpt: tuple[Path, int] | None = None
    prior_meta: dict[str, Any] = {}
    start_steps = 0
    pretrain_record: dict[str, Any] = {}
    status = "completed"
    stopped_by: str | None = None
    discarded = 0
    t0 = time.perf_counter()
    steps0 = 0
    try:
        with term.raising():  # a SIGTERM from here on raises Terminated, as Ctrl-C raises KeyboardInterrupt
            import torch

            torch.set_num_threads(1)
            if resume is not None:
                if not (Path(resume) / "config.yaml").is_file():
                    raise ConfigError(f"--resume {str(resume)!r}: no config.yaml in that run directory")
                prior_meta = resmod.read_meta(Path(resume))
                cfg = cfgmod.load(Path(resume) / "config.yaml")
                cfg = dataclasses.replace(cfg, name=prior_meta.get("config_name"))
            else:
                cfg = _resolve(config)
            cfg = cfgmod.with_overrides(cfg, n_timesteps=n_timesteps, seed=seed, progress_bar=progress_bar)
            settings, algo = cfg.settings, cfg.settings.algo
            n_envs = int(cfg.hyperparams["n_envs"])
            point: resmod.ResumePoint | None = None
            if resume is not None:
                run_path = Path(resume)
                on_policy = algo in ON_POLICY
                point = resmod.resume_point(
                    run_path, prior_meta, artifacts.checkpoints(run_path), artifacts.checkpoint_vecnormalize,
                    artifacts.checkpoint_replay_buffer, int(cfg.hyperparams["n_timesteps"]),
                    normalizes=cfgmod.normalize_kwargs(cfg) is not None,
                    rollout=n_envs * int(cfg.hyperparams.get("n_steps", 2048)) if on_policy else None,
                    replay=None if on_policy else n_envs)
                for torn, why in point.skipped:
                    print(f"resume: passing over the torn checkpoint {torn.name} ({why})", file=sys.stderr)
                ckpt = (point.path, point.steps)
            else:
                stamp = time.strftime("%Y%m%d-%H%M%S")
                new_path = Path(run_dir) if run_dir is not None else Path(settings.runs_dir) / (
                    f"{ENV_ID}__{algo}__{settings.seed}__{stamp}")
                try:
                    new_path.mkdir(parents=True, exist_ok=True)
                    with (new_path / "config.yaml").open("w") as f:
                        yaml.safe_dump(cfg.to_dict(), f, sort_keys=False)
                    resmod.mark_started(new_path, {"env_id": ENV_ID, "algo": algo, "seed": settings.seed,
                                                   "config_name": cfg.name})
                except OSError as e:
                    raise ConfigError(f"--run-dir {str(new_path)!r}: cannot write there "
                                      f"({e.strerror or type(e).__name__})") from None
                run_path = new_path

            from shimmy_env.warmup import ensure_compiled

            stage = "compiling the kernels"
            ensure_compiled()  # a cold numba cache: say so and compile before the progress output starts
            stage = "building the envs"
            AlgoCls: Any = cfgmod._algo_class(algo)
            venv = build_train_env(cfg, settings.seed, point.vecnormalize_pkl if point is not None else None)
            if point is not None and point.from_final_model:
                resmod.load_npz_normalization(venv, run_path)
            eval_env, n_eval = build_eval_env(cfg, settings.seed)
            if ckpt is not None:
                stage = "loading the model"
                path, start_steps = ckpt
                m = AlgoCls.load(str(path), env=venv, device="cpu")
                rb = point.replay_buffer if point is not None else None
                if rb is not None and hasattr(m, "load_replay_buffer"):
                    m.load_replay_buffer(str(rb))
                m.num_timesteps = start_steps  # the last finished update (resmod.resume_point)
                m._last_obs = None  # the envs are new: learn() resets them and starts a whole rollout
                saved = point.saved_steps if point is not None else None
                at = "" if saved is None else f": its last finished update; the file counts {saved}"
                print(f"resuming {run_path} from {path.name} ({start_steps} steps{at})", file=sys.stderr)
            else:
                stage = "building the model"
                kwargs = cfgmod.algo_kwargs(cfg)
                policy = str(cfg.hyperparams.get("policy", "MlpPolicy"))  # a zoo key: not among the algo kwargs
                noise = cfgmod.action_noise(cfg, int(np.prod(venv.action_space.shape)))
                if noise is not None:
                    kwargs["action_noise"] = noise
                m = AlgoCls(policy, venv, seed=settings.seed, device="cpu", verbose=0,
                            tensorboard_log=str(run_path / "tb"), **kwargs)
                if settings.init_action is not None:
                    _init_action(m, settings.init_action)
                if settings.residual.controller is not None:  # step 0 is the law: the correction's output is zero
                    from shimmy_env.control.residual import zero_action_output

                    zero_action_output(m)
                    pretrain_record["residual"] = {"controller": settings.residual.controller,
                                                   "scale": settings.residual.scale,
                                                   "critic_env_steps": settings.residual.critic_env_steps}
                    print(f"[train] residual policy: {settings.residual.controller} + {settings.residual.scale:g} "
                          "x policy (output layer zeroed)", file=sys.stderr, flush=True)
                if settings.pretrain.controller is not None:
                    from .pretrain import pretrain

                    if settings.pretrain.critic_env_steps >= int(cfg.hyperparams["n_timesteps"]):
                        # the config check refuses this; an --n-timesteps override (a quick run) gets here
                        print(f"[train] warning: n_timesteps = {int(cfg.hyperparams['n_timesteps']):,} is within "
                              f"the critic warm-up (pretrain.critic_env_steps = "
                              f"{settings.pretrain.critic_env_steps:,}): the actor stays the cloned law",
                              file=sys.stderr, flush=True)

                    print(f"[train] imitation warm start: {settings.pretrain.controller}, "
                          f"{settings.pretrain.env_steps:,} demonstration env-steps", file=sys.stderr, flush=True)
                    stage = "running the imitation warm start"
                    pretrain_record["pretrain"] = pretrain(m, venv, settings.pretrain, env_kwargs(cfg),
                                                           settings.seed)
                if settings.dagger.teacher is not None:  # the student is the teacher's, distilled (train/dagger.py)
                    from .dagger import dagger

                    stage = "distilling the DAgger teacher"
                    pretrain_record["dagger"] = dagger(m, venv, settings.dagger, env_kwargs(cfg), settings.seed)
            model = m  # whole from here: an interrupt saves it
            stage = "training"
            t0 = time.perf_counter()
            steps0 = int(model.num_timesteps)
            total = _budget(cfg)
            remaining = max(0, total - start_steps)
            show_bar = settings.progress_bar and sys.stderr.isatty()
            callbacks = _callbacks(cfg, run_path, eval_env, n_eval, start_steps, remaining, show_bar)
            if remaining > 0:
                learning = True
                model.learn(total_timesteps=remaining, callback=callbacks, progress_bar=show_bar,
                            reset_num_timesteps=ckpt is None, tb_log_name="run")
    except KeyboardInterrupt as e:
        if model is None:
            return _before_training(e, stage, run_path, cfg, prior_meta, resume is not None, start_steps,
                                    time.perf_counter() - t_call)
        assert run_path is not None and cfg is not None
        status = "interrupted"
        stopped_by = "SIGTERM" if isinstance(e, Terminated) else "SIGINT"
        what = "terminated (SIGTERM)" if stopped_by == "SIGTERM" else "interrupted"
        at_steps = int(model.num_timesteps)
        if isinstance(callbacks, UpdateBoundary):
            discarded = callbacks.rewind()
        where = (f"saving the model at {int(model.num_timesteps):,}, its last finished update (the rollout in "
                 f"progress is collected again on resume), to {run_path}") if discarded else \
            f"saving the model so far to {run_path}"
        how = "--resume" if algo in ON_POLICY else "--resume: from the last checkpoint, which holds the replay buffer"
        print(f"{what} at {at_steps:,} env-steps: {where} (resume with {how})", file=sys.stderr, flush=True)
    except Exception:
        if learning and run_path is not None:
            term.restore()
            model.save(str(run_path / "model_at_failure.zip"))  # keep the work; not resumed from
        raise
    assert run_path is not None and cfg is not None
    settings, algo = cfg.settings, cfg.settings.algo
    total = _budget(cfg)
    try:  # a SIGTERM now waits until the run directory is complete
        from stable_baselines3.common.vec_env import unwrap_vec_normalize

        wall = time.perf_counter() - t0
        steps = model.num_timesteps - steps0
        model.save(str(run_path / "model.zip"))
        sha = artifacts.git_sha()
        # the normalisation statistics go into vecnormalize.npz (no pickle beside the model; a
        # resumed run continues from the checkpoint's own ckpt_vecnormalize_<N>_steps.pkl)
        rl_steps = int(model.num_timesteps)
        demo_steps = artifacts.demo_env_steps({**prior_meta, **pretrain_record})
        artifacts.write_model_card(run_path, cfg, unwrap_vec_normalize(venv), sha=sha, env_steps=rl_steps,
                                   demo_env_steps=demo_steps)
        if status == "completed":
            print(step_record(algo, cfg, total, rl_steps, demo_steps), file=sys.stderr, flush=True)
        import torch

        artifacts.update_meta(run_path, {
            "env_id": ENV_ID, "algo": algo, "seed": settings.seed, "config_name": cfg.name, "git_sha": sha,
            "versions": artifacts.versions(), "n_timesteps_target": total, "num_timesteps": rl_steps,
            "demo_env_steps": demo_steps,
            "status": status, "vec_env": settings.vec_env, "n_envs": int(cfg.hyperparams["n_envs"]),
            "omp_num_threads": os.environ.get("OMP_NUM_THREADS"), "torch_threads": torch.get_num_threads(),
            **pretrain_record, **constrained_meta(model),
        }, {"started_from_steps": int(steps0), "env_steps": int(steps), "wall_time_s": wall,
            "env_steps_per_s": steps / wall if wall > 0 else None, "ended": time.strftime("%Y-%m-%dT%H:%M:%S"),
            **({"stopped_by": stopped_by} if stopped_by is not None else {}),
            **({"discarded_env_steps": int(discarded)} if discarded else {})})
        artifacts.plot_learning_curve(run_path)
        venv.close()
        eval_env.close()
    finally:
        term.restore()
    if term.received:
        if stopped_by != "SIGTERM":  # it came while saving: the run's files are complete
            print(f"terminated (SIGTERM) after saving {run_path} (resume with --resume)", file=sys.stderr)
        raise SystemExit(EXIT_SIGTERM)
    return TrainResult(run_dir=run_path, status=status, num_timesteps=int(model.num_timesteps), env_steps=int(steps),
                       wall_time_s=wall, config=cfg)
