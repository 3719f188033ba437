"""The privileged planner ``mpc_oracle`` (shimmy_env.control.mpc)."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest

import shimmy_env  # noqa: F401
from shimmy_env.control import make_controller
from shimmy_env.control.mpc import MPCOracle
from shimmy_env.evaluation import EvalGrid, evaluate

SMALL = "mpc_oracle:horizon=30,samples=16,iterations=2,replan=5,block=5"


def test_spec_round_trip_and_validation() -> None:
    c = make_controller(SMALL)
    assert isinstance(c, MPCOracle) and (c.horizon, c.samples, c.block) == (30, 16, 5)
    assert make_controller(c.spec).spec == c.spec
    for bad in ("mpc_oracle:horizon=0", "mpc_oracle:samples=2.5", "mpc_oracle:replan=101",
                "mpc_oracle:w_contact=-1"):
        with pytest.raises(ValueError, match="mpc_oracle"):
            make_controller(bad)
    with pytest.raises(RuntimeError, match="attach_env"):
        c.predict(np.zeros((1, 7), np.float32))
    clone = pickle.loads(pickle.dumps(c))  # picklable (Ray workers): without an attached env
    assert clone.spec == c.spec and clone._core is None


def test_plans_on_the_true_state_in_a_single_env_loop() -> None:
    """In a loop of one's own: attach after reset; the planner acts on the env's state (its
    first action from a state inside the gap, with nothing to avoid, is not full damping)."""
    env = gym.make("NLGShimmy-v0")
    obs, _ = env.reset(seed=0, options={"speed_kmh": 120.0, "free_play_rad": 1e-3, "ic_scale": 0.05})
    ctrl = make_controller(SMALL, env)
    ctrl.attach_env(env.unwrapped.core, [0])
    acts = []
    for k in range(40):
        a, _ = ctrl.predict(obs, episode_start=np.array([k == 0]))
        assert a.shape == (1,) and -1.0 <= a[0] <= 1.0
        acts.append(float(a[0]))
        obs, _, term, _, _ = env.step(a)
        assert not term
    assert min(acts) < 1.0


def test_damps_a_limit_cycle_at_one_speed() -> None:
    """At 200 km/h with a 5e-4 rad free play the undamped gear's limit cycle is at the stops on
    most steps; the planner keeps the wheel off the stops with less effort than passive C_max,
    deterministically."""
    grid = EvalGrid(speeds_kmh=(200.0,), free_plays_rad=(5e-4,), ic_scales=(1.0,), t_end_s=1.5,
                    passive_sweep=(0.0, 200.0))
    r = evaluate([SMALL, "passive:0"], grid, traces=False)
    mpc, p0 = r.episodes.select(SMALL), r.episodes.select("passive:0")
    assert not p0["lco_free"][0] and mpc["lco_free"][0] and not mpc["terminated"][0]
    assert p0["cost_contact"][0] > 400.0 and mpc["cost_contact"][0] < 0.1 * p0["cost_contact"][0]
    assert 0.0 < r.summaries[SMALL].mean_effort < 0.9
    again = evaluate([SMALL], grid, traces=False)
    assert again.episodes.select(SMALL)["effort"][0] == mpc["effort"][0]


def test_plans_on_the_nominal_model_without_the_future_track() -> None:
    """The planning copies have the env's configuration without the runway track and impulses
    (the planner does not know the future track); the state it copies is the env's true one."""
    import dataclasses

    env = gym.make("NLGShimmyRealistic-v0")
    env.reset(seed=2)
    core = env.unwrapped.core
    ctrl = make_controller(SMALL, env)
    ctrl.attach_env(core, [0])
    plan_cfg = ctrl._plan_core.config
    assert core.config.track_rms_m > 0.0 and plan_cfg.track_rms_m == 0.0 and plan_cfg.disturbance_rate_hz == 0.0
    assert plan_cfg == dataclasses.replace(core.config, track_rms_m=0.0, disturbance_rate_hz=0.0)
    with pytest.raises(ValueError, match="attached to 1 envs"):
        ctrl.predict(np.zeros((2, 5), np.float32))


def test_issue_interface_prints_the_planner_row(tmp_path, capsys) -> None:
    """Issue 25's interface: ``shimmy-env evaluate --env NLGShimmyRealistic-v0 --controllers
    ...,mpc_oracle:... --speeds LIST --free-play LIST --json`` prints per controller the
    suppression rate, mean effort, rms and steady-peak hub acceleration and the mean episode
    cost (the sum of its two terms), the planner's row under the spec it was given."""
    import json
    import math

    from shimmy_env.cli.evaluate import main

    ramp = "ramp:deadband=0.0175,saturation=0.0325"
    argv = ["--env", "NLGShimmyRealistic-v0", "--controllers", f"{ramp},{SMALL}", "--speeds", "200,285",
            "--free-play", "1e-3", "--initial-conditions", "1", "--t-end", "1", "--passive-sweep", "200", "--json",
            "--no-plots", "--no-traces", "--no-progress", "--out", str(tmp_path)]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)["controllers"]
    assert set(d) == {ramp, SMALL}
    for c in d.values():
        assert c["n_episodes"] == 2
        for key in ("suppression_rate", "mean_effort", "rms_hub_accel_g", "peak_hub_accel_g", "cost"):
            assert isinstance(c[key], float) and math.isfinite(c[key]), key
        assert set(c["cost_terms"]) == {"cost_contact", "cost_hub_accel_excess"}
        assert c["cost"] == pytest.approx(sum(c["cost_terms"].values()), rel=1e-12)
    assert d[SMALL]["spec"] == make_controller(SMALL).spec
    assert d[SMALL]["mean_effort"] != d[ramp]["mean_effort"]
