"""Tests of the single environment NLGShimmy-v0 (GitHub issue 3)."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings
from dataclasses import FrozenInstanceError, replace

import gymnasium as gym
import numpy as np
import pytest

import shimmy_env
from shimmy_env.envs import INFO_KEYS, REWARD_TERM_KEYS, NLGShimmyEnv, ResetFocus, RewardWeights
from shimmy_env.physics import KMH, NLGParams, simulate

# Warnings tolerated by the env checkers (everything else is an error): none are
# needed at present.  Add (category, message regex, justification) entries if a future
# Gymnasium / SB3 version warns about something that is intended here.
CHECKER_WARNING_ALLOWLIST: list[tuple[type[Warning], str, str]] = []

PAPER = {"speed_kmh": 150.0, "free_play_rad": 5e-4, "ic_scale": 1.0}


def _strict_warnings() -> None:
    warnings.simplefilter("error")
    for cat, msg, _why in CHECKER_WARNING_ALLOWLIST:
        warnings.filterwarnings("ignore", message=msg, category=cat)


def make(**kwargs: object) -> NLGShimmyEnv:
    return gym.make("NLGShimmy-v0", **kwargs).unwrapped  # type: ignore[return-value]


def rollout(env: gym.Env, seed: int, n: int, actions: np.ndarray | None = None,
            options: dict | None = None) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    obs, _ = env.reset(seed=seed, options=options)
    O, R, I = [obs], [], []
    for k in range(n):
        a = actions[k] if actions is not None else np.array([0.3 * math.sin(0.05 * k)], dtype=np.float32)
        obs, r, term, trunc, info = env.step(a)
        O.append(obs)
        R.append(r)
        I.append(info)
        if term or trunc:
            break
    return np.array(O), np.array(R), I


# ---------------------------------------------------------------------------- registration
def test_registration_and_spec() -> None:
    env = gym.make("NLGShimmy-v0")
    assert isinstance(env.unwrapped, NLGShimmyEnv)
    assert env.spec is not None and env.spec.max_episode_steps == 1000
    assert env.spec.vector_entry_point == "shimmy_env.envs.vector:NLGShimmyVectorEnv"
    assert shimmy_env.ENV_ID == "NLGShimmy-v0"


def test_make_with_module_prefix_without_import() -> None:
    code = ("import gymnasium as gym, sys; e = gym.make('shimmy_env:NLGShimmy-v0'); "
            "o, _ = e.reset(seed=0); print(type(e.unwrapped).__name__, o.shape)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "NLGShimmyEnv (7,)" in res.stdout


# ---------------------------------------------------------------------------- checkers
@pytest.mark.parametrize("kwargs", [{}, {"observation_mode": "sensor", "sensor_noise": {"theta_rad": 1e-5}},
                                    {"render_mode": "rgb_array", "actuator_tau_s": 0.01}])
def test_gymnasium_env_checker(kwargs: dict) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make("NLGShimmy-v0", **kwargs)
    with warnings.catch_warnings():
        _strict_warnings()
        check_env(env.unwrapped)


def test_sb3_env_checker() -> None:
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    from stable_baselines3.common.env_checker import check_env

    env = gym.make("NLGShimmy-v0")
    with warnings.catch_warnings():
        _strict_warnings()
        check_env(env, warn=True)


# ---------------------------------------------------------------------------- seeding
def test_same_seed_same_rollout_different_seed_different() -> None:
    env = gym.make("NLGShimmy-v0", disturbance_rate_hz=50.0, observation_mode="sensor",
                   sensor_noise={"hub_accel_g": 0.01})
    o1, r1, i1 = rollout(env, 7, 200)
    o2, r2, i2 = rollout(env, 7, 200)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert i1 == i2
    o3, r3, _ = rollout(env, 8, 200)
    assert o3.shape != o1.shape or not np.array_equal(o1, o3)
    assert not np.array_equal(r1[: len(r3)], r3[: len(r1)])


def test_reset_without_seed_continues_the_generator() -> None:
    env = make()
    env.reset(seed=1)
    a = env.reset()[1]
    b = env.reset()[1]
    assert a != b
    env.reset(seed=1)
    assert env.reset()[1] == a


# ---------------------------------------------------------------------------- the env adds no physics
def test_constant_action_reproduces_simulate() -> None:
    env = make()
    env.reset(seed=0, options=PAPER)
    a = env.action_for(50.0)
    assert a.dtype == np.float32 and float(a[0]) == -0.5
    n = 400
    states, obs = [], []
    for _ in range(n):
        o, _, term, _, info = env.step(a)
        assert not term and info["C_Sh"] == 50.0
        states.append(env.state)
        obs.append(o)
    p = NLGParams(theta_fp=5e-4)
    res = simulate(p, 150 * KMH, n * env.control_period_s, C_Sh=50.0, dt=env.substep_s,
                   hold_s=env.control_period_s)
    ref = res.state[env.n_sub::env.n_sub][:n]
    X = np.array(states)
    scale = np.max(np.abs(ref), axis=0)
    assert np.max(np.abs(X - ref) / scale) < 1e-12
    # and the observation is that state, encoded
    dec = env.codec.decode(np.array(obs), "state")
    for j, name in enumerate(("y", "theta", "y_dot", "theta_dot", "Delta")):
        np.testing.assert_allclose(dec[name], ref[:, j], rtol=2e-6, atol=1e-12 * scale[j])
    np.testing.assert_allclose(dec["V"], 150 * KMH, rtol=1e-6)
    np.testing.assert_allclose(dec["C_Sh"], 50.0, rtol=1e-6)


def test_substep_rule() -> None:
    env = make()
    p = NLGParams()
    h_paper = 0.01 / p.omega_s
    assert env.n_sub == math.ceil(2e-3 / h_paper) == 32
    assert env.substep_s == pytest.approx(2e-3 / 32) and env.substep_s <= h_paper
    env5 = make(control_period_s=5e-3, dtau=0.005)
    assert env5.n_sub == math.ceil(5e-3 / (0.005 / p.omega_s))


def _theta_tail(c_sh: float, n: int = 1000, tail: int = 250) -> float:
    env = make()
    env.reset(seed=0, options=PAPER)
    a = env.action_for(c_sh)
    th = []
    for _ in range(n):
        _, _, term, _, info = env.step(a)
        assert not term
        th.append(info["theta_absmax_rad"])
    return max(th[-tail:]) / 5e-4


def test_max_damping_suppresses_and_baseline_leaves_limit_cycle() -> None:
    # C_max at 150 km/h, theta_fp = 5e-4: the wheel settles well inside the gap ...
    assert _theta_tail(200.0) < 0.25
    # ... while the paper's C_Sh = 50 leaves the small limit cycle (theta ~ 1.1 theta_fp)
    lco = _theta_tail(50.0)
    assert 1.0 < lco < 1.3


# ---------------------------------------------------------------------------- action
def test_action_mapping_clipping_and_non_finite() -> None:
    env = make(c_min=20.0, c_max=180.0)
    env.reset(seed=0)
    for a, c in ((-1.0, 20.0), (1.0, 180.0), (0.0, 100.0), (3.0, 180.0), (-7.5, 20.0)):
        _, _, _, _, info = env.step(np.array([a], dtype=np.float32))
        assert info["C_Sh"] == pytest.approx(c) and info["C_Sh_command"] == pytest.approx(c)
        assert env.c_sh == pytest.approx(c)
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(ValueError, match="not finite"):
            env.step(np.array([bad], dtype=np.float32))
    with pytest.raises(ValueError, match="expected 1"):
        env.step(np.zeros(2, dtype=np.float32))
    # python floats / lists / float64 work too
    env.step([0.5])
    env.step(np.array([0.5]))
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)


def test_actuator_lag_and_rate_limit() -> None:
    T, tau = 2e-3, 0.01
    env = make(actuator_tau_s=tau)
    env.reset(seed=0)
    alpha = 1.0 - math.exp(-T / tau)
    c = 0.0
    for _ in range(5):
        _, _, _, _, info = env.step(np.array([1.0], dtype=np.float32))
        c += alpha * (200.0 - c)
        assert info["C_Sh"] == pytest.approx(c) and info["C_Sh_command"] == 200.0
    env = make(rate_limit=5000.0)  # 10 N m s/rad per 2 ms step
    env.reset(seed=0)
    cs = [env.step(np.array([1.0], dtype=np.float32))[4]["C_Sh"] for _ in range(25)]
    np.testing.assert_allclose(cs[:20], 10.0 * np.arange(1, 21))
    assert cs[-1] == 200.0
    assert all(c >= 0 for c in cs)


# ---------------------------------------------------------------------------- observation
def test_observation_scaling_keeps_small_angles_visible() -> None:
    env = make()
    env.reset(seed=0)
    levels = []
    for th in (1e-5, 1e-4, 1e-3, 1e-2, 1e-1):
        env.reset(seed=0, options={"initial_state": [0.0, th, 0.0, 0.0, 0.0]})
        o = env.core.reset_observations()[0]
        levels.append(o[1])
    levels = np.array(levels)
    assert np.all(np.diff(levels) > 0.1)  # each decade moves the observation by > 0.1
    assert 0.15 < levels[0] and levels[-1] < 0.95
    dec = env.codec.decode(env.core.reset_observations()[0], "state")
    assert dec["theta"] == pytest.approx(1e-1, rel=1e-6)


def test_observation_space_and_free_play_not_observed() -> None:
    env = make()
    sp = env.observation_space
    assert sp.dtype == np.float32 and sp.shape == (7,)
    assert np.all(np.isfinite(sp.low)) and np.all(np.isfinite(sp.high))
    o1, _ = env.reset(seed=3, options={"free_play_rad": 1e-3, "initial_state": [0, 0, 0, 0, 0]})
    o2, _ = env.reset(seed=3, options={"free_play_rad": 5e-3, "initial_state": [0, 0, 0, 0, 0]})
    np.testing.assert_array_equal(o1, o2)  # nothing in the observation reveals theta_fp
    assert env.free_play_rad == 5e-3 and env.params.theta_fp == 5e-3


def test_sensor_mode() -> None:
    env = make(observation_mode="sensor")
    assert env.observation_space.shape == (5,)
    o, _ = env.reset(seed=0, options=PAPER)
    for _ in range(50):
        o, _, _, _, info = env.step(env.action_for(50.0))
    dec = env.codec.decode(o, "sensor")
    assert set(dec) == {"hub_accel", "theta", "theta_dot", "V", "C_Sh"}
    x = env.state
    assert dec["theta"] == pytest.approx(x[1], rel=1e-5)
    assert dec["theta_dot"] == pytest.approx(x[3], rel=1e-5)
    assert abs(dec["hub_accel"]) <= info["hub_accel_absmax_g"] * 9.80665 * (1 + 1e-5)
    noisy = make(observation_mode="sensor", sensor_noise={"theta_rad": 1e-4})
    o2, _ = noisy.reset(seed=0, options=PAPER)
    for _ in range(50):
        o2, *_ = noisy.step(noisy.action_for(50.0))
    assert noisy.state[1] == x[1]  # noise does not touch the physics
    assert abs(noisy.codec.decode(o2, "sensor")["theta"] - x[1]) > 1e-7


# ---------------------------------------------------------------------------- reward and info
def test_reward_terms_info_and_bounds() -> None:
    w = RewardWeights(oscillation=1.0, acceleration=0.5, effort=0.3)
    env = make(reward=w)
    _, R, infos = rollout(env, 11, 300)
    for r, info in zip(R, infos):
        assert set(info) == set(INFO_KEYS) | {"reward_terms"}
        assert set(info["reward_terms"]) == set(REWARD_TERM_KEYS)
        assert sum(info["reward_terms"].values()) == pytest.approx(r, abs=1e-12)
        assert -w.total - 1e-12 <= r <= 0.0
        assert info["damper_power"] >= 0.0 and info["C_Sh"] >= 0.0
        assert info["reward_terms"]["effort"] == pytest.approx(-0.3 * info["C_Sh"] / 200.0)
    env.reset(seed=4)
    for _ in range(20):
        info = env.step(np.array([0.4], dtype=np.float32))[4]
        assert info["damper_moment"] == pytest.approx(info["C_Sh"] * env.state[3], rel=1e-12)
    assert info["damper_moment"] != 0.0
    # the oscillation term is zero inside a quarter of the gap and grows beyond
    env = make()
    env.reset(seed=0, options={**PAPER, "initial_state": [0, 1e-4, 0, 0, 0]})  # 0.2 theta_fp
    info = env.step(env.action_for(0.0))[4]
    assert info["theta_absmax_rel"] < 0.25 and info["reward_terms"]["oscillation"] == 0.0
    env.reset(seed=0, options={**PAPER, "initial_state": [0, 1e-3, 0, 0, 0]})  # 2 theta_fp
    info = env.step(env.action_for(0.0))[4]
    assert info["reward_terms"]["oscillation"] < -0.5



def test_accel_excess_hinge_prices_only_the_peaks_above_the_limit() -> None:
    """-w_exc * clip(a / a_lim - 1, 0, 1) from the step's max |hub accel| in info (an oracle
    on the info value, not the kernel's arithmetic); off by default, and the other terms and
    the bounds are unchanged by it."""
    w = RewardWeights(oscillation=1.0, acceleration=0.5, effort=0.3, accel_excess=2.0, accel_limit_g=0.02,
                      accel_excess_cap=1.5)
    assert w.total == pytest.approx(4.8)
    env = make(reward=w)
    _, R, infos = rollout(env, 11, 300)
    base = make(reward=RewardWeights(oscillation=1.0, acceleration=0.5, effort=0.3))
    _, R0, infos0 = rollout(base, 11, 300)
    seen = set()
    for r, info, r0, info0 in zip(R, infos, R0, infos0):
        a = info["hub_accel_absmax_g"]
        expected = -2.0 * min(max(a / 0.02 - 1.0, 0.0), 1.5)
        assert info["reward_terms"]["accel_excess"] == pytest.approx(expected, abs=1e-12)
        assert sum(info["reward_terms"].values()) == pytest.approx(r, abs=1e-12)
        assert -w.total - 1e-12 <= r <= 0.0
        assert info0["reward_terms"]["accel_excess"] == 0.0  # default weight 0
        assert r == pytest.approx(r0 + expected, abs=1e-12)  # same trajectory, one more term
        seen.add((a < 0.02, a > 0.05))
    assert {(True, False), (False, True)} <= seen  # the rollout crosses below, above and past saturation
    for bad in ({"accel_excess": -1.0}, {"accel_limit_g": 0.0}, {"accel_excess_cap": 0.0}):
        with pytest.raises(ValueError, match="accel_excess|accel_limit_g|accel_excess_cap"):
            RewardWeights(**bad)

def test_damper_power_is_dissipated_energy() -> None:
    env = make()
    env.reset(seed=0, options=PAPER)
    res = simulate(NLGParams(theta_fp=5e-4), 150 * KMH, 0.2, C_Sh=150.0, dt=env.substep_s,
                   hold_s=env.control_period_s)
    E = []
    for _ in range(100):
        E.append(env.step(env.action_for(150.0))[4]["damper_power"] * env.control_period_s)
    # trapezoid of C theta'^2 over the same substeps
    p = res.damper_power
    ref = [np.trapezoid(p[k * 32:(k + 1) * 32 + 1], dx=env.substep_s) for k in range(100)]
    np.testing.assert_allclose(E, ref, rtol=1e-9)


def test_reward_is_invariant_in_free_play() -> None:
    """Homogeneity: scaling theta_fp and the initial state together scales the response,
    so the oscillation term (normalised by theta_fp) is unchanged."""
    env = make(reward={"acceleration": 0.0})
    x0 = np.array([0.0, 0.0, 0.2356, -3.1416, 0.0])
    terms = []
    for c in (1.0, 7.0):
        env.reset(seed=0, options={"speed_kmh": 150.0, "free_play_rad": 5e-4 * c, "initial_state": c * x0})
        terms.append([env.step(env.action_for(50.0))[4]["reward_terms"]["oscillation"] for _ in range(300)])
    np.testing.assert_allclose(terms[0], terms[1], rtol=1e-8, atol=1e-12)
    assert min(terms[0]) < -0.1


# ---------------------------------------------------------------------------- episodes
def test_reset_sampling_ranges() -> None:
    env = make()
    sp, fp, sc = [], [], []
    for s in range(200):
        _, info = env.reset(seed=s)
        sp.append(info["speed_kmh"])
        fp.append(info["free_play_rad"])
        sc.append(info["ic_scale"])
    sp, fp, sc = np.array(sp), np.array(fp), np.array(sc)
    assert sp.min() >= 10 and sp.max() <= 300 and sp.max() - sp.min() > 200
    assert fp.min() >= 5e-4 and fp.max() <= 1e-2
    assert np.mean(np.log10(fp) < np.log10(np.sqrt(5e-4 * 1e-2))) == pytest.approx(0.5, abs=0.15)  # log-uniform
    assert np.abs(sc).min() >= 0.05 and np.abs(sc).max() <= 5.0 and (sc < 0).any() and (sc > 0).any()
    env = make(speed_range_kmh=(120.0, 120.0), free_play_range_rad=(2e-3, 2e-3), ic_scale_range=(1, 1),
               random_ic_sign=False)
    _, info = env.reset(seed=5)
    assert (info["speed_kmh"], info["free_play_rad"], info["ic_scale"]) == pytest.approx((120.0, 2e-3, 1.0))
    np.testing.assert_allclose(env.state, [0, 0, 0.02 * 0.075 * NLGParams().omega_s, -0.02 * NLGParams().omega_s, 0])


def test_reset_draws_follow_the_documented_generator_calls() -> None:
    # oracle: the Starting State's recipe, with numpy's generator (not the env's code)
    env = make()
    for s in (0, 7, 123):
        _, info = env.reset(seed=s)
        u = np.random.default_rng(s).random(5)
        scale = math.exp(math.log(0.05) + u[2] * math.log(5.0 / 0.05)) * (-1 if u[3] < 0.5 else 1)
        assert info["speed_kmh"] == pytest.approx(10 + 290 * u[0], rel=1e-12)
        assert info["free_play_rad"] == pytest.approx(math.exp(math.log(5e-4) + u[1] * math.log(20.0)), rel=1e-12)
        assert info["ic_scale"] == pytest.approx(scale, rel=1e-12)


def test_reset_focus_oversamples_its_box() -> None:
    box = {"fraction": 0.3, "speed_range_kmh": (250.0, 310.0), "free_play_range_rad": (5e-4, 1.5e-3),
           "ic_scale_range": (2.0, 10.0)}
    env = make(focus=box, speed_range_kmh=(10.0, 310.0))
    n, inside, sp, fps, scs = 2000, 0, [], [], []
    for s in range(n):
        _, info = env.reset(seed=s)
        u = np.random.default_rng(s).random(6)  # the focus draws a sixth number, which picks the box
        v, fp, sc = info["speed_kmh"], info["free_play_rad"], abs(info["ic_scale"])
        if u[5] < 0.3:
            inside += 1
            assert 250 <= v <= 310 and 5e-4 <= fp <= 1.5e-3 and 2 <= sc <= 10
            assert v == pytest.approx(250 + 60 * u[0], rel=1e-12)
        else:
            assert v == pytest.approx(10 + 300 * u[0], rel=1e-12)
            sp.append(v), fps.append(fp), scs.append(sc)
    assert inside / n == pytest.approx(0.3, abs=0.035)  # 3.4 binomial sigmas
    assert min(sp) < 50 and max(fps) > 5e-3 and min(scs) < 0.1  # the rest: the whole range
    # a fraction of 1: every episode in the box; options still override it
    env = make(focus={**box, "fraction": 1.0})
    for s in range(50):
        _, info = env.reset(seed=s)
        assert 250 <= info["speed_kmh"] <= 310 and info["free_play_rad"] <= 1.5e-3
    _, info = env.reset(seed=1, options={"speed_kmh": 40.0})
    assert info["speed_kmh"] == 40.0
    # a frozen dataclass, varied with dataclasses.replace; an instance is accepted too
    f = replace(ResetFocus(), fraction=1.0)
    with pytest.raises(FrozenInstanceError):
        f.fraction = 0.5  # type: ignore[misc]
    assert make(focus=f).config.focus == f and make().config.focus == ResetFocus()
    # validation names the field and its range; unknown keys are errors
    for bad, msg in (({"fraction": 1.5}, r"focus.fraction = 1.5 is out of range"),
                     ({"fraction": 0.5, "speed_range_kmh": (250.0, 500.0)}, "max_speed_kmh"),
                     ({"fraction": 0.5, "ic_scale_range": (0.0, 1.0)}, "focus.ic_scale_range"),
                     ({"fractio": 0.5}, r"unknown focus field\(s\) \['fractio'\]")):
        with pytest.raises(ValueError, match=msg):
            make(focus=bad)


def test_reset_options_and_validation() -> None:
    env = make()
    _, info = env.reset(seed=0, options={"speed_kmh": 77.0, "free_play_rad": 0.0, "c_sh_init": 30.0,
                                         "params": {"K_Delta": 2e5}})
    assert env.speed_mps == pytest.approx(77.0 * KMH) and env.free_play_rad == 0.0
    assert env.params.K_Delta == 2e5 and info["C_Sh"] == 30.0
    env.reset(seed=0)
    assert env.params.K_Delta == NLGParams().K_Delta  # per-episode params do not persist
    for bad in ({"speed_kmh": -1.0}, {"speed_kmh": np.nan}, {"free_play_rad": 1.0},
                {"initial_state": [0, 0, 0]}, {"initial_state": [0, 0.9, 0, 0, 0]},
                {"params": {"m": -1.0}}, {"params": {"nonsense": 1}}, {"no_such_option": 1},
                {"c_sh_init": 500.0}, {"speed_profile": "sideways"}, {"profile_accel_mps2": -2.0}):
        with pytest.raises(ValueError):
            env.reset(seed=0, options=bad)


@pytest.mark.parametrize("kwargs, match", [
    ({"c_max": -5.0}, "c_max"), ({"c_min": 50.0, "c_max": 40.0}, "c_max"), ({"control_period_s": 0.0}, "control"),
    ({"dtau": 2.0}, "dtau"), ({"actuator_tau_s": -1.0}, "actuator_tau_s"), ({"rate_limit": 0.0}, "rate_limit"),
    ({"observation_mode": "pixels"}, "observation_mode"), ({"reward": {"effort": -1.0}}, "effort"),
    ({"reward": {"cap": 0.1}}, "cap"), ({"speed_range_kmh": (100.0, 50.0)}, "speed_range"),
    ({"free_play_range_rad": (0.0, 1e-3)}, "free_play_range"), ({"params": "no_such_preset"}, "preset"),
    ({"params": {"L": 0.0}}, "L"), ({"sensor_noise": {"theta_rad": -1.0}}, "theta_rad"),
    ({"render_mode": "ascii"}, "render_mode"), ({"speed_profile": ([0.0, 1.0], [10.0])}, "speed_profile"),
    ({"disturbance_rate_hz": np.inf}, "disturbance_rate_hz"), ({"c_max": "big"}, "c_max"),
])
def test_constructor_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        NLGShimmyEnv(**kwargs)


def test_params_kwarg_and_presets() -> None:
    assert make(params="literal_damping").params.damping == "literal"
    env = make(params={"K_S": 6e5})
    env.reset(seed=0)
    assert env.params.K_S == 6e5
    env = make(params=NLGParams(m=25.0))
    env.reset(seed=0)
    assert env.params.m == 25.0


def test_speed_profiles() -> None:
    T = 2e-3
    env = make(speed_profile="takeoff", profile_accel_mps2=10.0)
    env.reset(seed=0, options={"speed_kmh": 100.0})
    v = [env.step(env.action_for(100.0))[4]["speed_kmh"] for _ in range(100)]
    np.testing.assert_allclose(v, 100.0 + 3.6 * 10.0 * T * np.arange(100), rtol=1e-12)
    env.reset(seed=0, options={"speed_kmh": 100.0, "speed_profile": "landing"})
    v = [env.step(env.action_for(100.0))[4]["speed_kmh"] for _ in range(100)]
    np.testing.assert_allclose(v, 100.0 - 3.6 * 10.0 * T * np.arange(100), rtol=1e-12)
    env.reset(seed=0, options={"speed_kmh": 0.5, "speed_profile": "landing"})
    v = [env.step(env.action_for(100.0))[4]["speed_kmh"] for _ in range(100)]
    assert v[-1] == 0.0 and min(v) >= 0.0
    env.reset(seed=0, options={"speed_profile": ([0.0, 0.1], [50.0, 250.0])})
    v = [env.step(env.action_for(100.0))[4]["speed_kmh"] for _ in range(100)]
    assert v[0] == pytest.approx(50.0) and v[50] == pytest.approx(250.0) and v[-1] == pytest.approx(250.0)
    env.reset(seed=0, options={"speed_profile": lambda t: 100.0 + 100.0 * t, "speed_kmh": 1.0})
    steps = [env.step(env.action_for(100.0)) for _ in range(10)]
    v = [s[4]["speed_kmh"] for s in steps]
    np.testing.assert_allclose(v, 100.0 + 100.0 * T * np.arange(10))
    assert env.codec.decode(steps[-1][0])["V"] == pytest.approx(v[-1] * KMH, rel=1e-6)
    with pytest.raises(ValueError, match="speed_profile"):  # leaves [0, max_speed_kmh] within its horizon
        env.reset(seed=0, options={"speed_profile": lambda t: 100.0 + 1000.0 * t})
    # constant is the default again
    env2 = make()
    env2.reset(seed=0)
    v = [env2.step(env2.action_for(100.0))[4]["speed_kmh"] for _ in range(5)]
    assert len(set(v)) == 1


def test_runway_disturbances() -> None:
    quiet = make(speed_range_kmh=(120.0, 120.0))
    rough = make(speed_range_kmh=(120.0, 120.0), disturbance_rate_hz=100.0)
    X = []
    for env in (quiet, rough):
        env.reset(seed=2, options={"free_play_rad": 1e-3, "initial_state": [0, 0, 0, 0, 0]})
        for _ in range(200):
            env.step(env.action_for(100.0))
        X.append(env.state)
    assert np.all(X[0] == 0.0)  # at rest and undisturbed: stays at rest
    assert np.abs(X[1]).max() > 0.0
    # disturbances are reproducible
    rough.reset(seed=2, options={"free_play_rad": 1e-3, "initial_state": [0, 0, 0, 0, 0]})
    for _ in range(200):
        rough.step(rough.action_for(100.0))
    np.testing.assert_array_equal(rough.state, X[1])


def test_termination_on_physical_failure() -> None:
    env = make(theta_limit_rad=0.05)
    env.reset(seed=0, options={"speed_kmh": 390.0, "free_play_rad": 1e-3, "ic_scale": 5.0})
    k = 0
    for k in range(1, 1001):  # noqa: B007 - k is used after the loop
        obs, r, term, trunc, info = env.step(env.action_for(0.0))
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        if term:
            break
    assert term and not trunc and info["failed"] == 1.0
    pen = info["reward_terms"]["failure"]
    assert pen == pytest.approx(-RewardWeights().total * (1000 - k))
    assert r <= pen
    assert abs(env.state[1]) <= 0.05  # the last good state
    assert env.observation_space.contains(obs)
    # a stable configuration never terminates within the time limit
    env = gym.make("NLGShimmy-v0")
    env.reset(seed=0, options={"speed_kmh": 100.0})
    for _ in range(1000):
        _, _, term, trunc, _ = env.step(np.array([1.0], dtype=np.float32))
        assert not term
    assert trunc  # TimeLimit at 1000 steps


# ---------------------------------------------------------------------------- render
def test_render_rgb_array() -> None:
    env = gym.make("NLGShimmy-v0", render_mode="rgb_array")
    env.reset(seed=0, options=PAPER)
    frames = []
    for _ in range(20):
        env.step(env.unwrapped.action_for(50.0))
        frames.append(env.render())
    f = frames[-1]
    assert f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3 and f.shape[0] > 100
    assert not np.array_equal(frames[0], frames[-1])  # (frame time: a benchmark's business, not a test's)
    env.close()
    with pytest.warns(UserWarning, match="render_mode"):
        assert make().render() is None  # no render mode: a warning, no frame


def test_kernel_observation_equals_codec_encoding() -> None:
    """The step kernel's (vectorised) signed-log map agrees with ObservationCodec's numpy one."""
    for mode in ("state", "sensor"):
        env = make(observation_mode=mode)
        rng = np.random.default_rng(0)
        for seed in range(5):
            env.reset(seed=seed)
            for _ in range(30):
                obs, *_ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            x, c = env.state, env.c_sh
            if mode == "state":
                ref = env.codec.encode_state(x, env.speed_mps, c)
            else:
                acc = env.core.accelerations()[0]
                ref = env.codec.encode_sensor(acc[0] + env.params.L * acc[1], x[1], x[3], env.speed_mps, c)
            np.testing.assert_allclose(obs, ref, rtol=0, atol=1.2e-7)
    # extremes: tiny, huge and saturated values
    env = make()
    for th in (0.0, 1e-14, -3e-9, 2e-7, 0.3, -0.49):
        obs, _ = env.reset(seed=0, options={"initial_state": [th * 0.05, th, 1e3 * th, -1e4 * th, 2e-3 * th]})
        ref = env.codec.encode_state(env.state, env.speed_mps, env.c_sh)
        np.testing.assert_allclose(obs, ref, rtol=0, atol=1.2e-7)


def test_record_video(tmp_path: object) -> None:
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = gym.make("NLGShimmy-v0", render_mode="rgb_array", max_episode_steps=25)
    folder = tmp_path / "videos"  # type: ignore[operator]
    env = RecordVideo(env, str(folder), episode_trigger=lambda i: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    files = list(folder.glob("*.mp4"))
    assert len(files) == 1 and files[0].stat().st_size > 1000


def test_render_human_mode_runs_headless(monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.setattr(plt, "pause", lambda *_: None)  # no GUI event loop here
    env = gym.make("NLGShimmy-v0", render_mode="human")
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    assert env.render() is None  # human mode draws, returns nothing
    r = env.unwrapped._renderer
    assert r is not None and r._window is not None
    env.close()
    assert env.unwrapped._renderer is None
