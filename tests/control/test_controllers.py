"""Tests of the damper controllers (shimmy_env.control)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import shimmy_env  # noqa: F401  (registers NLGShimmy-v0)
from shimmy_env.control import (
    CONTROLLER_KINDS,
    ClippedOptimalController,
    ControllerConfig,
    NormalizationStats,
    OnOffController,
    PassiveController,
    RampController,
    ScheduledPassiveController,
    make_controller,
    parse_spec,
    steering_free_critical_speed_table,
)
from shimmy_env.envs.layout import X_THETA_DOT
from shimmy_env.envs.observation import ObservationCodec
from shimmy_env.physics import KMH, NLGParams, critical_speed, state_matrix

CFG = ControllerConfig()
CODEC = ObservationCodec()


def _obs(x: np.ndarray, v_kmh: np.ndarray, c_sh: float = 0.0) -> np.ndarray:
    """State-mode observations of states x (N, 5) at speeds v_kmh (N,)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    v = np.broadcast_to(np.asarray(v_kmh, dtype=float) * KMH, (x.shape[0],))
    return CODEC.encode_state(x, v, np.full(x.shape[0], c_sh))


# ---------------------------------------------------------------------------- specs
@pytest.mark.parametrize("spec,cls", [
    ("passive:50", PassiveController),
    ("passive:c_sh=125", PassiveController),
    ("scheduled", ScheduledPassiveController),
    ("scheduled:margin=0.2", ScheduledPassiveController),
    ("onoff", OnOffController),
    ("onoff:threshold=1e-3,low=10,high=190", OnOffController),
    ("ramp", RampController),
    ("ramp:deadband=0.0175,saturation=0.0325,low=20", RampController),
    ("clipped", ClippedOptimalController),
    ("clipped:q=1", ClippedOptimalController),
])
def test_make_controller_and_canonical_spec(spec: str, cls: type) -> None:
    c = make_controller(spec)
    assert isinstance(c, cls)
    again = make_controller(c.spec)  # the canonical spec names every parameter and round-trips
    assert again.spec == c.spec
    assert type(again) is cls


def test_spec_parameters_are_applied() -> None:
    c = make_controller("onoff:threshold=1e-3,low=10,high=190")
    assert (c.threshold, c.low, c.high) == (1e-3, 10.0, 190.0)
    assert make_controller("passive:75").c_sh_value == 75.0
    assert make_controller("scheduled:margin=0.25,min_decay=1").margin == 0.25
    assert make_controller("clipped:q=3").q == 3.0


@pytest.mark.parametrize("spec", ["foo", "lqr:q=1", "passive", "onoff:thr=1", "clipped:q=abc", "passive:1,2"])
def test_unknown_or_bad_spec_lists_the_valid_kinds(spec: str) -> None:
    with pytest.raises(ValueError) as e:
        make_controller(spec)
    msg = str(e.value)
    if "not a number" not in msg:
        for kind in CONTROLLER_KINDS:
            assert kind in msg
        assert ".zip" in msg


@pytest.mark.parametrize("spec", ["passive:250", "passive:-1", "onoff:low=300", "onoff:low=150,high=100",
                                  "scheduled:margin=-0.1", "clipped:q=0"])
def test_out_of_range_parameters_raise(spec: str) -> None:
    with pytest.raises(ValueError):
        make_controller(spec)


def test_zip_path_parses_as_sb3_and_missing_file_raises(tmp_path) -> None:
    assert parse_spec("runs/x/model.zip") == ("sb3", {})
    with pytest.raises(FileNotFoundError):
        make_controller(str(tmp_path / "missing.zip"))


# ---------------------------------------------------------------------------- SB3-style predict
def test_predict_shapes_and_action_mapping() -> None:
    env = gym.make("NLGShimmy-v0")
    try:
        obs, _ = env.reset(seed=0, options={"speed_kmh": 120.0, "free_play_rad": 1e-3})
        for spec in ("passive:50", "scheduled", "onoff", "clipped"):
            ctl = make_controller(spec, env)
            a, state = ctl.predict(obs)
            assert a.shape == (1,) and a.dtype == np.float32 and state is None
            batch = np.stack([obs] * 4)
            ab, _ = ctl.predict(batch, state=None, episode_start=np.ones(4, bool), deterministic=True)
            assert ab.shape == (4, 1) and np.all(np.abs(ab) <= 1.0)
            np.testing.assert_array_equal(ab[:, 0], np.full(4, a[0]))
        # the action commands exactly the law's C_Sh through the env's affine map
        ctl = make_controller("passive:50", env)
        a, _ = ctl.predict(obs)
        np.testing.assert_allclose(a, env.unwrapped.action_for(50.0), atol=1e-7)
        _, _, _, _, info = env.step(a)
        assert info["C_Sh"] == pytest.approx(50.0, abs=1e-4)
    finally:
        env.close()


def test_config_from_single_and_vector_env() -> None:
    env = gym.make("NLGShimmy-v0", c_min=10.0, c_max=150.0)
    venv = gym.make_vec("NLGShimmy-v0", num_envs=3, vectorization_mode="vector_entry_point", c_min=10.0, c_max=150.0)
    try:
        for e in (env, venv):
            cfg = ControllerConfig.from_env(e)
            assert (cfg.c_min, cfg.c_max) == (10.0, 150.0)
            assert cfg.obs_codec == e.unwrapped.codec
        ctl = make_controller("onoff", venv)
        assert (ctl.low, ctl.high) == (10.0, 150.0)
        c = ctl.c_sh(venv.reset(seed=1)[0])
        assert np.all((c >= 10.0) & (c <= 150.0))
    finally:
        env.close()
        venv.close()


# ---------------------------------------------------------------------------- the laws
def test_steering_free_critical_speed_table_matches_physics() -> None:
    p = NLGParams()
    cs = np.linspace(0.0, 200.0, 201)
    table = steering_free_critical_speed_table(p, cs, v_max_kmh=450.0)
    for c in (0.0, 50.0, 100.0, 150.0, 200.0):
        ref = critical_speed(p, C_Sh=c, steering_free=True).speed_kmh
        assert table[int(c)] == pytest.approx(ref, abs=0.05)
    # docs/physics.md, section "Critical speeds": 63.31 / 134.64 / 224.58 / 337.37 km/h
    np.testing.assert_allclose(table[[50, 100, 150, 200]], [63.31, 134.64, 224.58, 337.37], atol=0.05)
    assert np.all(np.diff(table) > 0)


def test_scheduled_is_the_least_damper_meeting_the_margin() -> None:
    p = NLGParams()
    for margin in (0.0, 0.1, 0.3):
        ctl = ScheduledPassiveController(margin=margin)
        for c in (50.0, 100.0, 150.0):
            v_cr = critical_speed(p, C_Sh=c, steering_free=True).speed_kmh
            # at the speed where (1 + margin) V equals V_cr,free(C), the schedule is C
            assert ctl.schedule(v_cr / (1 + margin)) == pytest.approx(c, abs=0.4)
            # and it is (just) steering-free stable with margin there
            v = v_cr / (1 + margin)
            c_s = float(ctl.schedule(v + 2.0))
            lam = np.linalg.eigvals(state_matrix(p, (v + 2.0) * (1 + margin) * KMH, C_Sh=c_s, steering_free=True))
            assert lam.real.max() < 0.0
    ctl = ScheduledPassiveController()
    v = np.linspace(0.0, 400.0, 401)
    s = ctl.schedule(v)
    assert np.all(np.diff(s) >= -1e-9)  # non-decreasing in speed
    assert s[0] == 0.0 and s[-1] == 200.0  # clipped to [c_min, c_max]
    # min_decay only ever adds damping
    assert np.all(ScheduledPassiveController(min_decay=1.0).schedule(v[10:]) >= s[10:] - 1e-9)


def test_scheduled_reads_only_the_speed() -> None:
    ctl = make_controller("scheduled")
    rng = np.random.default_rng(0)
    x = rng.normal(scale=[1e-4, 1e-3, 1e-2, 1e-1, 1e-4], size=(6, 5))
    c1 = ctl.c_sh(_obs(x, np.full(6, 150.0)))
    c2 = ctl.c_sh(_obs(np.zeros((6, 5)), np.full(6, 150.0), c_sh=100.0))
    np.testing.assert_allclose(c1, c2, rtol=1e-6)
    np.testing.assert_allclose(c1, ctl.schedule(150.0), rtol=1e-5)


def test_onoff_switches_on_the_swivel_rate() -> None:
    ctl = OnOffController(threshold=2e-3, low=20.0, high=180.0)
    x = np.zeros((4, 5))
    x[:, X_THETA_DOT] = [0.0, 1e-3, -3e-3, 5e-2]
    np.testing.assert_allclose(ctl.c_sh(_obs(x, np.full(4, 100.0))), [20.0, 20.0, 180.0, 180.0])
    # works in sensor mode (it only needs theta'); the clipped law does not
    sensor = ControllerConfig(observation_mode="sensor")
    OnOffController(config=sensor)
    with pytest.raises(ValueError, match="theta_dot|y"):
        ClippedOptimalController(config=sensor)


def test_onoff_speed_schedule_of_the_threshold() -> None:
    """threshold * (ref / V)^p: at the reference speed the plain threshold, at 4x the speed half
    of it for p = 0.5; the rate that switches differs accordingly; p = 0 is the plain law."""
    ctl = OnOffController(threshold=2e-2, speed_exponent=0.5, ref_speed_kmh=75.0)
    np.testing.assert_allclose(ctl.thresholds(np.array([75.0, 300.0, 18.75]) * KMH), [2e-2, 1e-2, 4e-2])
    assert ctl.measures == ("theta_dot", "V") and OnOffController().measures == ("theta_dot",)
    x = np.zeros((4, 5))
    x[:, X_THETA_DOT] = 1.5e-2  # above the threshold at 300 km/h (1e-2), below it at 75 km/h (2e-2)
    c = ctl.c_sh(_obs(x, np.array([300.0, 75.0, 300.0, 18.75])))
    np.testing.assert_allclose(c, [200.0, 0.0, 200.0, 0.0])
    plain = OnOffController(threshold=2e-2)
    np.testing.assert_allclose(plain.c_sh(_obs(x, np.array([300.0, 75.0, 300.0, 18.75]))), 0.0)
    # the spec carries the schedule and rebuilds the same law
    again = make_controller(ctl.spec)
    assert isinstance(again, OnOffController) and again.spec == ctl.spec and "speed_exponent=0.5" in ctl.spec
    assert "speed_exponent" not in plain.spec  # the plain law's spec is unchanged
    for bad in ({"speed_exponent": -0.1}, {"speed_exponent": 4.5}, {"ref_speed_kmh": 0.0}):
        with pytest.raises(ValueError, match="speed_exponent|ref_speed_kmh"):
            OnOffController(threshold=2e-2, **bad)
    steep = OnOffController(threshold=2e-2, speed_exponent=4.0)  # the steepest schedule allowed
    np.testing.assert_allclose(steep.thresholds(np.array([300.0]) * KMH), [2e-2 / 16])



def test_onoff_max_threshold_bounds_the_schedule_from_above() -> None:
    """min(threshold * (ref / V)^p, max_threshold): with max_threshold = threshold the schedule
    lowers the threshold above the reference speed only and is constant below it."""
    ctl = OnOffController(threshold=2e-2, speed_exponent=2.0, ref_speed_kmh=150.0, max_threshold=2e-2)
    np.testing.assert_allclose(ctl.thresholds(np.array([15.0, 75.0, 150.0, 300.0]) * KMH),
                               [2e-2, 2e-2, 2e-2, 5e-3])
    unbounded = OnOffController(threshold=2e-2, speed_exponent=2.0, ref_speed_kmh=150.0)
    np.testing.assert_allclose(unbounded.thresholds(np.array([75.0]) * KMH), [8e-2])
    x = np.zeros((3, 5))
    x[:, X_THETA_DOT] = 3e-2  # above the bounded threshold at 75 km/h (2e-2), below the unbounded one (8e-2)
    V = np.array([75.0, 75.0, 300.0])
    np.testing.assert_allclose(ctl.c_sh(_obs(x, V)), [200.0, 200.0, 200.0])
    np.testing.assert_allclose(unbounded.c_sh(_obs(x, V)), [0.0, 0.0, 200.0])
    again = make_controller(ctl.spec)
    assert isinstance(again, OnOffController) and again.spec == ctl.spec and "max_threshold=0.02" in ctl.spec
    assert "max_threshold" not in unbounded.spec  # specs without the bound are unchanged
    np.testing.assert_allclose(again.thresholds(np.array([300.0]) * KMH), [5e-3])
    for bad in ({"max_threshold": 0.0}, {"max_threshold": -1.0}, {"max_threshold": float("nan")}):
        with pytest.raises(ValueError, match="max_threshold"):
            OnOffController(threshold=2e-2, speed_exponent=1.0, **bad)
    with pytest.raises(ValueError, match="needs speed_exponent"):
        OnOffController(threshold=2e-2, max_threshold=1e-2)

def test_ramp_is_linear_in_the_rate_between_deadband_and_saturation() -> None:
    """low below the deadband, high above the saturation, the straight line between (values by
    hand: 20 + 160 (r - 0.01) / 0.03), either sign of the rate; the on-off law is its limit."""
    ctl = RampController(deadband=0.01, saturation=0.04, low=20.0, high=180.0)
    assert ctl.measures == ("theta_dot",)
    x = np.zeros((7, 5))
    x[:, X_THETA_DOT] = [0.0, 0.005, 0.01, -0.025, 0.0325, -0.04, 0.5]
    np.testing.assert_allclose(ctl.c_sh(_obs(x, np.full(7, 200.0))),
                               [20.0, 20.0, 20.0, 100.0, 140.0, 180.0, 180.0], rtol=1e-5)
    # the speed does not enter
    np.testing.assert_allclose(ctl.c_sh(_obs(x, np.full(7, 20.0))), ctl.c_sh(_obs(x, np.full(7, 290.0))))
    # a narrow ramp switches like onoff at its threshold (rates away from the ramp itself)
    narrow = RampController(deadband=0.02, saturation=0.020001)
    x[:, X_THETA_DOT] = [0.0, 0.01, -0.019, 0.021, -0.03, 0.1, 0.0]
    np.testing.assert_allclose(narrow.c_sh(_obs(x, np.full(7, 150.0))),
                               OnOffController(threshold=0.02).c_sh(_obs(x, np.full(7, 150.0))), atol=1e-3)
    # sensor mode works (theta' only) and the spec round-trips
    RampController(config=ControllerConfig(observation_mode="sensor", c_min=20.0))
    again = make_controller(ctl.spec)
    assert isinstance(again, RampController) and again.spec == ctl.spec
    for bad, match in (({"deadband": -1e-3}, "deadband"), ({"deadband": float("nan")}, "deadband"),
                       ({"deadband": 0.02, "saturation": 0.02}, "saturation"),
                       ({"saturation": float("inf")}, "saturation"), ({"low": 250.0}, "low"),
                       ({"low": 150.0, "high": 100.0}, "must not exceed")):
        with pytest.raises(ValueError, match=match):
            RampController(**bad)


def test_ramp_speed_schedule_lowers_both_rates_above_the_reference_speed_only() -> None:
    """min((ref / V)^p, 1) on both rates: unchanged at and below ref, a quarter at 2 ref for p = 2,
    so a rate that is mid-ramp at 300 km/h is below the deadband at 150 km/h and below."""
    ctl = RampController(deadband=0.02, saturation=0.04, speed_exponent=2.0, ref_speed_kmh=150.0)
    assert ctl.measures == ("theta_dot", "V") and RampController().measures == ("theta_dot",)
    np.testing.assert_allclose(ctl.rate_scale(np.array([15.0, 150.0, 300.0]) * KMH), [1.0, 1.0, 0.25])
    x = np.zeros((4, 5))
    x[:, X_THETA_DOT] = [0.0075, 0.0075, -0.0075, 0.03]
    V = np.array([300.0, 150.0, 50.0, 150.0])
    # at 300 km/h the ramp runs from 0.005 to 0.01: 0.0075 is half way -> 100; at 150: 0.03 -> 100
    np.testing.assert_allclose(ctl.c_sh(_obs(x, V)), [100.0, 0.0, 0.0, 100.0], rtol=1e-5)
    again = make_controller(ctl.spec)
    assert isinstance(again, RampController) and again.spec == ctl.spec and "speed_exponent=2" in ctl.spec
    assert "speed_exponent" not in RampController().spec  # the plain law's spec is unchanged
    for bad in ({"speed_exponent": -0.5}, {"speed_exponent": 4.5}, {"ref_speed_kmh": 0.0},
                {"ref_speed_kmh": float("nan")}):
        with pytest.raises(ValueError, match="speed_exponent|ref_speed_kmh"):
            RampController(**bad)


def test_clipped_lqr_stabilises_the_in_gap_model_and_clips() -> None:
    p = NLGParams()
    ctl = ClippedOptimalController(q=0.1)
    A0 = state_matrix(p, 0.0, C_Sh=0.0, steering_free=True)
    B = (state_matrix(p, 0.0, C_Sh=1.0, steering_free=True) - A0)[:, 3]
    for v in (20.0, 100.0, 200.0, 300.0):
        K = ctl.gains(v)
        A = state_matrix(p, v * KMH, C_Sh=0.0, steering_free=True)
        assert np.linalg.eigvals(A).real.max() > 0.0  # the undamped gap dynamics is unstable ...
        assert np.linalg.eigvals(A - np.outer(B, K)).real.max() < 0.0  # ... the LQR loop is stable
    rng = np.random.default_rng(1)
    x = rng.normal(scale=[1e-5, 1e-4, 1e-3, 1e-2, 1e-5], size=(200, 5))
    v = rng.uniform(10, 300, 200)
    obs = _obs(x, v)
    c = ctl.c_sh(obs)
    assert np.all((c >= 0.0) & (c <= 200.0))
    phys = CODEC.decode(obs)
    u = ctl.desired_moment(phys)
    td = phys["theta_dot"]
    assert np.all(c[u * td <= 0] == 0.0)  # a moment that would need energy input is not realised
    inside = (u * td > 0) & (u / np.where(td == 0, 1, td) < 200.0)
    np.testing.assert_allclose(c[inside], (u / td)[inside], rtol=1e-9)
    # degree-0 homogeneous: the law is the same at every amplitude (it never needs theta_fp)
    np.testing.assert_allclose(ctl.c_sh(_obs(10.0 * x, v)), c, rtol=1e-4, atol=1e-2)  # float32 obs


# ---------------------------------------------------------------------------- SB3 models
def test_sb3_model_by_path_applies_vecnormalize(tmp_path) -> None:
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("NLGShimmy-v0")]), norm_reward=False)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    venv.reset()
    for _ in range(20):  # give the running statistics something non-trivial
        venv.step(np.array([venv.action_space.sample()]))
    run = tmp_path / "run"
    run.mkdir()
    model.save(run / "model.zip")
    NormalizationStats.from_vecnormalize(venv).save(run / "vecnormalize.npz")  # no model card: found beside the zip
    ctl = make_controller(str(run / "model.zip"))
    assert ctl.algo == "PPO" and ctl.obs_normalizer is not None
    obs = np.random.default_rng(2).uniform(-0.5, 0.5, size=(5, 7)).astype(np.float32)
    a, _ = ctl.predict(obs)
    ref, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_allclose(a, ref, rtol=1e-6)
    assert a.shape == (5, 1)
    venv.close()
