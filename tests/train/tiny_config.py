"""A tiny run of the packaged ``ppo_realistic`` config, shared by the warm-start and residual tests."""

from __future__ import annotations

from typing import Any

import yaml

from shimmy_env.resources import config_dir


def tiny_realistic_raw(n_timesteps: int = 512) -> dict[str, Any]:
    """The packaged ppo_realistic config (sensor frames x 4) cut to a run of seconds: 4 envs, 64-step
    rollouts, a 32-32 network, 200-step episodes, no checkpoints, progress bar or evaluation."""
    raw = yaml.safe_load((config_dir() / "ppo_realistic.yaml").read_text())
    hp = raw["NLGShimmy-v0"]
    hp.update(n_timesteps=n_timesteps, n_envs=4, n_steps=64, batch_size=128, n_epochs=2,
              policy_kwargs="dict(net_arch=[32, 32], log_std_init=-1.0)")
    s = raw["shimmy_env"]
    s.update(checkpoint_freq=None, progress_bar=False, max_episode_steps=200, max_wall_time_s=0.0)
    s["eval"] = {"freq": None}
    return raw
