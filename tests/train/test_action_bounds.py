"""``shimmy_env.bound_actions``: the config check, the pull of an out-of-box action mean back
into [-1, 1] (and no change to a policy inside it), and a smoke training with it."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from shimmy_env.resources import config_dir  # noqa: E402
from shimmy_env.train import config as cfgmod  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.callbacks import ActionBoundsCallback, bounds_loss  # noqa: E402
from shimmy_env.train.config import ConfigError  # noqa: E402


def _raw(n_timesteps: int = 512, **settings: object) -> dict:
    raw = yaml.safe_load((config_dir() / "ppo.yaml").read_text())
    raw["NLGShimmy-v0"].update(n_timesteps=n_timesteps, n_envs=4, n_steps=64, batch_size=128, n_epochs=2,
                               policy_kwargs="dict(net_arch=[32, 32], log_std_init=-1.0)")
    s = raw["shimmy_env"]
    s.update(checkpoint_freq=None, progress_bar=False, max_episode_steps=200, max_wall_time_s=0.0, **settings)
    s["eval"] = {"freq": None}
    return raw


def test_bound_actions_config_is_checked() -> None:
    assert cfgmod.load("ppo").settings.bound_actions is True  # the packaged ppo config turns it on
    off = _raw()
    del off["shimmy_env"]["bound_actions"]
    assert cfgmod.validate(off, "b").settings.bound_actions is False  # off by default
    assert cfgmod.validate(_raw(bound_actions=True), "b").settings.bound_actions is True
    with pytest.raises(ConfigError, match="bound_actions = 'yes' must be true or false"):
        cfgmod.validate(_raw(bound_actions="yes"), "b")
    for algo, why in (("sac", "squashes"), ("ppo_lstm", "recurrent")):
        with pytest.raises(ConfigError, match=f"bound_actions is for algo ppo.*{why}"):
            cfgmod.validate(_raw(bound_actions=True, algo=algo), "b")


def test_bounds_loss_is_zero_inside_the_box_and_quadratic_outside() -> None:
    import torch

    assert float(bounds_loss(torch.tensor([[-1.0], [0.3], [1.0]]))) == 0.0
    assert float(bounds_loss(torch.tensor([[1.5], [-2.0], [0.0], [0.0]]))) == pytest.approx((0.25 + 1.0) / 4)


def _model(bias: float):  # a PPO policy whose mean is ~bias everywhere (last layer x 0.01)
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure

    import shimmy_env  # noqa: F401  (registers the env)

    model = PPO("MlpPolicy", gym.make("NLGShimmy-v0"), n_steps=64, batch_size=64, n_epochs=4, seed=0,
                device="cpu", policy_kwargs={"net_arch": [16, 16]})
    model.set_logger(configure(None, []))
    with torch.no_grad():
        model.policy.action_net.weight.mul_(0.01)
        model.policy.action_net.bias.fill_(bias)
    return model


def _mean(model, obs: np.ndarray) -> np.ndarray:
    import torch

    with torch.no_grad():
        return model.policy.get_distribution(torch.as_tensor(obs)).distribution.mean.numpy()


def test_pull_brings_an_out_of_box_mean_back_and_leaves_an_inside_one() -> None:
    import torch

    obs = np.random.default_rng(0).normal(size=(256, 7)).astype(np.float32)  # v0: 7 channels
    model = _model(1.6)  # the collapsed v0 seeds' mean, every sample clipped to C_max
    log_std = model.policy.log_std.detach().clone()
    cb = ActionBoundsCallback(seed=0)
    cb.init_callback(model)
    first = cb.pull(obs)
    assert first == pytest.approx(0.36, abs=0.02) and cb.steps == 4 * 4  # 4 epochs x 4 minibatches
    for _ in range(200):
        cb.pull(obs)
    mu = _mean(model, obs)
    assert mu.max() < 1.1 and cb.last_loss < 1e-3 < first
    assert torch.equal(model.policy.log_std, log_std)  # only the mean's parameters move

    inside = _model(0.5)
    before = [p.detach().clone() for p in inside.policy.parameters()]
    cb2 = ActionBoundsCallback(seed=0)
    cb2.init_callback(inside)
    assert cb2.pull(obs) == 0.0 and cb2.steps == 0
    assert all(torch.equal(a, b) for a, b in zip(before, inside.policy.parameters()))

    frozen = _model(1.6)  # the warm start's critic warm-up: no gradient to the actor, no pull
    for p in frozen.policy.action_net.parameters():
        p.requires_grad_(False)
    cb3 = ActionBoundsCallback(seed=0)
    cb3.init_callback(frozen)
    assert cb3.pull(obs) == 0.0 and cb3.steps == 0


def test_training_with_bound_actions_records_it(tmp_path: Path) -> None:
    run = train(copy.deepcopy(_raw(n_timesteps=512, bound_actions=True)), run_dir=tmp_path / "run").run_dir
    assert yaml.safe_load((run / "config.yaml").read_text())["shimmy_env"]["bound_actions"] is True
    assert (run / "model.zip").is_file()
