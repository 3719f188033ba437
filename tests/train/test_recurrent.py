"""RecurrentPPO (``algo: ppo_lstm``, sb3-contrib): config validation, a smoke training, the
pickle-free loader and the recurrent state through the evaluation's predict interface."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")

from shimmy_env.control import SB3Controller  # noqa: E402
from shimmy_env.control.sb3 import detect_algo  # noqa: E402
from shimmy_env.resources import config_dir  # noqa: E402
from shimmy_env.train import config as cfgmod  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.config import ConfigError  # noqa: E402


def _lstm_raw(n_timesteps: int = 256) -> dict:
    """The packaged ppo_realistic config as a tiny RecurrentPPO run (no frame stack: the LSTM
    keeps the history)."""
    raw = yaml.safe_load((config_dir() / "ppo_realistic.yaml").read_text())
    hp = raw["NLGShimmy-v0"]
    hp.pop("frame_stack")
    hp.update(n_timesteps=n_timesteps, n_envs=2, n_steps=64, batch_size=64, n_epochs=1, policy="MlpLstmPolicy",
              policy_kwargs="dict(net_arch=[16], lstm_hidden_size=8, log_std_init=-1.0)")
    s = raw["shimmy_env"]
    s.pop("pretrain", None)  # the imitation warm start is for ppo
    s.update(algo="ppo_lstm", checkpoint_freq=None, progress_bar=False, max_episode_steps=100, max_wall_time_s=0.0)
    s["eval"] = {"freq": 128, "speeds_kmh": [150.0], "free_plays_rad": [1.0e-3], "ic_scales": [1.0]}
    return raw


def test_ppo_lstm_config_is_checked() -> None:
    cfg = cfgmod.validate(_lstm_raw(), "lstm")
    assert cfg.settings.algo == "ppo_lstm" and cfg.hyperparams["policy"] == "MlpLstmPolicy"
    raw = _lstm_raw()
    raw["NLGShimmy-v0"]["frame_stack"] = 4
    with pytest.raises(ConfigError, match="frame_stack = 4 with algo ppo_lstm"):
        cfgmod.validate(raw, "lstm")
    raw = _lstm_raw()
    raw["NLGShimmy-v0"]["policy"] = "MlpPolicy"  # not a RecurrentPPO policy
    with pytest.raises(ConfigError, match="allowed for RecurrentPPO"):
        cfgmod.validate(raw, "lstm")
    raw = _lstm_raw()
    raw["NLGShimmy-v0"]["policy_kwargs"] = "dict(lstm_hidden=8)"
    with pytest.raises(ConfigError, match="lstm_hidden"):
        cfgmod.validate(raw, "lstm")


def test_ppo_lstm_trains_loads_and_carries_its_state(tmp_path: Path) -> None:
    from sb3_contrib import RecurrentPPO

    run = train(copy.deepcopy(_lstm_raw()), run_dir=tmp_path / "run").run_dir
    model = run / "model.zip"
    assert detect_algo(model) == "PPO_LSTM"
    c = SB3Controller(model)
    assert c.algo == "PPO_LSTM" and isinstance(c.model, RecurrentPPO)  # the config's policy, not MlpPolicy
    assert c.model.policy.lstm_actor.hidden_size == 8
    rng = np.random.default_rng(0)
    obs = rng.uniform(-0.5, 0.5, size=(3, 5)).astype(np.float32)
    a0, s0 = c.predict(obs, None, np.ones(3, dtype=bool))
    s0 = tuple(np.array(x, copy=True) for x in s0)
    a1, s1 = c.predict(obs, s0, np.zeros(3, dtype=bool))
    assert a0.shape == (3, 1) and np.all(np.abs(a0) <= 1.0)
    assert np.asarray(s0[0]).shape == (1, 3, 8) and not np.allclose(s0[0], s1[0])  # the hidden state moves on
    # episode_start discards the state passed in: the same as starting fresh
    a2, s2 = c.predict(obs, tuple(np.array(x, copy=True) for x in s1), np.ones(3, dtype=bool))
    np.testing.assert_array_equal(a2, a0)
    np.testing.assert_array_equal(np.asarray(s2[0]), s0[0])
    # and a carried state changes what the network computes (the action's pre-clip mean)
    import torch

    o = torch.as_tensor(c.obs_normalizer.normalize_obs(obs) if c.obs_normalizer is not None else obs)
    with torch.no_grad():
        means = [c.model.policy.get_distribution(o, tuple(torch.as_tensor(x) for x in st), torch.zeros(3))[0]
                 .distribution.mean for st in (s0, tuple(np.zeros_like(x) for x in s0))]
    assert not torch.equal(means[0], means[1])  # bit-equal if the state were ignored
