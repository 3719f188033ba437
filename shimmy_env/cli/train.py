"""``shimmy-env train``: train a stable-baselines3 agent from a packaged config name or a YAML
file (needs the ``[train]`` extra).  The options are :mod:`shimmy_env.train.cli`'s, the one
parser definition shared with ``python -m shimmy_env.train`` and ``python -m agents.train``."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["STEPS_NOTE", "register", "run"]

#: What ``--help`` says about the steps a run takes (the budget is rounded up; demonstrations apart).
STEPS_NOTE = ("n_timesteps is rounded up: PPO runs whole rollouts of n_envs x n_steps env-steps (the ppo "
              "config: 32 x 256, so n_timesteps 20000 runs 24576 steps), SAC / TD3 whole steps of all n_envs "
              "envs; an imitation warm start (pretrain) runs its demonstration env-steps on top. The run's "
              "model_card.json and meta.json record both counts as run (env_steps / num_timesteps, "
              "demo_env_steps).")


def register(subparsers: Any) -> None:
    """Add the ``train`` subcommand (``func`` = :func:`run`)."""
    from ..train.cli import DESCRIPTION, add_arguments

    p = subparsers.add_parser("train", help="train an SB3 agent from a config (needs the [train] extra)",
                              description=DESCRIPTION + " " + STEPS_NOTE + " Examples: `shimmy-env train --config "
                                                        "ppo`, `shimmy-env train --config my.yaml --n-timesteps "
                                                        "100000`.")
    add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Train (see :func:`shimmy_env.train.cli.run`); returns the exit status."""
    from ..train.cli import run as train_run

    return train_run(args)
