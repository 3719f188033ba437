"""Controllers scored by a training config's own reward, on its training distribution.

    python -m studies.training_reward shimmy_env/configs/ppo_realistic.yaml \\
        onoff:threshold=0.02 clipped_kf ppo_realistic [--envs 64] [--steps 3000] [--seed 123]

Every controller drives the same ``--envs`` envs of the config (its ``env_kwargs``: reward,
damper, sensors, excitation, speed range; episodes of the config's ``max_episode_steps``,
autoreset) for ``--steps`` control steps from the same seed, deterministically.  Printed per
controller: the mean reward per step [-], each reward term's mean, the mean effort C_Sh / C_max
[-] and the mean per-step peak hub acceleration [g].

This asks whether a trained policy is where its optimiser should have brought it: a law that
scores higher than the policy under the policy's own reward and episodes is a better solution
of the training problem that the training did not find (README "Realistic track").  Episodes
that fail early are reset like in training, so the episode sequence differs between
controllers after a failure; the starting points do not.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def score(config: str, specs: Sequence[str], *, n_envs: int = 64, steps: int = 3000, seed: int = 123
          ) -> dict[str, dict[str, float]]:
    """Mean reward per step, its terms, effort and peak hub acceleration, per controller spec.

    Parameters
    ----------
    config : str
        A packaged config name or a YAML path (:func:`shimmy_env.train.config.load`).
    specs : sequence of str
        Controller specs (:func:`shimmy_env.control.make_controller`; SB3 model paths too).
    n_envs, steps : int
        Envs and control steps per controller.
    seed : int
        Seed of the first reset (env i: seed + i).

    Returns
    -------
    dict
        ``{spec: {"reward": r, "term:<name>": ..., "effort": e, "hub_accel_g": a}}``.
    """
    import gymnasium as gym

    import shimmy_env  # noqa: F401  (registers the env)
    from shimmy_env import ENV_ID
    from shimmy_env.control import ControllerConfig, make_controller
    from shimmy_env.envs.core import NLGShimmyCore
    from shimmy_env.train import config as cfgmod
    from shimmy_env.train.envs import env_kwargs

    cfg = cfgmod.load(config)
    kw = env_kwargs(cfg)
    conf = ControllerConfig.from_env(NLGShimmyCore(1, **kw))
    out: dict[str, dict[str, float]] = {}
    for spec in specs:
        env = gym.make_vec(ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point",
                           max_episode_steps=cfg.settings.max_episode_steps, **kw)
        obs, _ = env.reset(seed=seed)
        ctl = make_controller(spec, conf)
        state: Any = None
        start = np.ones(n_envs, dtype=bool)
        acc: dict[str, float] = {}
        for _ in range(steps):
            a, state = ctl.predict(obs, state=state, episode_start=start, deterministic=True)
            obs, r, term, trunc, info = env.step(np.asarray(a, dtype=np.float32).reshape(n_envs, 1))
            start = term | trunc
            acc["reward"] = acc.get("reward", 0.0) + float(np.mean(r))
            for k, v in info["reward_terms"].items():
                acc[f"term:{k}"] = acc.get(f"term:{k}", 0.0) + float(np.mean(v))
            acc["effort"] = acc.get("effort", 0.0) + float(np.mean(info["C_Sh"])) / conf.c_max
            acc["hub_accel_g"] = acc.get("hub_accel_g", 0.0) + float(np.mean(info["hub_accel_absmax_g"]))
        env.close()
        out[spec] = {k: v / steps for k, v in acc.items()}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.training_reward", description=__doc__.split("\n\n")[0])
    p.add_argument("config", help="packaged config name or YAML path")
    p.add_argument("controllers", nargs="+", help="controller specs or model paths")
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--seed", type=int, default=123)
    a = p.parse_args(argv)
    if a.envs < 1 or a.steps < 1:
        p.error("--envs and --steps must be >= 1")
    from shimmy_env.train.config import ConfigError

    try:
        res = score(a.config, a.controllers, n_envs=a.envs, steps=a.steps, seed=a.seed)
    except (ConfigError, ValueError, FileNotFoundError) as e:
        print(f"training_reward: {e}", file=sys.stderr)
        return 2
    terms = sorted({k for v in res.values() for k in v if k.startswith("term:")})
    head = ["controller", "reward / step", *(f"{t[5:]} term" for t in terms), "effort C_Sh / C_max",
            "hub accel [g]"]
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for spec, v in res.items():
        cells = [f"`{spec}`", f"{v['reward']:.3f}", *(f"{v[t]:.3f}" for t in terms), f"{v['effort']:.3f}",
                 f"{v['hub_accel_g']:.3f}"]
        print("| " + " | ".join(cells) + " |")
    return 0

