"""The imitation warm start (``shimmy_env.pretrain``): config checks, the demonstrations are
what the policy sees, cloning reproduces a law, the critic warm-up freezes the actor, and a
smoke training records it."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from shimmy_env.control import ControllerConfig, SB3Controller, make_controller  # noqa: E402
from shimmy_env.envs.core import NLGShimmyCore  # noqa: E402
from shimmy_env.train import config as cfgmod  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.config import ConfigError  # noqa: E402
from shimmy_env.train.envs import build_train_env  # noqa: E402
from shimmy_env.train.pretrain import actor_parameters, behaviour_clone, collect_demonstrations  # noqa: E402
from tests.train.tiny_config import tiny_realistic_raw  # noqa: E402

SPEC = "onoff:threshold=0.02"


def _raw(n_timesteps: int = 512, **pretrain: object) -> dict:
    """The packaged ppo_realistic config (sensor frames x 4) as a tiny run with a warm start."""
    raw = tiny_realistic_raw(n_timesteps)
    s = raw["shimmy_env"]
    s["pretrain"] = {"controller": SPEC, "env_steps": 2000, "epochs": 3, "batch_size": 256,
                     "critic_env_steps": 256, **pretrain}
    return raw


def test_pretrain_config_is_checked() -> None:
    cfg = cfgmod.validate(_raw(), "bc")
    assert cfg.settings.pretrain.controller == SPEC and cfg.settings.pretrain.env_steps == 2000
    assert cfgmod.validate(_raw(controller=None), "bc").settings.pretrain.controller is None
    assert cfgmod.load("ppo").settings.pretrain.controller is None  # off by default
    for bad, match in [({"controller": "onof"}, "unknown controller spec"),
                       ({"controller": "ppo_default"}, "not a model"),
                       ({"controller": 3}, "controller spec string"),
                       ({"critic_env_steps": 512}, "must be below n_timesteps"),
                       ({"epochs": 0}, "epochs = 0 must be >= 1"),
                       ({"learning_rate": 0.0}, "learning_rate must be > 0"),
                       ({"target_scale": 0.5}, "target_scale = 0.5 must be in \\[1, 3\\]"),
                       ({"target_scale": 4.0}, "target_scale = 4.0 must be in \\[1, 3\\]"),
                       ({"env_steps": "1e5"}, "write 1.0e\\+5"),
                       ({"demos": 3}, "unknown key shimmy_env.pretrain.demos")]:
        with pytest.raises(ConfigError, match=match):
            cfgmod.validate(_raw(**bad), "bc")
    raw = _raw()
    raw["shimmy_env"]["algo"] = "sac"
    for k in ("n_steps", "batch_size", "n_epochs", "gae_lambda", "clip_range", "ent_coef"):
        raw["NLGShimmy-v0"].pop(k)
    with pytest.raises(ConfigError, match="pretrain is for algo ppo"):
        cfgmod.validate(raw, "bc")


def _setup(seed: int = 3):
    from stable_baselines3 import PPO

    cfg = cfgmod.validate(_raw(), "bc")
    venv = build_train_env(cfg, seed)
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", **cfgmod.algo_kwargs(cfg))
    core = NLGShimmyCore(1, **cfg.hyperparams["env_kwargs"])
    return cfg, venv, model, make_controller(SPEC, ControllerConfig.from_env(core))


def test_demonstrations_are_the_policy_inputs_and_the_law_actions() -> None:
    """Replaying the recorded actions in a fresh copy of the env stack (same seed) gives the
    same stacked observations whenever VecNormalize's statistics are those of the end."""
    cfg, venv, _, law = _setup()
    demos = collect_demonstrations(venv, law, 800)
    n = venv.num_envs
    assert demos.obs.shape == (800, 4 * venv.observation_space.shape[0] // 4)
    assert set(np.unique(demos.actions)) <= {-1.0, 1.0} and len(np.unique(demos.actions)) == 2
    # replay: freeze the final statistics, re-run the same actions, compare what the stack holds
    from stable_baselines3.common.vec_env import unwrap_vec_normalize

    replay = build_train_env(cfg, 3)
    vn, vn0 = unwrap_vec_normalize(replay), unwrap_vec_normalize(venv)
    vn.obs_rms = copy.deepcopy(vn0.obs_rms)
    vn.training = False
    obs = replay.reset()
    acts = demos.actions.reshape(-1, n, 1)
    got = [obs]
    for t in range(acts.shape[0] - 1):
        obs, *_ = replay.step(acts[t])
        got.append(obs)
    np.testing.assert_allclose(np.concatenate(got), demos.obs, rtol=1e-5, atol=1e-5)
    # and the recorded action is the law's action on the raw frame
    frame = vn.unnormalize_obs(demos.obs[:, -venv.observation_space.shape[0] // 4:])
    a, _ = law.predict(frame)
    assert np.mean(np.asarray(a).reshape(-1, 1) == demos.actions) > 0.99


def test_behaviour_cloning_fits_the_law() -> None:
    import torch

    _, venv, model, law = _setup()
    demos = collect_demonstrations(venv, law, 8000)
    before = behaviour_clone(model, demos, epochs=0, batch_size=512, learning_rate=1e-3, seed=0)
    log_std = model.policy.log_std.detach().clone()
    value = [p.detach().clone() for p in model.policy.value_net.parameters()]
    after = behaviour_clone(model, demos, epochs=150, batch_size=512, learning_rate=3e-3, seed=0)
    assert after["mse"] < 0.2 * before["mse"] and after["agreement"] > before["agreement"] + 0.5
    # the law is bang-bang: the cloned mean is on the law's side of the box's middle
    from shimmy_env.train.pretrain import actor_mean

    with torch.no_grad():
        mean = actor_mean(model, torch.as_tensor(demos.obs)).numpy()
    assert np.mean(np.sign(mean) == np.sign(demos.actions)) > 0.95
    assert torch.equal(model.policy.log_std, log_std)  # only the mean is fitted
    assert all(torch.equal(p, q) for p, q in zip(model.policy.value_net.parameters(), value))


def test_training_with_warm_start_freezes_the_actor_then_releases_it(tmp_path: Path) -> None:
    """meta.json records the warm start, and the run trains past the warm-up (the freezing
    itself: test_freeze_actor_keeps_the_actor_during_the_warm_up)."""
    import torch
    from stable_baselines3 import PPO

    raw = _raw(n_timesteps=512)
    raw["shimmy_env"]["checkpoint_freq"] = 256
    run = train(copy.deepcopy(raw), run_dir=tmp_path / "run").run_dir
    meta = json.loads((run / "meta.json").read_text())
    pre = meta["pretrain"]
    assert pre["controller"] == SPEC and pre["demo_env_steps"] == 2000 and pre["critic_env_steps"] == 256
    assert 0.0 <= pre["bc_agreement"] <= 1.0 and pre["bc_mse"] >= 0.0
    at_256 = PPO.load(str(run / "checkpoints" / "ckpt_256_steps.zip"), device="cpu")
    final = PPO.load(str(run / "model.zip"), device="cpu")
    # the checkpoint at 256 steps is the cloned policy before any update; the final model had
    # two updates, the first with the actor frozen (rollout from 0 < critic_env_steps = 256
    # env-steps), the second released (from 256): both the actor and the critic moved
    a256, a_end = (torch.cat([p.detach().flatten() for p in actor_parameters(m)]) for m in (at_256, final))
    v256, v_end = (torch.cat([p.detach().flatten() for p in m.policy.value_net.parameters()]) for m in (at_256, final))
    assert not torch.equal(a256, a_end) and not torch.equal(v256, v_end)
    assert SB3Controller(run / "model.zip").frame_stack == 4  # loads for the evaluation


def test_a_short_override_inside_the_warm_up_says_the_actor_stays_the_clone(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    train(copy.deepcopy(_raw(n_timesteps=512)), n_timesteps=256, run_dir=tmp_path / "run")
    assert "the actor stays the cloned law" in capsys.readouterr().err
    train(copy.deepcopy(_raw(n_timesteps=512)), run_dir=tmp_path / "run2")
    assert "the actor stays the cloned law" not in capsys.readouterr().err


def test_freeze_actor_keeps_the_actor_during_the_warm_up(tmp_path: Path) -> None:
    import torch

    from shimmy_env.train.pretrain import freeze_actor

    _, venv, model, _ = _setup()
    before = [p.detach().clone() for p in actor_parameters(model)]
    critic = [p.detach().clone() for p in model.policy.value_net.parameters()]
    cb = freeze_actor(10**6)
    model.learn(total_timesteps=512, callback=cb)
    assert cb.frozen is True
    assert all(torch.equal(p, q) for p, q in zip(actor_parameters(model), before))
    assert not all(torch.equal(p, q) for p, q in zip(model.policy.value_net.parameters(), critic))
    cb = freeze_actor(0)
    model.learn(total_timesteps=512, callback=cb, reset_num_timesteps=False)
    assert cb.frozen is False
    assert not all(torch.equal(p, q) for p, q in zip(actor_parameters(model), before))


def test_a_target_scale_makes_the_clipped_clone_switch_like_the_law() -> None:
    """Fitted to 1.5 x the law's +-1, the same network from the same start puts more of its
    clipped outputs exactly on the law's levels (the smooth fit's blur at the switch shrinks),
    and its unclipped means sit beyond +-1 only by a bounded margin."""
    import torch

    from shimmy_env.train.pretrain import actor_mean

    _, venv, model, law = _setup()
    demos = collect_demonstrations(venv, law, 8000)
    start = copy.deepcopy(model.policy.state_dict())
    out = {}
    for scale in (1.0, 1.5):
        model.policy.load_state_dict(start)
        behaviour_clone(model, demos, epochs=60, batch_size=512, learning_rate=3e-3, seed=0, target_scale=scale)
        with torch.no_grad():
            mean = actor_mean(model, torch.as_tensor(demos.obs)).numpy()
        out[scale] = mean
    on_level = {k: float(np.mean(np.abs(np.clip(m, -1, 1) - demos.actions) < 1e-6)) for k, m in out.items()}
    assert on_level[1.5] > on_level[1.0] + 0.2
    assert np.abs(out[1.5]).max() < 3.0
