"""DAgger (``shimmy_env.train.dagger``, the config's ``shimmy_env.dagger``): config checks, the
teacher's labels (bit-for-bit the teacher's actions on the same env), the mixture, and a tiny run
whose student, loaded with plain SB3, reproduces its teacher."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from shimmy_env.train import config as cfgmod  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.config import ConfigError  # noqa: E402
from shimmy_env.train.dagger import adapter_core, betas, rollout  # noqa: E402
from shimmy_env.train.envs import build_train_env, env_kwargs  # noqa: E402
from shimmy_env.train.pretrain import demonstrator  # noqa: E402
from tests.train.tiny_config import tiny_realistic_raw  # noqa: E402

#: A cheap planner (the defaults plan 640 env-steps per step): enough to be the privileged teacher.
MPC = "mpc_oracle:horizon=10,samples=8,iterations=1,replan=2,block=5"


def _raw(**dagger: object) -> dict:
    """The packaged ppo_realistic config (sensor frames x 4) as a tiny DAgger run."""
    raw = tiny_realistic_raw()
    s = raw["shimmy_env"]
    s.pop("init_action")
    s.pop("pretrain")
    s["dagger"] = {"teacher": "passive:180", "iterations": 2, "steps_per_iteration": 800, "epochs": 100,
                   "batch_size": 256, "learning_rate": 3.0e-3, **dagger}
    return raw


def test_dagger_config_is_checked() -> None:
    cfg = cfgmod.validate(_raw(beta_decay=0.25), "dg")
    d = cfg.settings.dagger
    assert (d.teacher, d.iterations, d.steps_per_iteration, d.beta0, d.beta_decay) == ("passive:180", 2, 800, 1.0,
                                                                                        0.25)
    assert betas(d) == [1.0, 0.25]
    for name in ("ppo", "ppo_realistic", "sac", "td3"):
        assert cfgmod.load(name).settings.dagger.teacher is None  # off by default
    for bad, match in [({"teacher": "nope"}, "unknown controller spec"),
                       ({"teacher": "ppo_default"}, "not a model"),
                       ({"iterations": 0}, r"dagger\.iterations = 0 must be an integer in \[1, 100\]"),
                       ({"beta0": 1.5}, r"dagger\.beta0 = 1.5 must be in \[0, 1\]"),
                       ({"beta_decay": -0.5}, "must be >= 0"),
                       ({"learning_rate": 0.0}, r"dagger\.learning_rate = 0.0 must be > 0"),
                       ({"steps_per_iteration": 2}, "steps_per_iteration = 2 must be >= n_envs = 4"),
                       ({"steps_per_iteration": 1.0e+7}, "labels must be <= 5,000,000"),
                       ({"critic_env_steps": 100}, "critic_env_steps is for finetune: true"),
                       ({"finetune": True, "critic_env_steps": 512}, "must be below n_timesteps = 512"),
                       ({"epochs": "1e3"}, "write 1.0e\\+5"),
                       ({"teachr": "onoff"}, "unknown key shimmy_env.dagger.teachr")]:
        with pytest.raises(ConfigError, match=match) as e:
            cfgmod.validate(_raw(**bad), "dg")
        first, *rest = str(e.value).split("\n")
        assert first.startswith("dg: ") and "shimmy_env.dagger" in first, first
        # one line; an unknown spec's line is followed by the registry's list of valid specs
        assert not rest or rest[0].strip() == "valid controller specs:", rest
    no_warm_up = {"controller": "onoff", "critic_env_steps": 0}
    for edit, match in [(lambda s: s.update(pretrain=no_warm_up), "remove pretrain"),
                        (lambda s: s.update(residual={"controller": "onoff"}), "use one or the other"),
                        (lambda s: s.update(vec_env="dummy"), "needs vec_env: batched")]:
        raw = _raw()
        edit(raw["shimmy_env"])
        with pytest.raises(ConfigError, match=match) as e:
            cfgmod.validate(raw, "dg")
        assert "\n" not in str(e.value)


def _venv(seed: int = 3):
    cfg = cfgmod.validate(_raw(teacher=MPC), "dg")
    return cfg, build_train_env(cfg, seed)


def test_rollout_0_labels_are_the_teachers_actions_bit_for_bit() -> None:
    """The teacher alone (beta 1): labels, applied actions and frames equal a plain loop of the
    same teacher on an env of the same seed."""
    cfg, venv = _venv()
    teacher = demonstrator(MPC, env_kwargs(cfg))
    teacher.attach_env(adapter_core(venv), np.arange(venv.num_envs))
    stacked = venv.reset()
    ro = rollout(venv, teacher, None, 1.0, 250, np.random.default_rng(0), stacked, np.ones(4, dtype=bool))
    assert ro.done[199].all() and ro.teacher_acted.all()  # 200-step episodes: the loop crosses a reset
    np.testing.assert_array_equal(ro.applied, ro.labels)

    _, ref = _venv()
    law = demonstrator(MPC, env_kwargs(cfg))
    law.attach_env(adapter_core(ref), np.arange(4))
    ref.reset()
    vn = ref.venv  # VecFrameStack over VecNormalize
    start = np.ones(4, dtype=bool)
    for t in range(250):
        frame = vn.get_original_obs()
        a, _ = law.predict(frame, episode_start=start)
        assert np.array_equal(ro.raw[t], frame), t
        assert np.array_equal(ro.labels[t], np.asarray(a, dtype=np.float32).reshape(4, 1)), t
        _, _, start, _ = ref.step(np.asarray(a, dtype=np.float32).reshape(4, 1))
    assert np.ptp(ro.labels) > 0.1  # the planner varies its action


def test_the_mixture_applies_the_student_and_labels_every_state_with_the_teacher() -> None:
    from stable_baselines3 import PPO

    cfg, venv = _venv()
    law = demonstrator("onoff", env_kwargs(cfg))
    student = PPO("MlpPolicy", venv, seed=0, device="cpu", policy_kwargs={"net_arch": [8]})
    stacked = venv.reset()
    ro = rollout(venv, law, student, 0.5, 120, np.random.default_rng(1), stacked, np.ones(4, dtype=bool))
    share = ro.teacher_acted.mean()
    assert 0.4 < share < 0.6
    for t in range(120):  # the label is the law's action on the visited state, whoever acted
        a, _ = law.predict(ro.raw[t])
        np.testing.assert_array_equal(ro.labels[t], np.asarray(a, dtype=np.float32).reshape(4, 1))
    np.testing.assert_array_equal(ro.applied[ro.teacher_acted], ro.labels[ro.teacher_acted])
    assert not np.array_equal(ro.applied, ro.labels)  # the untrained student's actions differ
    with pytest.raises(ValueError, match="needs beta = 1"):
        rollout(venv, law, None, 0.5, 1, np.random.default_rng(1), stacked, np.ones(4, dtype=bool))


def test_a_dagger_run_reproduces_its_teacher_and_loads_as_plain_sb3(tmp_path: Path) -> None:
    """``passive:180`` as the teacher, 2 rollouts of 800 labels: the student, loaded with
    ``load_sb3`` and driving 4 envs of another seed for 300 steps, acts within 0.1 of the
    teacher's action (C_Sh within 5 % of its range; the fits' agreement measure) on 95 % of the
    steps, and within 0.05 on average; the untrained policy (mean ~0) is 0.78 away.

    (The fit's own states are matched to mse 1e-4; on new episodes a constant teacher is not the
    most forgiving case: it holds the observed C_Sh channel nearly constant, so its normalisation
    variance is tiny and a small deviation of the student's C_Sh reads as a large input.)"""
    from shimmy_env.policies import load_sb3

    res = train(copy.deepcopy(_raw()), run_dir=tmp_path / "run")
    for f in ("model.zip", "model_card.json", "vecnormalize.npz", "meta.json"):
        assert (res.run_dir / f).is_file(), f
    meta = json.loads((res.run_dir / "meta.json").read_text())
    rec = meta["dagger"]
    assert rec["demo_env_steps"] == 1600 and [r["beta"] for r in rec["iterations"]] == [1.0, 0.5]
    assert meta["num_timesteps"] == 0 and meta["demo_env_steps"] == 1600  # no PPO after the distillation
    card = json.loads((res.run_dir / "model_card.json").read_text())
    assert card["demo_env_steps"] == 1600
    model, venv = load_sb3(res.run_dir, n_envs=4, seed=77)
    law = demonstrator("passive:180", env_kwargs(res.config))
    obs = venv.reset()
    errors, targets = [], []
    for _ in range(300):
        a, _ = model.predict(obs, deterministic=True)
        target, _ = law.predict(venv.venv.get_original_obs())  # the raw sensor frame under the stack
        targets.append(np.asarray(target))
        errors.append(np.abs(a - target).ravel())
        obs, *_ = venv.step(a)
    err = np.concatenate(errors)
    assert np.quantile(err, 0.95) < 0.1 and err.mean() < 0.05, (np.quantile(err, 0.95), err.mean())
    assert abs(float(np.mean(targets))) > 0.2  # far from the untrained policy's mean action ~0
