"""Tests of the native vector env and the SB3 VecEnv adapter of NLGShimmy-v0."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import shimmy_env  # noqa: F401
from shimmy_env.envs import INFO_KEYS, NLGShimmyVectorEnv

N = 6


def actions_for(n_steps: int, n_envs: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.3, 1.3, size=(n_steps, n_envs, 1)).astype(np.float32)  # some out of range


def single_rollouts(seed0: int, acts: np.ndarray, max_steps: int, **kwargs: object) -> list[list[tuple]]:
    """Per env i: (obs, reward, terminated, truncated) of a single env seeded seed0 + i,
    stepped with acts[:, i] and reset (no seed) whenever an episode ends."""
    out = []
    for i in range(acts.shape[1]):
        env = gym.make("NLGShimmy-v0", max_episode_steps=max_steps, **kwargs)
        obs, _ = env.reset(seed=seed0 + i)
        seq = [(obs, 0.0, False, False)]
        done = False
        for k in range(acts.shape[0]):
            if done:  # what the vector env does on the step after an episode end
                obs, _ = env.reset()
                seq.append((obs, 0.0, False, False))
                done = False
                continue
            obs, r, term, trunc, _ = env.step(acts[k, i])
            seq.append((obs, r, term, trunc))
            done = term or trunc
        out.append(seq)
    return out


def test_make_vec_entry_point_and_metadata() -> None:
    env = gym.make_vec("NLGShimmy-v0", num_envs=N, vectorization_mode="vector_entry_point")
    u = env.unwrapped
    assert isinstance(u, NLGShimmyVectorEnv)
    assert u.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert u.max_episode_steps == 1000  # from the registration
    assert u.single_action_space == gym.spaces.Box(-1, 1, (1,), np.float32)
    assert u.observation_space.shape == (N, 7) and u.action_space.shape == (N, 1)
    assert u.single_observation_space == gym.make("NLGShimmy-v0").observation_space
    obs, info = env.reset(seed=0)
    assert obs.shape == (N, 7) and obs.dtype == np.float32
    assert info["speed_kmh"].shape == (N,) and info["_speed_kmh"].all()
    assert u.speeds_mps.shape == (N,) and u.free_plays_rad.shape == (N,)
    assert u.codec is u.core.codec and (u.c_min, u.c_max) == (0.0, 200.0)


@pytest.mark.parametrize("kwargs", [{}, {"observation_mode": "sensor", "sensor_noise": {"theta_dot_radps": 0.1},
                                         "disturbance_rate_hz": 20.0, "actuator_tau_s": 0.005},
                                    {"focus": {"fraction": 0.5}}])
def test_vector_matches_single_envs_across_autoreset(kwargs: dict) -> None:
    max_steps, n_steps, seed0 = 30, 75, 100
    acts = actions_for(n_steps, N)
    venv = gym.make_vec("NLGShimmy-v0", num_envs=N, vectorization_mode="vector_entry_point",
                        max_episode_steps=max_steps, **kwargs)
    obs, _ = venv.reset(seed=seed0)
    vseq = [(obs, np.zeros(N), np.zeros(N, bool), np.zeros(N, bool))]
    for k in range(n_steps):
        obs, r, term, trunc, info = venv.step(acts[k])
        vseq.append((obs, r, term, trunc))
        assert set(INFO_KEYS) <= set(info) and info["_C_Sh"].all()
    singles = single_rollouts(seed0, acts, max_steps, **kwargs)
    n_trunc = 0
    for i in range(N):
        for k in range(n_steps + 1):
            so, sr, st, str_ = singles[i][k]
            vo, vr, vt, vtr = vseq[k]
            np.testing.assert_allclose(vo[i], so, rtol=1e-6, atol=1e-7, err_msg=f"env {i} step {k}")
            assert vr[i] == pytest.approx(sr, rel=1e-9, abs=1e-12)
            assert (bool(vt[i]), bool(vtr[i])) == (st, str_)
            n_trunc += bool(vtr[i])
    assert n_trunc == 2 * N  # two truncations per env in 75 steps (30 + 1 autoreset step + 30)


def test_vector_options_reset_mask_and_terminations() -> None:
    venv = NLGShimmyVectorEnv(num_envs=4, max_episode_steps=1000, theta_limit_rad=0.05)
    venv.reset(seed=0, options={"speed_kmh": [100.0, 150.0, 390.0, 390.0], "free_play_rad": 1e-3,
                                "ic_scale": 5.0})
    np.testing.assert_allclose(venv.speeds_mps * 3.6, [100.0, 150.0, 390.0, 390.0])
    a = np.full((4, 1), -1.0, dtype=np.float32)  # no damping: envs 2, 3 diverge
    ended_at = {}
    for k in range(1000):
        obs, r, term, trunc, info = venv.step(a)
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))
        for i in np.flatnonzero(term):
            ended_at.setdefault(int(i), k)
            assert info["failed"][i] == 1.0 and info["reward_terms"]["failure"][i] < 0
        if len(ended_at) == 2:
            break
    assert set(ended_at) == {2, 3}
    # next step: the terminated envs are reset (reward 0, not terminated), the others go on
    obs, r, term, trunc, info = venv.step(a)
    for i in ended_at:
        if ended_at[i] == k:
            assert r[i] == 0.0 and not term[i] and venv.core.steps[i] == 0
    before = venv.states
    venv.reset(options={"reset_mask": np.array([True, False, False, False]), "speed_kmh": 33.0})
    after = venv.states
    np.testing.assert_array_equal(before[1:], after[1:])
    assert venv.speeds_mps[0] * 3.6 == pytest.approx(33.0)
    with pytest.raises(ValueError):
        venv.reset(options={"speed_kmh": [1.0, 2.0]})
    with pytest.raises(ValueError, match="not finite"):
        venv.step(np.full((4, 1), np.nan, dtype=np.float32))


def test_vector_render_and_large_batch() -> None:
    venv = NLGShimmyVectorEnv(num_envs=256, render_mode="rgb_array")
    venv.reset(seed=1)
    for _ in range(5):
        obs, r, *_ = venv.step(np.zeros((256, 1), dtype=np.float32))
    (frame,) = venv.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3
    assert obs.shape == (256, 7) and venv.observation_space.contains(obs)
    venv.close()


# ---------------------------------------------------------------------------- SB3 adapter
@pytest.fixture(scope="module")
def sb3() -> object:
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    from shimmy_env.envs import sb3_vec

    return sb3_vec


def test_sb3_vecenv_same_step_autoreset_matches_single(sb3: object) -> None:
    max_steps, n_steps, seed0 = 20, 45, 7
    venv = sb3.NLGShimmySB3VecEnv(num_envs=3, max_episode_steps=max_steps)  # type: ignore[attr-defined]
    venv.seed(seed0)
    obs = venv.reset()
    acts = actions_for(n_steps, 3, seed=1)
    # single envs with SB3 semantics: reset immediately when done
    singles = []
    for i in range(3):
        env = gym.make("NLGShimmy-v0", max_episode_steps=max_steps)
        o, _ = env.reset(seed=seed0 + i)
        seq = [(o, None, None)]
        for k in range(n_steps):
            o, r, term, trunc, _ = env.step(acts[k, i])
            final = None
            if term or trunc:
                final = (o, trunc and not term)
                o, _ = env.reset()
            seq.append((o, r, final))
        singles.append(seq)
    for i in range(3):
        np.testing.assert_allclose(obs[i], singles[i][0][0], rtol=1e-6, atol=1e-7)
    n_done = 0
    for k in range(n_steps):
        obs, rew, dones, infos = venv.step(acts[k])
        assert rew.dtype == np.float32 and dones.dtype == bool and len(infos) == 3
        for i in range(3):
            so, sr, final = singles[i][k + 1]
            np.testing.assert_allclose(obs[i], so, rtol=1e-6, atol=1e-7)
            assert rew[i] == pytest.approx(sr, rel=1e-6)
            assert bool(dones[i]) == (final is not None)
            if final is not None:
                n_done += 1
                np.testing.assert_allclose(infos[i]["terminal_observation"], final[0], rtol=1e-6, atol=1e-7)
                assert infos[i]["TimeLimit.truncated"] is True and final[1]
    assert n_done == 2 * 3


def test_sb3_vecenv_api_and_learning_smoke(sb3: object) -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    venv = sb3.NLGShimmySB3VecEnv(num_envs=4, max_episode_steps=64, seed=0,  # type: ignore[attr-defined]
                                  step_info=True)
    assert venv.get_attr("c_max") == [200.0] * 4
    assert len(venv.get_attr("speed_mps")) == 4
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 4
    with pytest.raises(AttributeError):
        venv.get_attr("no_such_attribute")
    venv.set_options({"speed_kmh": 150.0})
    venv.reset()
    assert venv.get_attr("speed_mps") == pytest.approx([150.0 / 3.6] * 4)
    _, _, _, infos = venv.step(np.zeros((4, 1), dtype=np.float32))
    assert "reward_terms" in infos[0] and infos[0]["C_Sh"] == 100.0
    env = VecNormalize(VecMonitor(venv))
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    assert env.venv.episode_count >= 4  # VecMonitor saw the episodes end  # type: ignore[attr-defined]


def test_large_batch_driver_matches_single_envs() -> None:
    """Batches >= 128 run the integrator's block-major driver: still the same trajectories."""
    B, n_steps, seed0 = 130, 40, 500
    acts = actions_for(n_steps, B, seed=3)
    venv = NLGShimmyVectorEnv(num_envs=B, max_episode_steps=1000)
    venv.reset(seed=seed0)
    V = [venv.step(acts[k]) for k in range(n_steps)]
    for i in (0, 63, 64, 129):
        env = gym.make("NLGShimmy-v0")
        env.reset(seed=seed0 + i)
        for k in range(n_steps):
            o, r, *_ = env.step(acts[k, i])
            np.testing.assert_allclose(V[k][0][i], o, rtol=1e-6, atol=1e-7, err_msg=f"env {i} step {k}")
            assert V[k][1][i] == pytest.approx(r, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("mode", ["state", "sensor"])
def test_large_batch_matches_single_envs(mode: str) -> None:
    """Large batches run the physics' block driver (B >= 128; formerly also a fused
    pre/physics/post kernel, removed): the same steps as single envs (serial driver), to
    round-off (the compiler may fuse multiply-adds differently), with actuator lag, rate
    limit, disturbances, a speed profile, sensor noise, terminations and truncations in
    the run."""
    B, n_steps, seed0 = 200, 30, 7
    acts = actions_for(n_steps, B, seed=11) * 1.5  # some out of range (clipped)
    kw = dict(observation_mode=mode, actuator_tau_s=0.004, rate_limit=5e4,
              disturbance_rate_hz=50.0, theta_limit_rad=0.02, speed_profile="landing",
              sensor_noise={"hub_accel_g": 0.01, "theta_rad": 1e-5, "theta_dot_radps": 1e-3})
    ic = np.linspace(-60.0, 60.0, B)
    venv = NLGShimmyVectorEnv(num_envs=B, max_episode_steps=12, **kw)
    venv.reset(seed=seed0, options={"ic_scale": ic})
    res = [venv.step(acts[k]) for k in range(n_steps)]
    for i in range(B):
        env = gym.make("NLGShimmy-v0", max_episode_steps=12, **kw)
        env.reset(seed=seed0 + i, options={"ic_scale": float(ic[i])})
        done = False
        for k, (o1, r1, t1, tr1, i1) in enumerate(res):
            if done:  # the vector env's next-step autoreset
                o2, _ = env.reset()
                r2, t2, tr2, i2 = 0.0, False, False, None
                done = False
            else:
                o2, r2, t2, tr2, i2 = env.step(acts[k, i])
                done = t2 or tr2
            msg = f"env {i} step {k}"
            np.testing.assert_allclose(o1[i], o2, rtol=1e-6, atol=1e-7, err_msg=msg)  # float32 observations
            np.testing.assert_allclose(r1[i], r2, rtol=1e-9, atol=1e-12, err_msg=msg)
            assert (t1[i], tr1[i]) == (t2, tr2), msg
            if i2 is not None:
                for key in INFO_KEYS:
                    np.testing.assert_allclose(i1[key][i], i2[key], rtol=1e-9, atol=1e-12, err_msg=f"{msg} {key}")
    assert any(t.any() for _, _, t, _, _ in res), "no physical failure exercised"
    assert any(tr.any() for _, _, _, tr, _ in res), "no truncation exercised"


def test_large_batch_step_rejects_non_finite_action_without_change() -> None:
    venv = NLGShimmyVectorEnv(num_envs=130)  # B >= 128: the physics' block driver
    venv.reset(seed=0)
    x0 = venv.states
    a = np.zeros((130, 1), dtype=np.float32)
    a[77] = np.nan
    with pytest.raises(ValueError, match=r"action\[77\]"):
        venv.step(a)
    np.testing.assert_array_equal(venv.states, x0)
    a[77] = 0.0
    obs, *_ = venv.step(a.astype(np.float64))  # the float64 entry point
    assert np.all(np.isfinite(obs))


@pytest.mark.parametrize("B", [4, 130])  # the serial physics driver and the block driver
def test_core_step_fills_an_out_from_new_out_and_rejects_others(B: int) -> None:
    from shimmy_env.envs.core import NLGShimmyCore

    core = NLGShimmyCore(B)
    core.reset_rows(np.arange(B))
    a = np.zeros(B, dtype=np.float32)
    out = core.new_out()
    _, out_ret, _, _ = core.step(a, out)
    assert out_ret is out and np.all(np.isfinite(out)) and np.all(out[0] <= 0.0)  # rewards are <= 0
    with pytest.raises(ValueError, match="new_out"):
        core.step(a, np.zeros_like(out))
