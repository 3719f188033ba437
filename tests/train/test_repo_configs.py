"""Every experiment config of the repository's ``configs/`` folder is a valid strict config."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from shimmy_env.train.config import load  # noqa: E402

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs").rglob("*.yaml"))


def test_there_are_repo_configs() -> None:
    assert len(CONFIGS) >= 10


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: str(p.relative_to(p.parents[1])))
def test_repo_config_loads(path: Path) -> None:
    if "lstm" in path.name:
        pytest.importorskip("sb3_contrib")
    cfg = load(path)
    hp, pre = cfg.hyperparams, cfg.settings.pretrain
    rollout = int(hp.get("n_steps", 1)) * int(hp["n_envs"])
    # a full budget, or a warm start only: every PPO rollout starts with the actor frozen
    assert hp["n_timesteps"] >= 1_000_000 or (
        pre.controller is not None and pre.critic_env_steps > hp["n_timesteps"] - rollout)
