"""Constrained RL with Lagrange multipliers (the config's ``shimmy_env.constrained``,
``shimmy_env.train.constrained`` / ``shimmy_env.train.lagrangian``): the strict config, the
priced reward, the multipliers' updates against their limits, and their state across a resume."""

from __future__ import annotations

import copy
import csv
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from shimmy_env import REALISTIC_ENV_ID  # noqa: E402
from shimmy_env.envs.realistic import preset_kwargs  # noqa: E402
from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv  # noqa: E402
from shimmy_env.train import config as cfgmod  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.config import ConfigError  # noqa: E402
from shimmy_env.train.constrained import CSV_FILE, STATE_ATTR, update_lambdas  # noqa: E402
from shimmy_env.train.envs import build_eval_env, build_train_env  # noqa: E402
from shimmy_env.train.lagrangian import LagrangianVecEnv, find_wrapper  # noqa: E402
from tests.train.tiny_config import tiny_realistic_raw  # noqa: E402

NAMES = ("cost_contact", "cost_hub_accel_excess")


def _raw(n_timesteps: int = 512, **block: object) -> dict:
    """The packaged ppo_realistic config as a tiny constrained run (no imitation warm start)."""
    raw = tiny_realistic_raw(n_timesteps)
    raw["shimmy_env"].pop("pretrain")
    raw["shimmy_env"]["constrained"] = {"costs": {"cost_contact": {"limit": 0.0},
                                                  "cost_hub_accel_excess": {"limit": 1.0}},
                                        "lr_lambda": 10.0, "lambda_init": 0.5, "lambda_max": 50.0, **block}
    return raw


def _rows(run: Path) -> list[dict[str, float]]:
    with (run / CSV_FILE).open() as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def test_constrained_config_is_strict() -> None:
    cfg = cfgmod.validate(_raw(), "c")
    con = cfg.settings.constrained
    assert con is not None and con.names == NAMES and list(con.limits) == [0.0, 1.0]
    assert (con.lr_lambda, con.lambda_init, con.lambda_max) == (10.0, 0.5, 50.0)
    for name in ("ppo", "ppo_realistic", "sac", "td3"):
        assert cfgmod.load(name).settings.constrained is None  # off by default
    again = cfgmod.validate(cfg.to_dict(), "again")  # the run directory's config.yaml reads back
    assert again.settings.constrained == con
    bad_cases = [
        ({"gain": 1.0}, "unknown key shimmy_env.constrained.gain"),
        ({"costs": {"cost_contact": {"limit": -0.1}}}, "shimmy_env.constrained.costs.cost_contact.limit = -0.1 "
                                                       "is out of range: must be >= 0"),
        ({"costs": {"cost_speed": {"limit": 0.1}}}, "unknown cost shimmy_env.constrained.costs.cost_speed"),
        ({"costs": {"cost_contact": {"limit": 0.1, "lambda": 2.0}}},
         "unknown key shimmy_env.constrained.costs.cost_contact.lambda"),
        ({"costs": {"cost_contact": 0.1}}, "costs.cost_contact must be \\{limit: L\\}"),
        ({"costs": {}}, "costs must be a non-empty mapping"),
        ({"costs": {"cost_contact": {"limit": 1.5}}},
         "costs.cost_contact.limit = 1.5 per step is out of range: must be in \\[0, 1\\]"),
        ({"costs": {"cost": {"limit": 0.1}, "cost_contact": {"limit": 0.1}}}, "price it or its terms, not both"),
        ({"costs": {"cost_contact": {"limit": "1e-3"}}}, "write 1.0e\\+5"),
        ({"lr_lambda": 0.0}, "lr_lambda = 0.0 per unit of rate is out of range: must be > 0"),
        ({"lambda_max": -1.0}, "lambda_max = -1.0 is out of range: must be >= 0"),
        ({"lambda_init": 60.0}, "lambda_init = 60.0 per unit of cost is out of range: must be in \\[0, 50\\]"),
    ]
    for block, match in bad_cases:
        with pytest.raises(ConfigError, match=match) as e:
            cfgmod.validate(_raw(**block), "c")
        assert "\n" not in str(e.value) and str(e.value).startswith("c: ")  # one line, naming the file
    raw = _raw()
    raw["shimmy_env"]["constrained"] = [1.0]
    with pytest.raises(ConfigError, match="shimmy_env.constrained must be a mapping"):
        cfgmod.validate(raw, "c")
    raw = _raw()
    raw["shimmy_env"]["algo"] = "sac"
    for k in ("n_steps", "batch_size", "n_epochs", "gae_lambda", "clip_range", "ent_coef"):
        raw["NLGShimmy-v0"].pop(k)
    with pytest.raises(ConfigError, match="constrained is for on-policy algorithms"):
        cfgmod.validate(raw, "c")


def test_update_rises_above_the_limit_and_falls_to_zero_below() -> None:
    con = cfgmod.validate(_raw(lr_lambda=2.0, lambda_init=0.0, lambda_max=3.0), "c").settings.constrained
    assert con is not None
    lam = np.array([1.0, 1.0])
    up = update_lambdas(lam, np.array([0.25, 0.5]), con)  # limits 0 and 1: above, below
    assert up[0] == 1.0 + 2.0 * 0.25 and up[1] == 1.0 + 2.0 * (0.5 - 1.0)
    for _ in range(10):
        lam = update_lambdas(lam, np.array([0.25, 0.5]), con)
    assert list(lam) == [3.0, 0.0]  # clipped to [0, lambda_max]


def test_priced_reward_is_reward_minus_lambda_costs() -> None:
    kw = {**preset_kwargs(REALISTIC_ENV_ID), "max_episode_steps": 50}
    plain = NLGShimmySB3VecEnv(num_envs=3, seed=7, step_info=True, **kw)
    # priced reads the costs as arrays (step_values); plain's step infos are the oracle
    priced = LagrangianVecEnv(NLGShimmySB3VecEnv(num_envs=3, seed=7, **kw), NAMES, [0.7, 3.1])
    lam = np.array([0.7, 3.1])
    assert np.array_equal(plain.reset(), priced.reset())
    rng = np.random.default_rng(0)
    total, steps, any_cost = np.zeros(2), 0, False
    for _ in range(120):  # past two episode ends (autoreset)
        a = rng.uniform(-1.0, 1.0, (3, 1)).astype(np.float32)
        o1, r1, d1, i1 = plain.step(a)
        o2, r2, d2, i2 = priced.step(a)
        costs = np.array([[i[k] for k in NAMES] for i in i1])
        any_cost |= bool(costs.any())
        assert np.array_equal(o1, o2) and np.array_equal(d1, d2) and r2.dtype == r1.dtype
        assert np.array_equal(r2, (r1.astype(np.float64) - costs @ lam).astype(r1.dtype))
        total += costs.sum(axis=0)
        steps += 3
    assert any_cost  # the run did price something
    sums, n = priced.pop_sums()
    assert n == steps and np.array_equal(sums, total)
    assert priced.pop_sums()[1] == 0  # reset by the read
    with pytest.raises(KeyError, match="cost_contact"):  # a VecEnv whose infos lack the costs
        from stable_baselines3.common.vec_env import DummyVecEnv

        bare = LagrangianVecEnv(DummyVecEnv([lambda: gym.make("CartPole-v1")] * 2), NAMES, [1.0, 1.0])
        bare.reset()
        bare.step(np.zeros(2, dtype=np.int64))
    unknown = LagrangianVecEnv(NLGShimmySB3VecEnv(num_envs=2, seed=1, **kw), ("cost_nothing",), [1.0])
    unknown.reset()
    with pytest.raises(KeyError, match="cost_nothing"):
        unknown.step(np.zeros((2, 1), np.float32))


def test_train_env_stack() -> None:
    con = build_train_env(cfgmod.validate(_raw(), "c"), 0)
    w = find_wrapper(con)
    assert w is not None and w.names == NAMES and list(w.lambdas) == [0.5, 0.5]
    assert type(w.venv).__name__ == "VecMonitor"  # the monitor below keeps the env's own reward
    assert not w.venv.venv.step_info and w._step_values is not None  # costs as arrays, no info dicts
    raw = _raw()
    raw["shimmy_env"].pop("constrained")
    plain = build_train_env(cfgmod.validate(raw, "c"), 0)
    assert find_wrapper(plain) is None and not plain.venv.venv.step_info  # without the block: as before
    ev, _ = build_eval_env(cfgmod.validate(_raw(), "c"), 0)
    w = find_wrapper(ev)
    assert w is not None and not w.lambdas.any()  # the validation reward stays the env's own
    depth = [type(v).__name__ for v in (con, con.venv, con.venv.venv)]
    assert depth == [type(v).__name__ for v in (ev, ev.venv, ev.venv.venv)]  # SB3's normalisation sync


def test_multipliers_follow_their_limits_and_survive_a_resume(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    raw = _raw(512)
    raw["shimmy_env"]["eval"] = {"freq": 256, "speeds_kmh": [100.0], "free_plays_rad": [1.0e-3], "ic_scales": [1.0]}
    con = cfgmod.validate(raw, "c").settings.constrained
    assert con is not None
    first = train(copy.deepcopy(raw), run_dir=tmp_path / "run", progress_bar=False)
    assert (first.run_dir / "eval" / "evaluations.npz").is_file()  # the validation env synced and ran
    rows = _rows(first.run_dir)
    assert len(rows) == 2  # 512 env-steps of 4 envs x 64-step rollouts
    prev = np.array([0.5, 0.5])
    for r in rows:  # each row is one exact update step of the rates it logged
        rates = np.array([r["rate_cost_contact"], r["rate_cost_hub_accel_excess"]])
        lam = np.array([r["lambda_cost_contact"], r["lambda_cost_hub_accel_excess"]])
        assert np.array_equal(lam, update_lambdas(prev, rates, con))
        prev = lam
    assert rows[0]["rate_cost_contact"] > 0 and rows[-1]["lambda_cost_contact"] > 0.5  # above its limit 0: up
    assert rows[0]["lambda_cost_hub_accel_excess"] == 0.0  # below its limit 1: down to 0
    model = PPO.load(str(first.run_dir / "model.zip"), device="cpu")  # plain SB3 reads the state back
    saved = getattr(model, STATE_ATTR)
    assert saved["lambdas"] == dict(zip(NAMES, prev.tolist())) and saved["updates"] == 2
    meta = json.loads((first.run_dir / "meta.json").read_text())
    assert meta["constrained"] == saved
    resumed = train(resume=first.run_dir, n_timesteps=1024, progress_bar=False)
    rows2 = _rows(resumed.run_dir)
    assert len(rows2) == 4 and rows2[:2] == rows
    # the first update after the resume starts from the saved multipliers and window
    window = [*saved["window"]][-(math.ceil(200 / 64) - 1):]
    state = json.loads((resumed.run_dir / "meta.json").read_text())["constrained"]
    assert state["updates"] == 4 and state["window"][:len(window)] == window
    rates = np.array([rows2[2]["rate_cost_contact"], rows2[2]["rate_cost_hub_accel_excess"]])
    lam = np.array([rows2[2]["lambda_cost_contact"], rows2[2]["lambda_cost_hub_accel_excess"]])
    assert np.array_equal(lam, update_lambdas(prev, rates, con))
    h = np.array(state["window"][:3])
    assert np.array_equal(rates, h[:, :2].sum(axis=0) / h[:, 2].sum())
    from shimmy_env.control import make_controller

    assert make_controller(str(resumed.run_dir / "model.zip")) is not None  # the card loads as any policy
