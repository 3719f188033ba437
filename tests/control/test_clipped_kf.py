"""clipped_kf: the clipped-optimal law on a steady-state Kalman estimate from the sensors."""

from __future__ import annotations

import numpy as np
import pytest

from shimmy_env.control import ClippedKalmanController, ControllerConfig, make_controller
from shimmy_env.envs import NLGShimmyVectorEnv
from shimmy_env.envs.realistic import REALISTIC_KWARGS


def test_needs_sensor_mode_and_valid_parameters():
    with pytest.raises(ValueError, match="observation mode"):
        ClippedKalmanController(config=ControllerConfig())
    cfg = ControllerConfig(observation_mode="sensor")
    for bad in ({"q": 0.0}, {"proc": -1.0}, {"r_scale": float("nan")}, {"lead_s": -0.1}):
        with pytest.raises(ValueError):
            ClippedKalmanController(config=cfg, **bad)
    c = make_controller("clipped_kf:q=0.2,lead_s=0", cfg)
    assert isinstance(c, ClippedKalmanController) and c.spec.startswith("clipped_kf:q=0.2")
    assert set(c.measures) == {"hub_accel", "theta", "theta_dot", "V", "C_Sh"}


def _run(kw, spec, n_steps=400):
    venv = NLGShimmyVectorEnv(num_envs=2, max_episode_steps=10_000, **kw)
    obs, _ = venv.reset(seed=[0, 1], options={"speed_kmh": np.array([60.0, 200.0]), "free_play_rad": 0.2,
                                             "ic_scale": 1.0})
    ctl = make_controller(spec, venv)
    state, start, err = None, np.ones(2, dtype=bool), []
    for _ in range(n_steps):
        a, state = ctl.predict(obs, state, start)
        start[:] = False
        x_true = venv.core.states().copy()
        obs, *_ = venv.step(a)
        err.append((state, x_true))
    venv.close()
    return ctl, err


def test_estimate_tracks_the_in_gap_state():
    # free play 0.2 rad: the wheel stays in the gap, where the filter's model is exact; ideal damper
    kw = {**REALISTIC_KWARGS, "actuator_tau_s": 0.0, "track_rms_m": 0.0, "sensor_noise": None, "encoder_bits": 0}
    ctl, hist = _run(kw, "clipped_kf:lead_s=0,tau_s=0")
    # the prior of step k+1 is the filter's prediction of the state the env reaches after step k
    prior, _ = hist[-2]
    _, x_next = hist[-1]
    scale = np.abs(np.array([h[1] for h in hist[-100:]])).max(axis=0) + 1e-12
    rel = np.abs(prior - x_next) / scale
    assert np.all(rel[:, [1, 3]] < 0.05)  # theta, theta'
    assert np.all(rel[:, [0, 2]] < 0.2)  # y, y' (unmeasured)


def test_suppresses_where_the_lag_is_compensated():
    venv = NLGShimmyVectorEnv(num_envs=2, max_episode_steps=10_000, **REALISTIC_KWARGS)
    obs, _ = venv.reset(seed=[3, 4], options={"speed_kmh": np.array([150.0, 280.0]), "free_play_rad": 1e-3,
                                             "ic_scale": 1.0})
    ctl = make_controller("clipped_kf", venv)
    state, start, th, c = None, np.ones(2, dtype=bool), [], []
    for _ in range(1500):
        a, state = ctl.predict(obs, state, start)
        start[:] = False
        obs, _, _, _, info = venv.step(a)
        th.append(info["theta_absmax_rad"])
        c.append(info["C_Sh"])
    venv.close()
    assert np.max(np.array(th)[-500:], axis=0).max() < 1e-3  # inside the gap at the end
    assert np.mean(c) < 0.8 * 200.0  # and not by holding C_max
