"""Hypothesis fuzzing of NLGShimmy-v0 and NLGShimmyRealistic-v0: constructor arguments, reset
options and action sequences.  The only exception allowed is the documented ValueError (bad argument, bad
option, non-finite action); observations and rewards are always finite and inside the
observation space."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import shimmy_env  # noqa: F401
from shimmy_env.envs import NLGShimmyEnv, NLGShimmyVectorEnv
from shimmy_env.envs.config import MAX_MR_SATURATION, MIN_MR_SATURATION
from shimmy_env.envs.realistic import NLGShimmyRealisticEnv

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])

finite = st.floats(allow_nan=False, allow_infinity=False)
anyfloat = st.floats(allow_nan=True, allow_infinity=True)
pos = st.floats(min_value=1e-6, max_value=1e6, allow_nan=False)

param_overrides = st.fixed_dictionaries({}, optional={
    "m": st.floats(1.0, 100.0), "I_cg": st.floats(0.01, 2.0), "L": st.floats(0.01, 0.5),
    "L_cg": st.floats(0.0, 0.3), "K_S": st.floats(1e4, 5e6), "Omega": st.floats(0.0, 10.0),
    "Cbar_S": st.floats(0.0, 0.5), "Cbar_theta": st.floats(0.0, 0.5), "K_Delta": st.floats(1e4, 2e6),
    "C_Delta": st.floats(0.0, 5e3), "damping": st.sampled_from(["ratio", "literal"]),
})

ctor_kwargs = st.fixed_dictionaries({}, optional={
    "params": st.one_of(st.sampled_from(["baseline", "worn", "literal_damping"]), param_overrides),
    "c_min": st.floats(0.0, 50.0), "c_max": st.floats(60.0, 1000.0),
    "control_period_s": st.floats(2e-4, 2e-2),
    "actuator_tau_s": st.floats(0.0, 0.1), "rate_limit": st.floats(10.0, 1e6),
    "observation_mode": st.sampled_from(["state", "sensor"]),
    "sensor_noise": st.fixed_dictionaries({"hub_accel_g": st.floats(0.0, 1.0), "theta_rad": st.floats(0.0, 1e-2),
                                           "theta_dot_radps": st.floats(0.0, 10.0)}),
    "reward": st.fixed_dictionaries({"oscillation": st.floats(0.0, 10.0), "acceleration": st.floats(0.0, 10.0),
                                     "effort": st.floats(0.0, 10.0)}),
    "speed_range_kmh": st.tuples(st.floats(0.0, 200.0), st.floats(200.0, 400.0)),
    "free_play_range_rad": st.tuples(st.floats(1e-5, 1e-3), st.floats(1e-3, 0.05)),
    "theta_limit_rad": st.floats(0.01, 1.0),
    "disturbance_rate_hz": st.floats(0.0, 500.0), "disturbance_theta_dot_radps": st.floats(0.0, 50.0),
    "speed_profile": st.sampled_from([None, "constant", "takeoff", "landing"]),
    "profile_accel_mps2": st.floats(0.0, 500.0),
})

reset_options = st.fixed_dictionaries({}, optional={
    "speed_kmh": st.floats(0.0, 400.0), "free_play_rad": st.floats(0.0, 5e-3),
    "ic_scale": st.floats(-50.0, 50.0), "c_sh_init": st.floats(0.0, 50.0),
    "params": param_overrides, "speed_profile": st.sampled_from(["takeoff", "landing", "constant"]),
    "initial_state": st.lists(st.floats(-5e-3, 5e-3), min_size=5, max_size=5),
})

actions = st.lists(st.one_of(st.floats(-3.0, 3.0), st.sampled_from([-1.0, 1.0, 0.0])), min_size=1, max_size=60)


def _check_step(env: NLGShimmyEnv, obs: np.ndarray, r: float, info: dict) -> None:
    assert obs.dtype == np.float32 and np.all(np.isfinite(obs))
    assert env.observation_space.contains(obs), obs
    assert math.isfinite(r)
    assert all(math.isfinite(v) for v in info["reward_terms"].values())
    assert all(math.isfinite(info[k]) for k in ("C_Sh", "damper_moment", "damper_power", "theta_absmax_rad"))
    assert info["C_Sh"] >= 0.0 and info["damper_power"] >= 0.0


@SETTINGS
@given(kwargs=ctor_kwargs, options=reset_options, acts=actions, seed=st.integers(0, 2**31))
def test_fuzz_single_env(kwargs: dict, options: dict, acts: list[float], seed: int) -> None:
    try:
        env = NLGShimmyEnv(**kwargs)
    except ValueError as e:  # a documented rejection (e.g. free play range beyond theta_limit / 2)
        event("constructor ValueError")
        assert "=" in str(e)  # names the value
        return
    try:
        obs, _ = env.reset(seed=seed, options=options)
    except ValueError as e:  # e.g. an initial state beyond the limits
        event("reset ValueError")
        assert str(e)
        return
    event("ran")
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    for a in acts:
        obs, r, term, trunc, info = env.step(np.array([a], dtype=np.float32))
        _check_step(env, obs, r, info)
        if term:
            assert info["failed"] == 1.0
            obs, _ = env.reset()
            assert np.all(np.isfinite(obs))


@SETTINGS
@given(value=anyfloat, kind=st.sampled_from(["nan", "value"]))
def test_fuzz_actions_only_documented_errors(value: float, kind: str) -> None:
    env = NLGShimmyEnv()
    env.reset(seed=0)
    a = np.array([np.nan if kind == "nan" else value], dtype=np.float64)
    if not np.isfinite(a[0]):
        try:
            env.step(a)
        except ValueError as e:
            assert "not finite" in str(e)
        else:
            raise AssertionError("a non-finite action must raise ValueError")
    else:
        obs, r, *_ = env.step(a)
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        assert env.c_min <= env.c_sh <= env.c_max


@SETTINGS
@given(kwargs=st.fixed_dictionaries({}, optional={
    "params": st.sampled_from(["baseline", "worn"]), "observation_mode": st.sampled_from(["state", "sensor"]),
    "disturbance_rate_hz": st.floats(0.0, 200.0), "theta_limit_rad": st.floats(0.03, 0.5)}),
    seed=st.integers(0, 2**31), n=st.integers(1, 5),
    acts=st.lists(st.floats(-2.0, 2.0), min_size=5, max_size=40))
def test_fuzz_vector_env(kwargs: dict, seed: int, n: int, acts: list[float]) -> None:
    venv = NLGShimmyVectorEnv(num_envs=n, max_episode_steps=15, **kwargs)
    obs, _ = venv.reset(seed=seed)
    for a in acts:
        obs, r, term, trunc, info = venv.step(np.full((n, 1), a, dtype=np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))
        assert venv.observation_space.contains(obs)
    assert gym.make("NLGShimmy-v0") is not None


#: The long fuzz (``make test-all``): 10,000 episodes of the single-env fuzz (issue #14).
LONG = settings(SETTINGS, max_examples=10_000)


@pytest.mark.slow
@LONG
@given(kwargs=ctor_kwargs, options=reset_options, acts=actions, seed=st.integers(0, 2**31))
def test_fuzz_single_env_10000_episodes(kwargs: dict, options: dict, acts: list[float], seed: int) -> None:
    test_fuzz_single_env.hypothesis.inner_test(kwargs, options, acts, seed)  # type: ignore[attr-defined]


# ----------------------------------------------------------------- both envs (issue #26)

#: Saturation indices from denormal to past the bound (5e-324 gave NaN observations).
kappas = st.one_of(st.sampled_from([0.0, 5e-324, 1e-310, 1e-300, 1e-12, MIN_MR_SATURATION, 2.5, 5.0, 20.0,
                                    20.000000000000004, 1e300]),
                   st.floats(0.0, 2 * MIN_MR_SATURATION), st.floats(0.0, 25.0))

#: Constructor arguments of the realistic env on top of its preset (delay, curve, encoder, track).
realistic_kwargs = st.fixed_dictionaries({}, optional={
    "mr_saturation": kappas, "measurement_delay_steps": st.integers(0, 10), "encoder_bits": st.integers(0, 32),
    "track_rms_m": st.floats(0.0, 1e-3), "track_length_m": st.floats(0.01, 100.0),
    "actuator_tau_s": st.floats(0.0, 0.1), "rate_limit": st.floats(10.0, 1e6), "c_min": st.floats(0.0, 50.0),
    "speed_profile": st.sampled_from([None, "constant", "takeoff", "landing"]),
})


def _run_realistic(kwargs: dict, acts: list[float], seed: int) -> None:
    """Either a ValueError naming the value, or finite, in-space observations, rewards and infos."""
    try:
        env = NLGShimmyRealisticEnv(**kwargs)
    except ValueError as e:
        event("realistic: constructor ValueError")
        assert "=" in str(e) and "\n" not in str(e), str(e)
        return
    event("realistic: ran")
    obs, _ = env.reset(seed=seed)
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    for a in acts:
        obs, r, term, _, info = env.step(np.array([a], dtype=np.float32))
        _check_step(env, obs, r, info)
        if term:
            obs, _ = env.reset()
            assert np.all(np.isfinite(obs))


@SETTINGS
@given(kappa=kappas, acts=actions, seed=st.integers(0, 2**31))
def test_mr_saturation_tiny_or_huge_gives_no_nan(kappa: float, acts: list[float], seed: int) -> None:
    """Any kappa is refused (0 < kappa < MIN_MR_SATURATION, or > MAX) or runs finite."""
    refused = 0.0 < kappa < MIN_MR_SATURATION or kappa > MAX_MR_SATURATION
    try:
        env = NLGShimmyRealisticEnv(mr_saturation=kappa)
    except ValueError as e:
        assert refused and "mr_saturation" in str(e), (kappa, str(e))
        return
    assert not refused, kappa
    env.reset(seed=seed)
    for a in [-1.0, 1.0, *acts]:  # the ends of the curve (u = 0 was 0 * inf = NaN) and the fuzzed actions
        obs, r, _, _, info = env.step(np.array([a], dtype=np.float32))
        _check_step(env, obs, r, info)
        assert env.c_min <= info["C_Sh"] <= env.c_max


def test_mr_saturation_denormal_is_refused() -> None:
    for kappa in (5e-324, 1e-310, 1e-9):
        with pytest.raises(ValueError, match="mr_saturation"):
            NLGShimmyRealisticEnv(mr_saturation=kappa)
        with pytest.raises(ValueError, match="mr_saturation"):
            gym.make("NLGShimmyRealistic-v0", mr_saturation=kappa)


@SETTINGS
@given(kwargs=realistic_kwargs, acts=actions, seed=st.integers(0, 2**31))
def test_fuzz_realistic_env(kwargs: dict, acts: list[float], seed: int) -> None:
    _run_realistic(kwargs, acts, seed)


@pytest.mark.slow
@LONG
@given(env=st.sampled_from(["NLGShimmy-v0", "NLGShimmyRealistic-v0"]), kwargs=ctor_kwargs,
       extra=realistic_kwargs, acts=actions, seed=st.integers(0, 2**31))
def test_fuzz_both_envs_10000_episodes(env: str, kwargs: dict, extra: dict, acts: list[float], seed: int) -> None:
    """10,000 episodes over both envs' constructor arguments (issue #26): no NaN anywhere."""
    if env == "NLGShimmy-v0":
        test_fuzz_single_env.hypothesis.inner_test({**kwargs, **extra}, {}, acts, seed)  # type: ignore[attr-defined]
    else:
        _run_realistic({**kwargs, **extra}, acts, seed)
