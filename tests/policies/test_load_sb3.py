"""The plain-SB3 route to a shipped policy (``shimmy_env.policies.load_sb3``): the SB3 model
and a VecNormalize (+ VecFrameStack) with the card's statistics give, step for step, the
actions of ``make_controller(name)`` on the same episodes, and nothing is unpickled."""

from __future__ import annotations

import copy
import pickle
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import shimmy_env

sb3 = pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")
torch.set_num_threads(1)

from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize  # noqa: E402

from shimmy_env.control import SB3Controller, make_controller  # noqa: E402
from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv  # noqa: E402
from shimmy_env.policies import load_sb3  # noqa: E402
from shimmy_env.resources import POLICY_NAMES, policy_path  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ("ppo_default", "ppo_realistic")
pytestmark = pytest.mark.skipif(not set(SHIPPED) <= set(POLICY_NAMES), reason="shipped policies missing")


def _reference_env(ctrl: SB3Controller, n_envs: int, seed: int, max_episode_steps: int = 1000) -> NLGShimmySB3VecEnv:
    """The policy's training env built directly from its card (the card's env_id is NLGShimmy-v0 for both)."""
    assert ctrl.env_id == shimmy_env.ENV_ID and ctrl.train_env_kwargs is not None
    return NLGShimmySB3VecEnv(num_envs=n_envs, seed=seed, max_episode_steps=max_episode_steps,
                              **ctrl.train_env_kwargs)


def _run_both(model, venv, ctrl: SB3Controller, ref, n_steps: int):  # type: ignore[no-untyped-def]
    """Step ``venv`` with ``model.predict`` and ``ref`` with ``ctrl.predict`` (raw observations,
    the frame buffer carried, reset at episode starts); returns both action and reward histories."""
    obs, raw = venv.reset(), ref.reset()
    state, start = None, np.ones(ref.num_envs, dtype=bool)
    acts, ref_acts, rews, ref_rews, dones = [], [], [], [], []
    for _ in range(n_steps):
        a, _ = model.predict(obs, deterministic=True)
        b, state = ctrl.predict(raw, state=state, episode_start=start, deterministic=True)
        obs, r, d, _ = venv.step(a)
        raw, rr, start, _ = ref.step(b)
        acts.append(a), ref_acts.append(b), rews.append(r), ref_rews.append(rr), dones.append(d)
    return (np.array(acts), np.array(ref_acts), np.array(rews), np.array(ref_rews), np.array(dones))


@pytest.mark.parametrize("name", SHIPPED)
def test_load_sb3_acts_as_make_controller_over_whole_episodes(name: str) -> None:
    model, venv = load_sb3(name, n_envs=4, seed=7)
    ctrl = make_controller(name)
    assert type(model).__name__ == ctrl.algo == "PPO"
    norm = venv.venv if ctrl.frame_stack > 1 else venv
    assert isinstance(norm, VecNormalize) and not norm.training and not norm.norm_reward and norm.norm_obs
    assert isinstance(venv, VecFrameStack) == (ctrl.frame_stack > 1)
    stats = ctrl.obs_normalizer
    assert stats is not None
    np.testing.assert_array_equal(norm.obs_rms.mean, stats.obs_mean)
    np.testing.assert_array_equal(norm.obs_rms.var, stats.obs_var)
    assert norm.obs_rms.count == stats.obs_count and norm.clip_obs == stats.clip_obs
    assert norm.epsilon == stats.epsilon
    n = 1000  # one whole episode per env (the registered time limit)
    a, b, r, rr, d = _run_both(model, venv, ctrl, _reference_env(ctrl, 4, 7), n)
    np.testing.assert_array_equal(a, b)  # bit-identical actions: same normalisation, same stacking
    np.testing.assert_array_equal(r, rr)
    assert d[-1].all()  # each env ran its episode to the time limit (or failed before)
    # the episode return through load_sb3 is the return through make_controller, and
    # plain PPO on raw observations (what PPO.load alone gives) acts differently
    returns = r.sum(axis=0)
    np.testing.assert_array_equal(returns, rr.sum(axis=0))
    if ctrl.frame_stack == 1:
        obs = venv.reset()
        raw = norm.get_original_obs()
        assert not np.array_equal(raw, obs)
        assert not np.array_equal(model.predict(raw, deterministic=True)[0], model.predict(obs, deterministic=True)[0])


@pytest.mark.parametrize("name", SHIPPED)
def test_load_sb3_around_a_given_env_across_resets(name: str) -> None:
    """``env=`` a user's VecEnv with a short time limit: three episodes per env, the frame
    stack reset at every autoreset as make_controller's buffer is."""
    ctrl = make_controller(name)
    model, venv = load_sb3(name, env=_reference_env(ctrl, 3, 11, max_episode_steps=100))
    a, b, r, rr, d = _run_both(model, venv, ctrl, _reference_env(ctrl, 3, 11, max_episode_steps=100), 300)
    assert d.sum() >= 3 * 3 - 3  # episodes ended (time limit or failure) and were reset
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(r, rr)


def test_load_sb3_around_a_gymnasium_env() -> None:
    """A single ``gym.make`` env goes into a DummyVecEnv: the same actions; the return agrees to
    float32 rounding only, because DummyVecEnv stores the rewards in a float32 buffer."""
    ctrl = make_controller("ppo_default")
    model, venv = load_sb3("ppo_default", env=gym.make(shimmy_env.ENV_ID, **ctrl.train_env_kwargs))
    assert isinstance((venv.venv.venv if ctrl.frame_stack > 1 else venv.venv), DummyVecEnv)
    venv.seed(5)
    obs = venv.reset()
    env = gym.make(shimmy_env.ENV_ID, **ctrl.train_env_kwargs)
    raw, _ = env.reset(seed=5)
    ret = ref_ret = ref_ret32 = 0.0
    state = None  # the controller's frame buffer
    for _ in range(400):
        a, _ = model.predict(obs, deterministic=True)
        b, state = ctrl.predict(raw[None], state=state, deterministic=True)
        np.testing.assert_array_equal(a, b)
        obs, r, d, _ = venv.step(a)
        raw, rr, te, tr, _ = env.step(b[0])
        assert r.dtype == np.float32 and r[0] == np.float32(rr)
        ret, ref_ret, ref_ret32 = ret + float(r[0]), ref_ret + rr, ref_ret32 + float(np.float32(rr))
        if te or tr:
            break
    assert ret == ref_ret32 and ret == pytest.approx(ref_ret, rel=1e-6)


def test_load_sb3_refuses_an_env_that_observes_otherwise() -> None:
    with pytest.raises(ValueError, match="observation space .* differs .*ppo_realistic"):
        load_sb3("ppo_realistic", env=NLGShimmySB3VecEnv(num_envs=2))  # state observations, not sensor
    with pytest.raises(ValueError, match="observation space .* differs"):
        load_sb3("ppo_default", env=gym.make(shimmy_env.REALISTIC_ENV_ID))
    with pytest.raises(ValueError, match="already wrapped in VecNormalize"):
        load_sb3("ppo_default", env=VecNormalize(NLGShimmySB3VecEnv(num_envs=1)))
    with pytest.raises(TypeError, match="Gymnasium vector env"):
        load_sb3("ppo_default", env=gym.make_vec(shimmy_env.ENV_ID, num_envs=2,
                                                   vectorization_mode="vector_entry_point"))
    with pytest.raises(TypeError, match="must be a Gymnasium env"):
        load_sb3("ppo_default", env=object())
    with pytest.raises(FileNotFoundError):
        load_sb3("no_such_policy")


def test_load_sb3_unpickles_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """Loading is pickle-free where ``VecNormalize.load`` on the shipped npz is not even possible."""
    with pytest.raises(pickle.UnpicklingError):
        VecNormalize.load(str(policy_path("ppo_default").with_name("vecnormalize.npz")),
                          NLGShimmySB3VecEnv(num_envs=1))
    import cloudpickle

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("load_sb3 unpickled something")

    for mod, attr in ((pickle, "load"), (pickle, "loads"), (cloudpickle, "loads"), (cloudpickle, "load")):
        monkeypatch.setattr(mod, attr, refuse)
    for name in SHIPPED:
        model, venv = load_sb3(name)
        assert venv.num_envs == 1 and model.predict(venv.reset(), deterministic=True)[0].shape == (1, 1)


def test_load_sb3_of_a_recurrent_run(tmp_path: Path) -> None:
    """A card with ``algo: ppo_lstm`` gives sb3-contrib's RecurrentPPO, whose predict carries its state."""
    pytest.importorskip("sb3_contrib")
    import yaml
    from sb3_contrib import RecurrentPPO

    from shimmy_env.resources import config_dir
    from shimmy_env.train import train

    raw = yaml.safe_load((config_dir() / "ppo_realistic.yaml").read_text())
    hp = raw["NLGShimmy-v0"]
    hp.pop("frame_stack")
    hp.update(n_timesteps=128, n_envs=2, n_steps=64, batch_size=64, n_epochs=1, policy="MlpLstmPolicy",
              policy_kwargs="dict(net_arch=[16], lstm_hidden_size=8, log_std_init=-1.0)")
    s = raw["shimmy_env"]
    s.pop("pretrain", None)
    s.update(algo="ppo_lstm", checkpoint_freq=None, progress_bar=False, max_episode_steps=100, max_wall_time_s=0.0)
    s["eval"] = {"freq": 10_000, "speeds_kmh": [150.0], "free_plays_rad": [1.0e-3], "ic_scales": [1.0]}
    run = train(copy.deepcopy(raw), run_dir=tmp_path / "run").run_dir
    model, venv = load_sb3(run, n_envs=2, seed=1)
    assert isinstance(model, RecurrentPPO) and isinstance(venv, VecNormalize)
    ctrl = SB3Controller(run / "model.zip")
    ref = _reference_env(ctrl, 2, 1)
    obs, raw_obs = venv.reset(), ref.reset()
    state = ref_state = None
    start = np.ones(2, dtype=bool)
    for _ in range(50):
        a, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
        b, ref_state = ctrl.predict(raw_obs, state=ref_state, episode_start=start, deterministic=True)
        np.testing.assert_array_equal(a, b)
        obs, _, start, _ = venv.step(a)
        raw_obs, _, _, _ = ref.step(b)


def test_docs_snippet_runs() -> None:
    """The runnable snippet of docs/sb3.md (the first python block) runs as written."""
    page = ROOT / "docs" / "sb3.md"
    if not page.is_file():
        pytest.skip("not a source checkout")
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)
    assert blocks, "docs/sb3.md has no python block"
    ns: dict[str, object] = {}
    exec(compile(blocks[0], str(page), "exec"), ns)  # noqa: S102 - the project's own page
    assert isinstance(ns.get("model"), sb3.PPO)
