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


def zoo_env() -> dict[str, str]:
    """The environment of an rl-zoo3 subprocess: this checkout importable, one thread, no display."""
    import os
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
            "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def tiny_zoo_run(tmp: Any, *, seed: int, n_envs: int, n_timesteps: int, policy_kwargs: str) -> Any:
    """Train a tiny ``python -m rl_zoo3.train`` run of the packaged ``ppo`` config in folder ``tmp``
    (64-step rollouts, one epoch); its run folder ``tmp/logs/ppo/NLGShimmy-v0_1``."""
    import subprocess
    import sys

    from shimmy_env.resources import config_path

    raw = yaml.safe_load(config_path("ppo").read_text())
    raw["NLGShimmy-v0"].update(n_timesteps=n_timesteps, n_envs=n_envs, n_steps=64, batch_size=64, n_epochs=1,
                               policy_kwargs=policy_kwargs)
    conf = tmp / "tiny.yaml"
    conf.write_text(yaml.safe_dump(raw))
    proc = subprocess.run([sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "NLGShimmy-v0",
                           "--gym-packages", "shimmy_env", "--conf-file", str(conf), "-f", str(tmp / "logs"),
                           "--eval-freq", "-1", "--seed", str(seed)], cwd=tmp, env=zoo_env(), capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (run,) = (tmp / "logs" / "ppo").iterdir()
    return run
