"""The model card and meta.json record the env steps a run actually took: PPO's budget rounded
up to whole rollouts, and the imitation warm start's demonstration steps apart, printed once."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from shimmy_env.control import ModelCard  # noqa: E402
from shimmy_env.resources import config_dir  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.core import step_record  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _raw(config: str, n_timesteps: int, n_envs: int, n_steps: int) -> dict:
    raw = yaml.safe_load((config_dir() / f"{config}.yaml").read_text())
    raw["NLGShimmy-v0"].update(n_timesteps=n_timesteps, n_envs=n_envs, n_steps=n_steps, batch_size=64, n_epochs=1,
                               policy_kwargs="dict(net_arch=[16], log_std_init=-1.0)")
    s = raw["shimmy_env"]
    s.update(checkpoint_freq=None, progress_bar=False, max_episode_steps=200, max_wall_time_s=0.0)
    s["eval"] = {"freq": None}
    return raw


def test_ppo_budget_rounded_up_is_recorded_as_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # 200 asked, rollouts of 2 x 64 = 128: PPO runs 256
    result = train(copy.deepcopy(_raw("ppo", 200, 2, 64)), run_dir=tmp_path / "run")
    run = result.run_dir
    assert result.num_timesteps == 256
    card = ModelCard.read(run / "model_card.json")
    assert card.n_timesteps == 200 and card.env_steps == 256 and card.demo_env_steps == 0
    raw_card = json.loads((run / "model_card.json").read_text())
    assert raw_card["env_steps"] == 256 and raw_card["demo_env_steps"] == 0 and not card.extra
    meta = json.loads((run / "meta.json").read_text())
    assert meta["n_timesteps_target"] == 200 and meta["num_timesteps"] == 256 and meta["demo_env_steps"] == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("[train] ran ")]
    assert lines == ["[train] ran 256 RL env-steps (n_timesteps 200: ppo runs whole rollouts of n_envs x n_steps "
                     "= 2 x 64 = 128 env-steps); recorded in model_card.json and meta.json"]
    # a resume to a larger total: the card counts every session's steps
    result2 = train(resume=run, n_timesteps=300)
    assert result2.num_timesteps == 384
    card2 = ModelCard.read(run / "model_card.json")
    assert (card2.n_timesteps, card2.env_steps, card2.demo_env_steps) == (300, 384, 0)


def test_demonstration_steps_are_recorded_apart(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    raw = _raw("ppo_realistic", 256, 4, 64)
    raw["NLGShimmy-v0"]["batch_size"] = 128
    raw["shimmy_env"]["pretrain"] = {"controller": "onoff:threshold=0.02", "env_steps": 2000, "epochs": 1,
                                     "batch_size": 256, "critic_env_steps": 128}
    run = train(copy.deepcopy(raw), run_dir=tmp_path / "run").run_dir
    card = ModelCard.read(run / "model_card.json")
    meta = json.loads((run / "meta.json").read_text())
    assert card.n_timesteps == 256 and card.env_steps == 256 == meta["num_timesteps"]
    assert card.demo_env_steps == 2000 == meta["demo_env_steps"] == meta["pretrain"]["demo_env_steps"]
    assert "[train] ran 256 RL env-steps (n_timesteps 256) + 2,000 demonstration env-steps (imitation warm start)" \
        in capsys.readouterr().err


def test_step_record_of_off_policy_and_interrupted_runs() -> None:
    from shimmy_env.train import config as cfgmod

    raw = _raw("ppo", 200, 2, 64)
    cfg = cfgmod.validate(raw, "tiny")
    assert step_record("sac", cfg, 201, 202, 0) == ("[train] ran 202 RL env-steps (n_timesteps 201: sac steps all 2 "
                                                    "envs at once); recorded in model_card.json and meta.json")
    assert step_record("ppo", cfg, 1000, 128, 0).startswith("[train] ran 128 RL env-steps (n_timesteps 1,000);")


def test_old_cards_without_the_step_record_read_and_round_trip(tmp_path: Path) -> None:
    src = ROOT / "shimmy_env" / "policies" / "ppo_realistic" / "model_card.json"
    card = ModelCard.read(src)
    assert card.env_steps is None and card.demo_env_steps is None
    assert card.to_dict() == json.loads(src.read_text())  # the shipped card is unchanged by a round trip


def test_the_shipped_ppo_default_card_records_its_steps() -> None:
    folder = ROOT / "shimmy_env" / "policies" / "ppo_default"
    card = ModelCard.read(folder / "model_card.json")
    meta = json.loads((folder / "meta.json").read_text())
    assert card.env_steps == meta["num_timesteps"] >= card.n_timesteps and card.demo_env_steps == 0
    assert card.to_dict() == json.loads((folder / "model_card.json").read_text())


def test_help_says_the_budget_is_rounded_up() -> None:
    proc = subprocess.run([sys.executable, "-m", "shimmy_env", "train", "--help"], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "COLUMNS": "200"})
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    assert "n_timesteps is rounded up" in text and "demo_env_steps" in text
