"""The per-step cost signals (Safety-Gymnasium style ``info["cost"]`` and ``info["cost_<name>"]``)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import shimmy_env  # noqa: F401
from shimmy_env.envs import EnvConfig, NLGShimmyVectorEnv
from shimmy_env.envs import layout as L
from shimmy_env.envs.config import THETA_REF_FLOOR


def _episode(env: Any, action: float, n: int) -> list[tuple[float, bool, dict[str, Any]]]:
    out = []
    for _ in range(n):
        _, r, term, _, info = env.step(np.array([action], np.float32))
        out.append((r, term, info))
        if term:
            break
    return out


def test_cost_keys_follow_the_layout() -> None:
    assert L.COST_KEYS == ("cost_contact", "cost_hub_accel_excess")
    assert L.INFO_KEYS[-3:] == ("cost", *L.COST_KEYS)
    env = gym.make("NLGShimmy-v0")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(1, np.float32))
    assert {"cost", *L.COST_KEYS} <= set(info) and "cost" not in info["reward_terms"]
    assert info["cost"] == sum(info[k] for k in L.COST_KEYS)


@pytest.mark.parametrize("limit", [0.4, 0.05])
def test_cost_terms_by_hand_on_a_limit_cycle(limit: float) -> None:
    """An undamped gear at 200 km/h runs into its limit cycle: every step's terms equal the
    formulas of layout.COST_TERMS on the step's own info values."""
    fp = 5e-4
    env = gym.make("NLGShimmy-v0", cost_hub_accel_limit_g=limit)
    env.reset(seed=1, options={"speed_kmh": 200.0, "free_play_rad": fp, "ic_scale": 0.01})
    steps = _episode(env, -1.0, 800)
    ref = max(fp, THETA_REF_FLOOR)
    contact = [float(i["theta_absmax_rad"] > ref) for _, _, i in steps]
    for (_, _, info), c in zip(steps, contact):
        assert info["cost_contact"] == c
        hub = min(max(info["hub_accel_absmax_g"] / limit - 1.0, 0.0), 1.0)
        assert info["cost_hub_accel_excess"] == pytest.approx(hub, abs=1e-12)
        assert info["cost"] == info["cost_contact"] + info["cost_hub_accel_excess"]
    # the episode meets both: no contact at the start (inside the gap), the limit cycle at the
    # stops most of the time at the end (it crosses the gap twice a cycle)
    assert len(steps) == 800 and contact[0] == 0.0 and np.mean(contact[-100:]) > 0.5
    assert sum(i["cost_hub_accel_excess"] for _, _, i in steps) > 0.0


def test_no_motion_costs_nothing_and_failure_costs_both() -> None:
    env = gym.make("NLGShimmy-v0")
    env.reset(seed=0, options={"initial_state": [0.0] * 5, "speed_kmh": 100.0})
    for _, _, info in _episode(env, 0.0, 20):
        assert (info["cost"], info["cost_contact"], info["cost_hub_accel_excess"]) == (0.0, 0.0, 0.0)
    # above the critical speed with no damping the gear diverges: the failing step costs 1 + 1
    env.reset(seed=0, options={"speed_kmh": 300.0, "free_play_rad": 1e-3, "ic_scale": 5.0})
    steps = _episode(env, -1.0, 1000)
    _, term, info = steps[-1]
    assert term and info["failed"] == 1.0
    assert (info["cost_contact"], info["cost_hub_accel_excess"], info["cost"]) == (1.0, 1.0, 2.0)


def test_costs_do_not_change_rewards_or_observations() -> None:
    """The cost limit changes only the costs: observations, rewards and the other infos stay bit-identical."""
    runs = []
    for limit in (0.4, 0.02):
        env = gym.make("NLGShimmyRealistic-v0", cost_hub_accel_limit_g=limit)
        obs0, _ = env.reset(seed=3)
        rng = np.random.default_rng(0)
        rec = [obs0.tobytes()]
        costs = []
        for _ in range(300):
            obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            rec.append((obs.tobytes(), r, term, trunc, repr({k: v for k, v in info.items() if "cost" not in k})))
            costs.append(info["cost_hub_accel_excess"])
        runs.append((rec, costs))
    assert runs[0][0] == runs[1][0]
    assert sum(runs[1][1]) > sum(runs[0][1])


def test_vector_and_sb3_adapters_give_the_same_costs() -> None:
    pytest.importorskip("stable_baselines3")
    from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv

    n, acts = 3, np.random.default_rng(2).uniform(-1, 1, (200, 3, 1)).astype(np.float32)
    singles = []
    for i in range(n):
        env = gym.make("NLGShimmyRealistic-v0", max_episode_steps=1000)
        env.reset(seed=10 + i)
        singles.append([env.step(a)[4] for a in acts[:, i]])
    venv = gym.make_vec("NLGShimmyRealistic-v0", num_envs=n, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, NLGShimmyVectorEnv)
    venv.reset(seed=10)
    sb3 = NLGShimmySB3VecEnv(n, seed=10, step_info=True, config=venv.unwrapped.config)
    sb3.reset()
    for k, a in enumerate(acts):
        *_, vinfo = venv.step(a)
        *_, sinfos = sb3.step(a)
        for i in range(n):
            for key in ("cost", *L.COST_KEYS):
                assert vinfo[key][i] == singles[i][k][key] == sinfos[i][key]
                assert vinfo["_" + key].all()


def test_cost_limit_is_validated() -> None:
    assert EnvConfig(cost_hub_accel_limit_g=0.25).config_vector()[L.C_COST_ALIM] == 0.25
    assert EnvConfig().cost_hub_accel_limit_g == 0.4
    for bad in (0.0, -1.0, float("nan"), 1e3, "0.4"):
        with pytest.raises(ValueError, match="cost_hub_accel_limit_g"):
            EnvConfig(cost_hub_accel_limit_g=bad)
