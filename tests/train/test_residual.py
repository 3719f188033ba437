"""Residual policies (``shimmy_env.control.residual``, the config's ``shimmy_env.residual``):
config checks, the composition, the training wrapper against the law, the model card, the
loader, and an untrained residual policy evaluated bit-for-bit as its law."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from shimmy_env import REALISTIC_ENV_ID  # noqa: E402
from shimmy_env.control import ModelCard, ModelCardError, SB3Controller, make_controller  # noqa: E402
from shimmy_env.control.model_card import MODEL_CARD_FORMAT, RESIDUAL_CARD_FORMAT, ResidualSpec  # noqa: E402
from shimmy_env.control.residual import (  # noqa: E402
    ResidualAction,
    ResidualVecEnv,
    law_config,
    zero_action_output,
)
from shimmy_env.envs.realistic import preset_kwargs  # noqa: E402
from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv  # noqa: E402
from shimmy_env.train import config as cfgmod  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.config import ConfigError  # noqa: E402
from shimmy_env.train.envs import build_eval_env, build_train_env  # noqa: E402
from tests.train.tiny_config import tiny_realistic_raw  # noqa: E402

LAW = "ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200"
KW = preset_kwargs(REALISTIC_ENV_ID)


def _raw(n_timesteps: int = 512, **residual: object) -> dict:
    """The packaged ppo_realistic config (sensor frames x 4) as a tiny residual run."""
    raw = tiny_realistic_raw(n_timesteps)
    s = raw["shimmy_env"]
    s.pop("init_action")
    s.pop("pretrain")
    s["residual"] = {"controller": LAW, "scale": 0.3, **residual}
    return raw


def _law(spec: str = LAW):
    return make_controller(spec, law_config("NLGShimmy-v0", KW))


def test_residual_config_is_checked() -> None:
    cfg = cfgmod.validate(_raw(critic_env_steps=256), "res")
    assert cfg.settings.residual.controller == LAW and cfg.settings.residual.scale == 0.3
    assert cfg.settings.residual.critic_env_steps == 256
    for name in ("ppo", "ppo_realistic", "sac", "td3"):
        assert cfgmod.load(name).settings.residual.controller is None  # off by default
    for bad, match in [({"controller": "rmp"}, "unknown controller spec"),
                       ({"controller": "ppo_default"}, "not a model"),
                       ({"scale": 0.0}, "scale = 0.0 must be a number in \\(0, 2\\]"),
                       ({"scale": 2.5}, "scale = 2.5 must be a number in \\(0, 2\\]"),
                       ({"scale": "0.3"}, "write 1.0e\\+5"),
                       ({"critic_env_steps": 512}, "critic_env_steps = 512 must be below n_timesteps"),
                       ({"gain": 1.0}, "unknown key shimmy_env.residual.gain")]:
        with pytest.raises(ConfigError, match=match):
            cfgmod.validate(_raw(**bad), "res")
    raw = _raw()
    raw["shimmy_env"]["pretrain"] = {"controller": "onoff:threshold=0.02", "critic_env_steps": 0}
    with pytest.raises(ConfigError, match="residual and shimmy_env.pretrain"):
        cfgmod.validate(raw, "res")
    raw = _raw()
    raw["shimmy_env"]["init_action"] = 1.0
    with pytest.raises(ConfigError, match="init_action with shimmy_env.residual"):
        cfgmod.validate(raw, "res")
    raw = _raw(critic_env_steps=100)
    raw["shimmy_env"]["algo"] = "sac"
    for k in ("n_steps", "batch_size", "n_epochs", "gae_lambda", "clip_range", "ent_coef"):
        raw["NLGShimmy-v0"].pop(k)
    with pytest.raises(ConfigError, match="critic_env_steps is for algo ppo"):
        cfgmod.validate(raw, "res")
    raw["shimmy_env"]["residual"].pop("critic_env_steps")
    assert cfgmod.validate(raw, "res").settings.algo == "sac"  # a residual SAC without the warm-up


def test_the_composition_is_the_law_plus_the_bounded_correction() -> None:
    law = _law()
    rng = np.random.default_rng(0)
    env = NLGShimmySB3VecEnv(num_envs=64, max_episode_steps=50, seed=1, **KW)
    obs = env.reset()
    for _ in range(20):  # observations of a running episode, some with the ramp in its band
        obs, *_ = env.step(rng.uniform(-1, 1, (64, 1)).astype(np.float32))
    base, _ = law.predict(obs)
    res = ResidualAction(law, 0.3)
    zero, _ = res(obs, np.zeros((64, 1)))
    assert zero.dtype == np.float32 and np.array_equal(zero, base)  # exactly the law
    a = rng.uniform(-3, 3, (64, 1))
    out, _ = res(obs, a)
    want = np.clip(base.astype(np.float64) + 0.3 * np.clip(a, -1, 1), -1, 1).astype(np.float32)
    assert np.array_equal(out, want)
    assert np.all(np.abs(out.astype(np.float64) - base) <= 0.3 + 1e-7) and np.any(out != base)
    single, _ = res(obs[3], a[3])  # one observation: shape (1,)
    assert single.shape == (1,) and single[0] == out[3, 0]
    with pytest.raises(ValueError, match="scale = 0 must be"):
        ResidualAction(law, 0)
    with pytest.raises(TypeError, match="must be a law"):
        ResidualAction(object(), 0.3)  # type: ignore[arg-type]


@pytest.mark.parametrize("spec", [LAW, "clipped_kf"])
def test_the_wrapper_at_zero_correction_is_the_law_bit_for_bit(spec: str) -> None:
    """The training wrapper stepped with zero corrections gives the observations, rewards and
    dones of the same env driven by the law, across episode ends (a stateful law included:
    clipped_kf's Kalman estimate restarts with each episode)."""
    law_a, law_b = _law(spec), _law(spec)
    plain = NLGShimmySB3VecEnv(num_envs=6, max_episode_steps=120, seed=7, **KW)
    wrapped = ResidualVecEnv(NLGShimmySB3VecEnv(num_envs=6, max_episode_steps=120, seed=7, **KW),
                             ResidualAction(law_b, 0.5))
    oa, ob = plain.reset(), wrapped.reset()
    state, start = None, np.ones(6, dtype=bool)
    n_done = 0
    for _ in range(300):
        act, state = law_a.predict(oa, state=state, episode_start=start)
        oa, ra, da, _ = plain.step(act)
        ob, rb, db, _ = wrapped.step(np.zeros((6, 1), np.float32))
        assert np.array_equal(oa, ob) and np.array_equal(ra, rb) and np.array_equal(da, db)
        start, n_done = da, n_done + int(da.sum())
    assert n_done >= 12  # the comparison crossed episode ends


def test_the_training_envs_carry_the_residual() -> None:
    cfg = cfgmod.validate(_raw(scale=0.4), "res")
    venv = build_train_env(cfg, 0)
    eval_env, _ = build_eval_env(cfg, 0)
    for v in (venv, eval_env):
        inner = v
        while not isinstance(inner, ResidualVecEnv):
            inner = inner.venv
        assert inner.residual.scale == 0.4 and inner.residual.law.spec == _law().spec
        assert not hasattr(inner.venv, "venv") or type(inner.venv).__name__ == "DummyVecEnv"  # the raw env
    plain = cfgmod.validate({**_raw(), "shimmy_env": {**_raw()["shimmy_env"], "residual": {}}}, "plain")
    v = build_train_env(plain, 0)
    while hasattr(v, "venv"):
        assert not isinstance(v, ResidualVecEnv)
        v = v.venv


def test_the_model_card_records_the_residual(tmp_path: Path) -> None:
    spec = ResidualSpec(controller=_law().spec, scale=0.3)
    card = ModelCard(algo="ppo", policy="MlpPolicy", env_id="NLGShimmy-v0", env_kwargs=KW, residual=spec)
    assert card.format == RESIDUAL_CARD_FORMAT
    back = ModelCard.read(card.write(tmp_path / "model_card.json"))
    assert back.residual == spec and back.format == RESIDUAL_CARD_FORMAT and back.to_dict() == card.to_dict()
    plain = ModelCard(algo="ppo", policy="MlpPolicy", env_id="NLGShimmy-v0")
    assert plain.format == MODEL_CARD_FORMAT and "residual" not in plain.to_dict()
    d = card.to_dict()
    for edit, match in [({"format": MODEL_CARD_FORMAT}, "with a residual entry"),
                        ({"residual": None}, "without a residual entry"),
                        ({"residual": {"controller": "ramp", "scale": 0.0}}, "residual: scale = 0.0"),
                        ({"residual": {"controller": "", "scale": 0.3}}, "residual: controller"),
                        ({"residual": {"controller": "ramp", "scale": 0.3, "gain": 1}}, "unknown key residual.gain"),
                        ({"residual": [1]}, "residual = \\[1\\] must be null or an object")]:
        with pytest.raises(ModelCardError, match=match):
            ModelCard.from_dict({**copy.deepcopy(d), **edit}, "card")


def _residual_run(tmp_path: Path, name: str, **kw: object) -> Path:
    res = train(_raw(**kw), run_dir=tmp_path / name)
    assert res.status == "completed"
    return res.model_path


def test_an_untrained_residual_policy_evaluates_as_its_law_bit_for_bit(tmp_path: Path) -> None:
    """Zero output layer and the actor frozen throughout (critic warm-up over both rollouts): the
    saved policy, loaded by make_controller through its card, gives every episode of the law on
    a small realistic grid, bit for bit; SB3Controller alone refuses the card."""
    from shimmy_env.evaluation import evaluate
    from shimmy_env.evaluation.grid import named_grid
    from shimmy_env.evaluation.results import EPISODE_COLUMNS

    model = _residual_run(tmp_path, "frozen", critic_env_steps=511)
    card = json.loads(model.with_name("model_card.json").read_text())
    assert card["format"] == RESIDUAL_CARD_FORMAT
    assert card["residual"] == {"controller": _law().spec, "scale": 0.3}
    meta = json.loads(model.with_name("meta.json").read_text())
    assert meta["residual"] == {"controller": LAW, "scale": 0.3, "critic_env_steps": 511}
    again = cfgmod.load(model.with_name("config.yaml"))  # what --resume reads back
    assert again.settings.residual == cfgmod.validate(_raw(critic_env_steps=511), "res").settings.residual
    ctrl = make_controller(str(model))
    assert isinstance(ctrl, SB3Controller) and ctrl.residual is not None and ctrl.residual.scale == 0.3
    with pytest.raises(ValueError, match="is a residual policy"):
        SB3Controller(model)
    from shimmy_env.policies import load_sb3

    with pytest.raises(ValueError, match="is a residual policy"):  # plain SB3 would run the correction alone
        load_sb3(model.parent)
    with pytest.raises(ValueError, match="is not the model card's"):
        SB3Controller(model, residual_law=_law("ramp:deadband=0.02,saturation=0.035"))
    grid = named_grid("tuning", env=REALISTIC_ENV_ID, speeds_kmh=(60.0, 200.0, 290.0),
                      free_plays_rad=(5e-4, 5e-3), n_initial_conditions=2, t_end_s=1.0, passive_sweep=(200.0,))
    out = evaluate({"residual": ctrl, "law": _law()}, grid, traces=False)
    ep = out.episodes
    r, law = ep.select("residual"), ep.select("law")
    assert len(r) == len(law) == 12
    compared = [k for k in EPISODE_COLUMNS if k not in ("controller", "spec")]
    for col in compared:  # every metric of every episode
        if r[col].dtype.kind == "f":
            assert np.array_equal(r[col], law[col], equal_nan=True), col
        else:
            assert np.array_equal(r[col], law[col]), col
    assert {"effort", "hub_accel_peak_g", "lco_free", "energy_J"} <= set(compared)
    assert float(np.std(law["mean_c_sh"])) > 0  # the law acts differently across the grid
    assert out.summaries["residual"].mean_effort == out.summaries["law"].mean_effort


def test_a_trained_residual_stays_within_its_bound_of_the_law(tmp_path: Path) -> None:
    """After PPO updates the correction is no longer zero, and never beyond the scale."""
    model = _residual_run(tmp_path, "trained", scale=0.2)
    ctrl = make_controller(str(model))
    law = _law()
    env = NLGShimmySB3VecEnv(num_envs=32, max_episode_steps=100, seed=3, **KW)
    obs, state, start = env.reset(), None, np.ones(32, dtype=bool)
    diffs = []
    for _ in range(60):
        act, state = ctrl.predict(obs, state=state, episode_start=start)
        base, _ = law.predict(obs)
        diffs.append(act.astype(np.float64) - base)
        obs, _, start, _ = env.step(act)
    d = np.abs(np.concatenate(diffs))
    assert d.max() <= 0.2 + 1e-6 and d.max() > 0.0


def test_zero_action_output_makes_the_deterministic_action_zero() -> None:
    from stable_baselines3 import PPO, SAC, TD3

    env = NLGShimmySB3VecEnv(num_envs=2, max_episode_steps=50, seed=0, **KW)
    obs = np.random.default_rng(1).normal(size=(16, env.observation_space.shape[0])).astype(np.float32)
    for cls in (PPO, SAC, TD3):
        kw = {"n_steps": 8, "batch_size": 16} if cls is PPO else {"buffer_size": 100}
        model = cls("MlpPolicy", env, seed=0, device="cpu", **kw)
        assert np.any(model.predict(obs, deterministic=True)[0] != 0.0)
        zero_action_output(model)
        assert np.array_equal(model.predict(obs, deterministic=True)[0], np.zeros((16, 1), np.float32)), cls
        if hasattr(model, "actor_target"):
            t = model.actor_target.mu
            last = [m for m in (t if hasattr(t, "__iter__") else [t]) if hasattr(m, "weight")][-1]
            assert float(last.weight.detach().abs().sum()) == 0.0
