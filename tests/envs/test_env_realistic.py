"""NLGShimmyRealistic-v0: the preset, the quantised encoder, the runway track input."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import shimmy_env  # noqa: F401  (registers the envs)
from shimmy_env.envs import EnvConfig, NLGShimmyVectorEnv
from shimmy_env.envs import layout as lo
from shimmy_env.envs.realistic import REALISTIC, REALISTIC_KWARGS, preset_kwargs


def test_v0_registration_and_defaults_unchanged():
    env = gym.make("NLGShimmy-v0")
    cfg = env.unwrapped.config
    assert cfg == EnvConfig()
    assert (cfg.encoder_bits, cfg.track_rms_m, cfg.observation_mode) == (0, 0.0, "state")
    assert cfg.config_vector()[lo.C_TRK_SIG] == 0.0 and cfg.config_vector()[lo.C_QTH] == 0.0
    assert env.unwrapped.core._track_args is None  # the no-input path never runs the track kernel
    env.close()


def test_realistic_preset():
    env = gym.make("NLGShimmyRealistic-v0")
    cfg = env.unwrapped.config
    assert cfg == REALISTIC == EnvConfig(**REALISTIC_KWARGS)
    assert cfg.actuator_tau_s == 0.015 and cfg.c_min == pytest.approx(0.1 * cfg.c_max)
    assert cfg.observation_mode == "sensor" and env.observation_space.shape == (5,)
    assert cfg.theta_quantum == pytest.approx(9.5874e-5, rel=1e-4)
    assert cfg.track_rms_m > 0
    env.close()
    # keyword arguments override the preset
    env = gym.make("NLGShimmyRealistic-v0", c_min=0.0)
    assert env.unwrapped.config.c_min == 0.0 and env.unwrapped.config.actuator_tau_s == 0.015
    env.close()
    assert preset_kwargs("NLGShimmy-v0") == {}
    assert EnvConfig(**preset_kwargs("NLGShimmyRealistic-v0")) == REALISTIC
    with pytest.raises(ValueError, match="known environments"):
        preset_kwargs("CartPole-v1")


@pytest.mark.parametrize("bad", [{"encoder_bits": -1}, {"encoder_bits": 33}, {"track_rms_m": -1.0},
                                 {"track_length_m": 0.0}])
def test_new_fields_validated(bad):
    with pytest.raises(ValueError):
        EnvConfig(**bad)


def test_encoder_quantises_theta():
    env = gym.make("NLGShimmy-v0", observation_mode="sensor", encoder_bits=10)
    q = 2 * math.pi / 2**10
    obs, _ = env.reset(seed=3, options={"speed_kmh": 200.0, "free_play_rad": 5e-3, "ic_scale": 50.0})
    thetas = []
    for _ in range(200):
        obs, *_ = env.step(np.array([-1.0], dtype=np.float32))
        thetas.append(env.unwrapped.codec.decode(obs, "sensor")["theta"])
    th = np.array(thetas)
    assert np.count_nonzero(th) > 10  # the gear moves by several quanta
    np.testing.assert_allclose(th / q, np.round(th / q), atol=1e-3)
    env.close()


def _track_rows(actions, seed=5, n=400, **kw):
    venv = NLGShimmyVectorEnv(num_envs=1, max_episode_steps=10_000, **{**REALISTIC_KWARGS, **kw})
    venv.reset(seed=seed, options={"speed_kmh": 150.0, "free_play_rad": 1e-3})
    r = []
    for k in range(n):
        venv.step(np.array([[actions[k % len(actions)]]], dtype=np.float32))
        r.append(venv.core._E[lo.E_TRK, 0])
    venv.close()
    return np.array(r)


def test_track_common_random_numbers_and_intensity():
    a = _track_rows([1.0])
    b = _track_rows([-1.0, 0.3])
    np.testing.assert_array_equal(a, b)  # the same track whatever the controller does
    assert not np.array_equal(a, _track_rows([1.0], seed=6))
    # stationary OU in distance: rms sigma (V T / length = 0.083 per step; 2000 steps ~ 170 lengths)
    r = _track_rows([1.0], n=4000, track_rms_m=1e-3, track_length_m=1.0)
    assert np.sqrt(np.mean(r**2)) == pytest.approx(1e-3, rel=0.25)
    assert abs(np.corrcoef(r[:-1], r[1:])[0, 1] - math.exp(-150 / 3.6 * 2e-3)) < 0.05


def test_track_excites_the_gear():
    def hub(track):
        venv = NLGShimmyVectorEnv(num_envs=1, max_episode_steps=10_000,
                                  **{**REALISTIC_KWARGS, "track_rms_m": track})
        venv.reset(seed=0, options={"speed_kmh": 100.0, "free_play_rad": 1e-3, "ic_scale": 1e-3})
        out = []
        for _ in range(1000):
            *_, info = venv.step(np.ones((1, 1), dtype=np.float32))
            out.append(info["hub_accel_absmax_g"][0])
        venv.close()
        return np.array(out[500:])

    quiet, excited = hub(0.0), hub(3e-5)
    assert excited.mean() > 10 * quiet.mean()


def test_ppo_realistic_config_trains_in_the_preset():
    pytest.importorskip("stable_baselines3")
    from shimmy_env.train.config import load

    cfg = load("ppo_realistic")
    kw = cfg.hyperparams["env_kwargs"]
    assert EnvConfig(**{k: kw[k] for k in REALISTIC_KWARGS}) == REALISTIC
    assert cfg.hyperparams.get("frame_stack") == 4


def _open_loop(env_id, n, seed=3, **kw):
    """Observations (n + 1, n_obs), rewards and infos of one episode under a fixed random action
    sequence (the same for every call)."""
    env = gym.make(env_id, **kw)
    obs, _ = env.reset(seed=seed)
    acts = np.random.default_rng(0).uniform(-1.0, 1.0, size=(n, 1)).astype(np.float32)
    out, rewards, infos = [obs], [], []
    for a in acts:
        obs, r, term, trunc, info = env.step(a)
        assert not (term or trunc)
        out.append(obs)
        rewards.append(r)
        infos.append(info["C_Sh"])
    env.close()
    return np.array(out), np.array(rewards), np.array(infos)


@pytest.mark.parametrize("env_id", ["NLGShimmyRealistic-v0", "NLGShimmy-v0"])
@pytest.mark.parametrize("d", [1, 3])
def test_measurement_delay_holds_back_the_measured_channels(env_id, d):
    """With a delay of d steps the measured channels at step k are the undelayed env's at
    k - d (the reset reading for k < d; sensor noise included, as it is keyed per step); the
    damper channel, the rewards and the dynamics are unchanged."""
    plain, r0, c0 = _open_loop(env_id, 40)
    late, r1, c1 = _open_loop(env_id, 40, measurement_delay_steps=d)
    cols = list(lo.DELAYED_COLS[gym.make(env_id).unwrapped.observation_mode])
    damper = [j for j in range(plain.shape[1]) if j not in cols]
    assert len(damper) == 1 and len(cols) == plain.shape[1] - 1
    np.testing.assert_array_equal(late[d:, cols], plain[:-d, cols])
    np.testing.assert_array_equal(late[:d + 1, cols], np.repeat(plain[:1, cols], d + 1, axis=0))
    np.testing.assert_array_equal(late[:, damper], plain[:, damper])
    np.testing.assert_array_equal(r1, r0)
    np.testing.assert_array_equal(c1, c0)
    assert not np.array_equal(late, plain)  # the delay is seen


def test_measurement_delay_restarts_at_an_autoreset():
    """In the batched env an env that ends restarts its delay line: for d steps after its
    autoreset its measured channels repeat the new episode's reset reading."""
    d, T = 2, 5
    venv = NLGShimmyVectorEnv(num_envs=3, max_episode_steps=T, measurement_delay_steps=d,
                              **REALISTIC_KWARGS)
    cols = list(lo.DELAYED_COLS["sensor"])
    venv.reset(seed=7)
    a = np.zeros((3, 1), dtype=np.float32)
    for _ in range(T):
        obs, _, term, trunc, _ = venv.step(a)
    assert trunc.all()
    first, *_ = venv.step(a)  # NEXT_STEP autoreset: the new episodes' reset observations
    seen = [venv.step(a)[0][:, cols] for _ in range(d + 1)]
    for k in range(d):
        np.testing.assert_array_equal(seen[k], first[:, cols])
    assert not np.array_equal(seen[d], first[:, cols])  # then the delayed readings move on
    venv.close()


@pytest.mark.parametrize("bad", [-1, 11, 1.5, True])
def test_measurement_delay_validated(bad):
    with pytest.raises(ValueError, match="measurement_delay_steps"):
        EnvConfig(measurement_delay_steps=bad)


def _g(u, kappa):
    """The MR curve by hand: (1 - exp(-kappa u)) / (1 - exp(-kappa))."""
    return (1.0 - np.exp(-kappa * u)) / (1.0 - np.exp(-kappa))


def _damper_run(actions, **kw):
    env = gym.make("NLGShimmy-v0", c_min=20.0, **kw)
    env.reset(seed=2, options={"speed_kmh": 150.0, "free_play_rad": 1e-3, "c_sh_init": 20.0})
    out = []
    for a in actions:
        _, _, _, _, info = env.step(np.array([a], dtype=np.float32))
        out.append((info["C_Sh"], info["C_Sh_command"]))
    env.close()
    return np.array(out)


def test_mr_curve_maps_the_commanded_current_to_the_coefficient():
    """Ideal actuator: C_Sh = c_min + span g(u), u = (a + 1) / 2, the command (a current in
    coefficient units) linear; kappa = 0 is the linear damper."""
    acts = np.array([-1.0, -0.5, 0.0, 0.3, 1.0, 0.9, -0.99])
    u = (acts.astype(np.float32).astype(float) + 1.0) / 2.0
    for kappa in (0.5, 2.5, 8.0):
        cs = _damper_run(acts, mr_saturation=kappa)
        np.testing.assert_allclose(cs[:, 0], 20.0 + 180.0 * _g(u, kappa), rtol=1e-12)
        np.testing.assert_allclose(cs[:, 1], 20.0 + 180.0 * u, rtol=1e-12)
        inner = np.abs(acts) < 1.0
        assert np.all(cs[inner, 0] > cs[inner, 1])  # concave: more damping than linear between the ends
    lin = _damper_run(acts)
    np.testing.assert_allclose(lin[:, 0], 20.0 + 180.0 * u, rtol=1e-12)


def test_mr_curve_lags_the_current_not_the_coefficient():
    """With tau = 15 ms the current follows i_k+1 = i_k + alpha (i_cmd - i_k) (by hand) and the
    coefficient is the curve of the lagged current."""
    kappa, tau, T = 2.5, 0.015, 2e-3
    alpha = 1.0 - np.exp(-T / tau)
    acts = np.array([1.0] * 10 + [-0.2] * 10)
    cs = _damper_run(acts, mr_saturation=kappa, actuator_tau_s=tau)
    i, want = 20.0, []
    for a in acts.astype(np.float32).astype(float):  # the env's float32 actions
        i = i + alpha * ((20.0 + 180.0 * (a + 1.0) / 2.0) - i)
        want.append(20.0 + 180.0 * _g((i - 20.0) / 180.0, kappa))
    np.testing.assert_allclose(cs[:, 0], want, rtol=1e-12)


def test_mr_curve_reset_coefficient_and_on_off_commands():
    """A reset C_Sh stays applied (the current starts at its inverse); commands of -1 / +1 give
    c_min / c_max as the linear damper does, so an on-off law is unaffected."""
    cfg = EnvConfig(c_min=20.0, mr_saturation=3.0)
    i0 = float(cfg.current_of_coefficient(110.0))
    np.testing.assert_allclose(20.0 + 180.0 * _g((i0 - 20.0) / 180.0, 3.0), 110.0, rtol=1e-12)
    env = gym.make("NLGShimmy-v0", config=cfg, actuator_tau_s=0.015)
    env.reset(seed=0, options={"c_sh_init": 110.0})
    a = np.array([2.0 * (i0 - 20.0) / 180.0 - 1.0], dtype=np.float32)
    for _ in range(20):  # commanding the reset current holds the reset coefficient
        *_, info = env.step(a)
    assert info["C_Sh"] == pytest.approx(110.0, rel=1e-5)
    env.close()
    acts = np.array([1.0, -1.0, 1.0, 1.0, -1.0])
    np.testing.assert_allclose(_damper_run(acts, mr_saturation=3.0)[:, 0], _damper_run(acts)[:, 0], rtol=1e-12)
    assert EnvConfig().config_vector()[lo.C_MRSAT] == 0.0


def test_laws_and_action_for_command_their_coefficient_through_the_inverse_curve():
    """With kappa > 0 a law (and ``env.action_for``) commands the current whose coefficient on
    the curve is the law's C_Sh: with an ideal actuator the applied C_Sh is the law's, as on
    the linear damper; ControllerConfig reads kappa from the env."""
    from shimmy_env.control import make_controller

    for kappa in (0.0, 2.5, 8.0):
        env = gym.make("NLGShimmy-v0", c_min=20.0, mr_saturation=kappa)
        obs, _ = env.reset(seed=3, options={"speed_kmh": 150.0, "free_play_rad": 1e-3})
        for c_want in (20.0, 47.0, 100.0, 163.0, 200.0):
            law = make_controller(f"passive:{c_want:g}", env)
            assert law.config.mr_saturation == kappa
            a, _ = law.predict(obs)
            np.testing.assert_array_equal(a, env.unwrapped.action_for(c_want))
            obs, _, _, _, info = env.step(a)
            # the curve by hand at the commanded current u = (a + 1) / 2 (float32 action)
            u = (float(a[0]) + 1.0) / 2.0
            by_hand = 20.0 + 180.0 * (_g(u, kappa) if kappa > 0 else u)
            assert info["C_Sh"] == pytest.approx(by_hand, rel=1e-12)
            assert info["C_Sh"] == pytest.approx(c_want, rel=1e-6)
        env.close()


@pytest.mark.parametrize("bad", [-0.1, 20.5, float("nan"), float("inf")])
def test_controller_config_mr_saturation_validated(bad):
    from shimmy_env.control import ControllerConfig

    with pytest.raises(ValueError, match="mr_saturation"):
        ControllerConfig(mr_saturation=bad)


@pytest.mark.parametrize("bad", [-0.1, 20.5, float("nan"), float("inf")])
def test_mr_saturation_validated(bad):
    with pytest.raises(ValueError, match="mr_saturation"):
        EnvConfig(mr_saturation=bad)
