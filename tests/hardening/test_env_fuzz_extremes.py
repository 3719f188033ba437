"""Fuzz NLGShimmy-v0 with extreme constructor values (issue #14): denormals, 1e300, inf, nan.
Either the constructor refuses them with a ValueError naming the value, or every observation,
reward and info value of the episode is finite.  A short run in ``make test``; the 10,000
episode run is ``@pytest.mark.slow`` (``make test-all``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shimmy_env.envs import NLGShimmyEnv

SHORT = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
LONG = settings(SHORT, max_examples=10_000)

extreme = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 5e-324, 1e-310, -1e-310, 1e-12, 1e-3, 1.0, 1e3, 1e7, 1e12, 1e300, -1e300]),
)

FIELDS = ("c_min", "c_max", "control_period_s", "dtau", "actuator_tau_s", "rate_limit", "max_speed_kmh",
          "theta_limit_rad", "y_limit_m", "disturbance_rate_hz", "disturbance_y_dot_mps",
          "disturbance_theta_dot_radps", "profile_accel_mps2")
PARAMS = ("m", "I_cg", "L", "L_cg", "K_S", "Omega", "Cbar_S", "Cbar_theta", "K_Delta", "C_Delta")

kwargs_st = st.fixed_dictionaries({}, optional={
    **{f: extreme for f in FIELDS},
    "params": st.fixed_dictionaries({}, optional={p: extreme for p in PARAMS}),
})


def _episode(kwargs: dict, seed: int) -> None:
    try:
        env = NLGShimmyEnv(**kwargs)
    except ValueError as e:
        assert "=" in str(e) and "\n" not in str(e), str(e)
        return
    obs, info = env.reset(seed=seed)
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    for a in (-1.0, 0.3, 1.0, 0.0):
        obs, r, term, _, info = env.step(np.array([a], dtype=np.float32))
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs), obs
        assert math.isfinite(r)
        assert all(math.isfinite(v) for v in info["reward_terms"].values())
        assert all(math.isfinite(info[k]) for k in ("C_Sh", "damper_moment", "damper_power", "theta_absmax_rad"))
        if term:
            break


@SHORT
@given(kwargs=kwargs_st, seed=st.integers(0, 2**31))
def test_fuzz_extreme_constructor_values(kwargs: dict, seed: int) -> None:
    _episode(kwargs, seed)


@pytest.mark.slow
@LONG
@given(kwargs=kwargs_st, seed=st.integers(0, 2**31))
def test_fuzz_extreme_constructor_values_10000_episodes(kwargs: dict, seed: int) -> None:
    _episode(kwargs, seed)
