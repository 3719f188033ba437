"""Train a stable-baselines3 agent on ``NLGShimmy-v0`` from a YAML config.

Usage::

    python -m agents.train --config configs/ppo.yaml [--n-timesteps N] [--seed S] [--run-dir DIR]
    python -m agents.train --resume runs/NLGShimmy-v0__ppo__0__20261213-140000

The run directory ``runs/{env}__{algo}__{seed}__{time}/`` receives ``model.zip``,
``vecnormalize.pkl`` (when normalising), ``config.yaml`` (resolved), ``meta.json`` (git
SHA, package versions, timings, env-steps/s), ``checkpoints/``, ``eval/`` (EvalCallback
on a fixed validation set), ``tb/`` (TensorBoard) and ``learning_curve.png``.  An
interrupted run resumes from its last checkpoint with ``--resume``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from . import config as cfgmod
from .config import ENV_ID, ConfigError, TrainConfig

__all__ = ["main", "build_train_env", "build_eval_env", "validation_points", "latest_checkpoint"]


# ----------------------------------------------------------------------------- envs
class FixedPointsCycle(gym.Wrapper):  # type: ignore[type-arg]
    """Reset through a fixed list of option dicts in turn (a deterministic validation set)."""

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


def validation_points(cfg: TrainConfig) -> list[dict[str, Any]]:
    """The fixed validation set: speeds x free plays x IC scales, as reset options."""
    from shimmy_env.physics import NLGParams, paper_initial_state

    ev = cfg.settings.eval
    base = paper_initial_state(NLGParams())
    pts = []
    for v in ev.speeds_kmh:
        for fp in ev.free_plays_rad:
            for s in ev.ic_scales:
                # the paper IC scaled with the free play (homogeneity) times s
                pts.append({"speed_kmh": float(v), "free_play_rad": float(fp),
                            "initial_state": (base * s * fp / 5e-4).tolist()})
    return pts


def frame_stack(cfg: TrainConfig) -> int:
    """rl-zoo3's ``frame_stack`` (1: no stacking)."""
    return int(cfg.hyperparams.get("frame_stack", 1) or 1)


def _wrap_obs(venv: Any, cfg: TrainConfig, norm: dict[str, Any] | None, vecnormalize: Path | None = None,
              **norm_overrides: Any) -> Any:
    """VecNormalize (new, or loaded from ``vecnormalize``) then VecFrameStack, in rl-zoo3's order."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    if norm is not None:
        if vecnormalize is not None:
            venv = VecNormalize.load(str(vecnormalize), venv)
        else:
            venv = VecNormalize(venv, **{**norm, **norm_overrides})
    n = frame_stack(cfg)
    if n > 1:
        venv = VecFrameStack(venv, n_stack=n)
    return venv


def build_train_env(cfg: TrainConfig, seed: int, vecnormalize: Path | None = None):  # type: ignore[no-untyped-def]
    """Training VecEnv: the native batched adapter or DummyVecEnv, plus VecNormalize (loaded from
    ``vecnormalize`` when resuming) and VecFrameStack if configured."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor

    env_kwargs = dict(cfg.hyperparams.get("env_kwargs") or {})
    n_envs = int(cfg.hyperparams["n_envs"])
    if cfg.settings.vec_env == "batched":
        from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv

        venv: Any = NLGShimmySB3VecEnv(num_envs=n_envs, max_episode_steps=cfg.settings.max_episode_steps, seed=seed,
                                  **env_kwargs)
        venv = VecMonitor(venv)
    else:
        import shimmy_env  # noqa: F401  (registers the env)

        venv = make_vec_env(ENV_ID, n_envs=n_envs, seed=seed,
                            env_kwargs={**env_kwargs, "max_episode_steps": cfg.settings.max_episode_steps})
    return _wrap_obs(venv, cfg, cfgmod.normalize_kwargs(cfg), vecnormalize)


def build_eval_env(cfg: TrainConfig, seed: int):  # type: ignore[no-untyped-def]
    """Single-env DummyVecEnv cycling through :func:`validation_points` (normalised if training is)."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    import shimmy_env  # noqa: F401

    env_kwargs = dict(cfg.hyperparams.get("env_kwargs") or {})
    points = validation_points(cfg)

    batched = cfg.settings.vec_env == "batched"

    def make() -> gym.Env:  # type: ignore[type-arg]
        env = FixedPointsCycle(gym.make(ENV_ID, max_episode_steps=cfg.settings.max_episode_steps, **env_kwargs),
                               points)
        return env if batched else Monitor(env)

    venv: Any = DummyVecEnv([make])
    venv.seed(seed + 10_000)
    if batched:
        # same wrapper stack as the training env, so VecNormalize statistics can be synced
        venv = VecMonitor(venv)
    venv = _wrap_obs(venv, cfg, cfgmod.normalize_kwargs(cfg), training=False, norm_reward=False)
    return venv, len(points)


# ----------------------------------------------------------------------------- run dir
def _git_sha() -> str:
    try:
        root = Path(__file__).resolve().parent.parent
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                             timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True,
                               timeout=10).stdout.strip()
        return (sha or "unknown") + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for pkg in ("shimmy-damper-env", "numpy", "scipy", "numba", "gymnasium", "stable-baselines3", "torch",
                "PyYAML"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def latest_checkpoint(run_dir: Path) -> tuple[Path, int] | None:
    """The newest ``checkpoints/ckpt_<N>_steps.zip`` of a run and its step count."""
    best = None
    for p in (run_dir / "checkpoints").glob("ckpt_*_steps.zip"):
        m = re.fullmatch(r"ckpt_(\d+)_steps\.zip", p.name)
        if m and (best is None or int(m.group(1)) > best[1]):
            best = (p, int(m.group(1)))
    return best


def _plot_learning_curve(run_dir: Path) -> Path | None:
    path = run_dir / "eval" / "evaluations.npz"
    if not path.exists():
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = np.load(path)
    t, res = data["timesteps"], data["results"]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    mean, std = res.mean(axis=1), res.std(axis=1)
    ax.plot(t, mean, "o-", label="validation set, deterministic")
    ax.fill_between(t, mean - std, mean + std, alpha=0.2, label="±1 std over validation episodes")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(f"Learning curve: {run_dir.name}")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    out = run_dir / "learning_curve.png"
    fig.savefig(out)
    plt.close(fig)
    return out


# ----------------------------------------------------------------------------- training
def _init_action(model: Any, a0: float) -> None:
    """Make the initial policy's mean action ~``a0`` (output bias; last-layer weights x 0.01)."""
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


def main(
    config: str | Path | TrainConfig | dict[str, Any] | None = None,
    *,
    run_dir: str | Path | None = None,
    resume: str | Path | None = None,
    n_timesteps: int | None = None,
    seed: int | None = None,
    progress_bar: bool | None = None,
) -> Path:
    """Train (or resume) an agent; return the run directory.

    Parameters
    ----------
    config : path, TrainConfig or dict
        The YAML config (see :mod:`agents.config`); not needed with ``resume``.
    run_dir : path, optional
        Where to write; default ``runs/{env}__{algo}__{seed}__{time}``.
    resume : path, optional
        A run directory to continue from its last checkpoint.
    n_timesteps, seed, progress_bar : optional
        Overrides of the config.
    """
    import torch
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CallbackList,
        CheckpointCallback,
        EvalCallback,
    )
    from stable_baselines3.common.vec_env import unwrap_vec_normalize

    torch.set_num_threads(1)
    start_steps = 0
    ckpt: tuple[Path, int] | None = None
    if resume is not None:
        rdir = Path(resume)
        if not (rdir / "config.yaml").is_file():
            raise ConfigError(f"--resume {str(rdir)!r}: no config.yaml in that run directory")
        cfg = cfgmod.load(rdir / "config.yaml")
        ckpt = latest_checkpoint(rdir)
        run_path = rdir
    else:
        if config is None:
            raise ConfigError("a config is required (or --resume RUN_DIR)")
        if isinstance(config, TrainConfig):
            cfg = config
        elif isinstance(config, dict):
            cfg = cfgmod.validate(config)
        else:
            cfg = cfgmod.load(config)
    hp = dict(cfg.hyperparams)
    settings = cfg.settings
    if n_timesteps is not None:
        hp["n_timesteps"] = int(n_timesteps)
    if seed is not None:
        settings = type(settings)(**{**settings.__dict__, "seed": int(seed)})
    if progress_bar is not None:
        settings = type(settings)(**{**settings.__dict__, "progress_bar": bool(progress_bar)})
    cfg = TrainConfig(hyperparams=hp, settings=settings, source=cfg.source)
    algo = settings.algo
    if resume is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        run_path = Path(run_dir) if run_dir is not None else Path(settings.runs_dir) / (
            f"{ENV_ID}__{algo}__{settings.seed}__{stamp}")
        run_path.mkdir(parents=True, exist_ok=True)
        with (run_path / "config.yaml").open("w") as f:
            yaml.safe_dump(cfg.to_dict(), f, sort_keys=False)

    AlgoCls: Any = cfgmod._algo_class(algo)
    vn_path = None
    if ckpt is not None:
        vn_path = ckpt[0].with_name(f"ckpt_vecnormalize_{ckpt[1]}_steps.pkl")
        vn_path = vn_path if vn_path.exists() else None
    venv = build_train_env(cfg, settings.seed, vn_path)
    eval_env, n_eval = build_eval_env(cfg, settings.seed)
    kwargs = cfgmod.algo_kwargs(cfg)
    policy = kwargs.pop("policy", "MlpPolicy")
    noise = cfgmod.action_noise(cfg, int(np.prod(venv.action_space.shape)))
    if noise is not None:
        kwargs["action_noise"] = noise
    if ckpt is not None:
        path, start_steps = ckpt
        model = AlgoCls.load(str(path), env=venv, device="cpu")
        rb = path.with_name(f"ckpt_replay_buffer_{start_steps}_steps.pkl")
        if rb.exists() and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(str(rb))
        print(f"resuming {run_path} from {path.name} ({start_steps} steps)", file=sys.stderr)
    else:
        model = AlgoCls(policy, venv, seed=settings.seed, device="cpu", verbose=0,
                        tensorboard_log=str(run_path / "tb"), **kwargs)

        if settings.init_action is not None:
            _init_action(model, settings.init_action)

    n_envs = int(hp["n_envs"])
    off_policy = algo in ("sac", "td3")

    class WallTime(BaseCallback):
        """Stop training once ``max_wall_time_s`` has passed (the model is then saved as usual)."""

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

    total = int(hp["n_timesteps"])
    remaining = max(0, total - start_steps)
    show_bar = settings.progress_bar and sys.stderr.isatty()
    extra = [] if show_bar or not settings.progress_bar else [ProgressLines(remaining)]
    callbacks = CallbackList([
        CheckpointCallback(save_freq=max(1, settings.checkpoint_freq // n_envs),
                           save_path=str(run_path / "checkpoints"), name_prefix="ckpt",
                           save_vecnormalize=True, save_replay_buffer=off_policy),
        EvalCallback(eval_env, n_eval_episodes=n_eval, eval_freq=max(1, settings.eval.freq // n_envs),
                     log_path=str(run_path / "eval"), best_model_save_path=str(run_path / "best"),
                     deterministic=True, verbose=0),
        WallTime(settings.max_wall_time_s),
        *extra,
    ])
    t0 = time.perf_counter()
    steps0 = model.num_timesteps
    status = "completed"
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=callbacks, progress_bar=show_bar,
                        reset_num_timesteps=ckpt is None, tb_log_name="run")
    except KeyboardInterrupt:
        status = "interrupted"
        print("interrupted: saving the model so far (resume with --resume)", file=sys.stderr)
    wall = time.perf_counter() - t0
    steps = model.num_timesteps - steps0
    model.save(str(run_path / "model.zip"))
    vnorm = unwrap_vec_normalize(venv)
    if vnorm is not None:
        vnorm.save(str(run_path / "vecnormalize.pkl"))
    meta_path = run_path / "meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {"sessions": []}
    meta.update({
        "env_id": ENV_ID, "algo": algo, "seed": settings.seed, "git_sha": _git_sha(), "versions": _versions(),
        "n_timesteps_target": total, "num_timesteps": int(model.num_timesteps), "status": status,
        "vec_env": settings.vec_env, "n_envs": n_envs,
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"), "torch_threads": torch.get_num_threads(),
    })
    meta["sessions"].append({"started_from_steps": int(steps0), "env_steps": int(steps), "wall_time_s": wall,
                             "env_steps_per_s": steps / wall if wall > 0 else None,
                             "ended": time.strftime("%Y-%m-%dT%H:%M:%S")})
    meta["wall_time_s_total"] = sum(s["wall_time_s"] for s in meta["sessions"])
    meta_path.write_text(json.dumps(meta, indent=2))
    _plot_learning_curve(run_path)
    venv.close()
    eval_env.close()
    return run_path


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m agents.train", description=__doc__.splitlines()[0])
    ap.add_argument("--config", help="YAML config (rl-zoo3 layout + shimmy_env section)")
    ap.add_argument("--resume", help="run directory to resume from its last checkpoint")
    ap.add_argument("--run-dir", help="output directory (default runs/{env}__{algo}__{seed}__{time})")
    ap.add_argument("--n-timesteps", type=int, help="override n_timesteps")
    ap.add_argument("--seed", type=int, help="override the seed")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap.parse_args(argv)


def cli(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    args = _parse(argv)
    if not args.config and not args.resume:
        print("error: give --config FILE or --resume RUN_DIR", file=sys.stderr)
        return 2
    try:
        run = main(args.config, run_dir=args.run_dir, resume=args.resume, n_timesteps=args.n_timesteps,
                   seed=args.seed, progress_bar=False if args.no_progress else None)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(run)
    return 0


if __name__ == "__main__":
    sys.exit(cli())
