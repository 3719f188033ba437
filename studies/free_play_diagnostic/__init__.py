"""Does the unobserved free play limit PPO?  Train a config with and without the episode's free
play as an extra observation channel and compare the training returns.

    python -m studies.free_play_diagnostic shimmy_env/configs/ppo_realistic.yaml --seed 0

The channel, ``log10(theta_fp / 1 mrad)``, is appended to every observation of the batched
training adapter (:class:`FreePlayChannel`, below VecNormalize and VecFrameStack, so it is
normalised and stacked like the sensor channels); actor and critic both see it.  No sensor
measures the free play, so a policy trained with it is not a policy for an aircraft: this is a
diagnostic.  Everything else is the config's run (env stack, PPO, ``init_action``, a
``pretrain`` warm start whose law acts on the observation without the channel).

Printed per run: the mean training episode return (the stochastic policy's, VecMonitor) over
each tenth of training, and for reference the return per episode the config's reward gives
the laws named by ``--laws`` (deterministic, :func:`studies.training_reward.score` times the
episode length).  If the run with the free play does not end near or above the laws, the
free play is not what keeps PPO from them.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

#: Reference of the free-play channel [rad]: the channel is log10(theta_fp / this).
FREE_PLAY_REF_RAD = 1e-3


def _free_play_channel_class() -> Any:
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class FreePlayChannel(VecEnvWrapper):  # type: ignore[misc]
        """Append ``log10(theta_fp / FREE_PLAY_REF_RAD)`` to the observations of the batched
        adapter ``venv`` (under VecMonitor; ``core`` holds the episodes' free plays).  The
        terminal observation of an ended episode gets that episode's free play."""

        def __init__(self, venv: Any, core: Any) -> None:
            self.core = core
            box = venv.observation_space
            super().__init__(venv, observation_space=spaces.Box(np.append(box.low, -np.inf).astype(np.float32),
                                                                np.append(box.high, np.inf).astype(np.float32),
                                                                dtype=np.float32))
            self._fp_before: NDArray[np.float64] | None = None

        @staticmethod
        def channel(fp: Any) -> NDArray[np.float32]:
            return np.log10(np.asarray(fp, dtype=np.float64) / FREE_PLAY_REF_RAD).astype(np.float32)

        def reset(self) -> NDArray[np.float32]:
            obs = self.venv.reset()
            return np.concatenate([obs, self.channel(self.core.free_plays())[:, None]], axis=1)

        def step_async(self, actions: NDArray[np.float32]) -> None:
            self._fp_before = np.array(self.core.free_plays(), copy=True)  # before any autoreset
            self.venv.step_async(actions)

        def step_wait(self) -> Any:
            obs, rewards, dones, infos = self.venv.step_wait()
            obs = np.concatenate([obs, self.channel(self.core.free_plays())[:, None]], axis=1)
            before = self._fp_before if self._fp_before is not None else self.core.free_plays()
            for i in np.flatnonzero(dones).tolist():
                term = infos[i].get("terminal_observation")
                if term is not None:
                    infos[i]["terminal_observation"] = np.append(term, self.channel(before[i])).astype(np.float32)
            return obs, rewards, dones, infos

    return FreePlayChannel


class _WithoutChannel:
    """A law acting on the observation without the appended channel."""

    def __init__(self, law: Any) -> None:
        self.law = law

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        return self.law.predict(np.asarray(obs)[:, :-1], state=state, episode_start=episode_start,
                                deterministic=deterministic)


def run(config: str, seed: int, free_play: bool, n_timesteps: int | None = None) -> list[tuple[int, float]]:
    """Train once; the mean training episode return per tenth of training, as (env-steps, return)."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecMonitor

    from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv
    from shimmy_env.train import config as cfgmod
    from shimmy_env.train import envs, pretrain
    from shimmy_env.train.core import _init_action

    torch.set_num_threads(1)
    cfg = cfgmod.with_overrides(cfgmod.load(config), seed=seed, n_timesteps=n_timesteps)
    hp, st = cfg.hyperparams, cfg.settings
    kw = envs.env_kwargs(cfg)
    base = NLGShimmySB3VecEnv(num_envs=int(hp["n_envs"]), max_episode_steps=st.max_episode_steps, seed=seed, **kw)
    venv: Any = VecMonitor(base)
    if free_play:
        venv = _free_play_channel_class()(venv, base.core)
    venv = envs._wrap_obs(venv, cfg, cfgmod.normalize_kwargs(cfg))
    algo: Any = cfgmod._algo_class(st.algo)
    model = algo(str(hp.get("policy", "MlpPolicy")), venv, seed=seed, device="cpu", verbose=0,
                 **cfgmod.algo_kwargs(cfg))
    model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-<date> folder in the temp dir
    if st.init_action is not None:
        _init_action(model, st.init_action)
    callbacks: list[Any] = []
    if st.pretrain.controller is not None:
        law = pretrain.demonstrator(st.pretrain.controller, kw)
        pretrain.pretrain(model, venv, st.pretrain, kw, seed, controller=_WithoutChannel(law) if free_play else law)
        callbacks.append(pretrain.freeze_actor(st.pretrain.critic_env_steps))
    total = int(hp["n_timesteps"])
    returns: list[tuple[int, float]] = []

    class Returns(BaseCallback):  # type: ignore[misc]
        def _on_rollout_end(self) -> None:
            buf = self.model.ep_info_buffer
            if buf:
                returns.append((int(self.model.num_timesteps), float(np.mean([e["r"] for e in buf]))))

        def _on_step(self) -> bool:
            return True

    model.learn(total_timesteps=total, callback=[*callbacks, Returns()])
    venv.close()
    out = []
    for part in np.array_split(np.arange(len(returns)), 10):
        if len(part):
            out.append((returns[part[-1]][0], float(np.mean([returns[i][1] for i in part]))))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.free_play_diagnostic", description=__doc__.split("\n\n")[0])
    p.add_argument("config", help="packaged config name or YAML path (PPO, vec_env: batched)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-timesteps", type=float, default=None, help="override of the training budget")
    p.add_argument("--laws", default="onoff:threshold=0.02,clipped_kf",
                   help="comma-separated laws scored under the config's reward, for reference")
    a = p.parse_args(argv)
    from shimmy_env.train import config as cfgmod
    from studies.training_reward import score

    try:
        cfg = cfgmod.load(a.config)
    except cfgmod.ConfigError as e:
        print(f"free_play_diagnostic: {e}", file=sys.stderr)
        return 2
    if cfg.settings.algo != "ppo" or cfg.settings.vec_env != "batched":
        print("free_play_diagnostic: needs algo ppo and vec_env batched", file=sys.stderr)
        return 2
    n = None if a.n_timesteps is None else int(a.n_timesteps)
    length = cfg.settings.max_episode_steps
    ref = score(a.config, [s for s in a.laws.split(",") if s], steps=length)
    for spec, v in ref.items():
        print(f"law {spec}: {v['reward'] * length:.0f} per {length}-step episode (deterministic)")
    for fp in (False, True):
        curve = run(a.config, a.seed, fp, n)
        label = "with the free play observed" if fp else "sensors only (the config)"
        text = ", ".join(f"{s / 1e6:.2f}M: {r:.0f}" for s, r in curve) or "no episode ended (too short a run)"
        print(f"PPO seed {a.seed}, {label}: mean training return per tenth of training: {text}", flush=True)
    return 0

