"""State snapshot / restore of the core and the envs, and pickling of every adapter."""

from __future__ import annotations

import pickle
from typing import Any

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest

import shimmy_env  # noqa: F401
from shimmy_env.envs.core import CoreState, NLGShimmyCore
from shimmy_env.envs.realistic import REALISTIC

# v0, and the realistic track (runway track on) with a two-step measurement delay and noise
CASES = {
    "v0": ("NLGShimmy-v0", {}),
    "realistic_delay": ("NLGShimmyRealistic-v0", {"measurement_delay_steps": 2}),
}


def _actions(n: int, seed: int = 0, width: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (n, width)).astype(np.float32)


def _run(env: Any, acts: np.ndarray) -> list[tuple[bytes, float, bool, bool, dict[str, Any]]]:
    """(observation bytes, reward, terminated, truncated, info) of every step."""
    out = []
    for a in acts:
        obs, r, term, trunc, info = env.step(a)
        out.append((np.asarray(obs).tobytes(), r, term, trunc, info))
    return out


def _same(a: Any, b: Any) -> bool:
    """Exact equality, bit for bit, of nested lists / tuples / dicts of arrays and numbers."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, dict):
        return isinstance(b, dict) and list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and repr(a) == repr(b)  # repr of a float is exact (and compares NaN)


@pytest.mark.parametrize("case", list(CASES))
def test_snapshot_restore_continues_bit_identically(case: str) -> None:
    env_id, kw = CASES[case]
    env = gym.make(env_id, **kw)
    env.reset(seed=7, options={"speed_kmh": 180.0, "free_play_rad": 1e-3})
    acts = _actions(80)
    _run(env, acts[:25])
    u = env.unwrapped
    state = u.get_state()
    assert isinstance(state, CoreState) and state.num_envs == 1 and state.steps[0] == 25.0
    assert state.held.shape[0] == kw.get("measurement_delay_steps", 0)
    first = _run(env, acts[25:])
    assert u.core.steps[0] == 80.0
    u.set_state(state)
    assert u.core.steps[0] == 25.0
    again = _run(u, acts[25:])
    assert _same(first, again)
    # the state was not changed by restoring it, and can be restored again
    u.set_state(state)
    assert _same(first, _run(u, acts[25:]))
    # a restored state differs from the run's end (the test compares a real rewind)
    assert first[0][0] != first[-1][0]


def test_state_arrays_are_frozen_copies() -> None:
    core = NLGShimmyCore(3, REALISTIC, measurement_delay_steps=1)
    core.seed_rows(range(3), [0, 1, 2])
    core.reset_rows(np.arange(3))
    s = core.snapshot([2, 0])
    assert s.num_envs == 2 and np.array_equal(s.x, core.states()[[2, 0]])
    with pytest.raises(ValueError):
        s.x[0, 0] = 1.0
    core.step(np.zeros(3, dtype=np.float32))
    assert not np.array_equal(s.x, core.states()[[2, 0]])  # a copy, not a view


def test_rng_state_is_in_the_state() -> None:
    """After a restore the next reset (no seed) draws what the first run's next reset drew, and
    the sensor noise of the new episode is the same."""
    env = gym.make("NLGShimmyRealistic-v0")
    env.reset(seed=11)
    acts = _actions(30, seed=1)
    _run(env, acts[:10])
    u = env.unwrapped
    state = u.get_state()
    obs1, info1 = env.reset()
    run1 = _run(env, acts[10:])
    # draw something else from the generator, then restore
    env.reset()
    env.reset(seed=99)
    u.set_state(state)
    obs2, info2 = env.reset()
    assert obs1.tobytes() == obs2.tobytes() and info1 == info2
    assert _same(run1, _run(env, acts[10:]))
    assert u.np_random is u.core.rngs[0]


def test_one_state_seeds_b_identical_rows() -> None:
    B = 5
    single = gym.make("NLGShimmyRealistic-v0", measurement_delay_steps=3).unwrapped
    single.reset(seed=4, options={"speed_kmh": 150.0, "free_play_rad": 5e-4})
    for a in _actions(40, seed=2):
        single.step(a)
    state = single.get_state()
    venv = gym.make_vec("NLGShimmyRealistic-v0", num_envs=B, vectorization_mode="vector_entry_point",
                        measurement_delay_steps=3)
    venv.reset(seed=0)
    u = venv.unwrapped
    u.set_state(state)
    rows = u.get_state()
    for f in ("x", "coef", "V", "c_sh", "acc", "obs", "ic_scale"):
        arr = getattr(rows, f)
        assert all(np.array_equal(arr[i], getattr(state, f)[0]) for i in range(B)), f
    assert np.array_equal(rows.E, np.repeat(state.E, B, axis=1))
    assert np.array_equal(rows.held, np.repeat(state.held, B, axis=1))
    assert all(r == state.rng_states[0] for r in rows.rng_states)
    assert len({id(g) for g in u.core.rngs}) == B  # every row has its own generator
    acts = _actions(50, seed=3)
    ref = _run(single, acts)
    for k, a in enumerate(acts):
        obs, rew, term, trunc, info = venv.step(np.repeat(a[None], B, axis=0))
        assert all(obs[i].tobytes() == obs[0].tobytes() for i in range(B))
        assert np.all(rew == rew[0]) and np.all(info["C_Sh"] == info["C_Sh"][0])
        # and every row is the single env continuing from the state
        assert obs[0].tobytes() == ref[k][0] and rew[0] == ref[k][1]
        assert info["hub_accel_absmax_g"][0] == ref[k][4]["hub_accel_absmax_g"]


def test_k_rows_into_k_rows_leaves_other_rows() -> None:
    core = NLGShimmyCore(4)
    core.seed_rows(range(4), [0, 1, 2, 3])
    core.reset_rows(np.arange(4))
    s = core.snapshot([0, 1])
    before = core.snapshot([2, 3])
    core.restore([3, 2], s)
    after = core.snapshot()
    assert np.array_equal(after.x[3], s.x[0]) and np.array_equal(after.x[2], s.x[1])
    assert np.array_equal(after.x[:2], s.x) and not np.array_equal(after.x[2:], before.x)
    with pytest.raises(ValueError, match="cannot be restored into 3 rows"):
        core.restore([0, 1, 2], s)
    with pytest.raises(ValueError, match="distinct env indices"):
        core.restore([0, 0], s)
    with pytest.raises(ValueError, match="observation mode or measurement delay"):
        NLGShimmyCore(2, REALISTIC).restore([0, 1], s)
    with pytest.raises(ValueError, match="measurement delay"):
        NLGShimmyCore(2, measurement_delay_steps=1).restore([0, 1], s)


def test_vector_set_state_keeps_the_pending_autoreset() -> None:
    """A state taken right after an episode ended is autoreset by the next step, as the run it
    was taken from."""
    venv = gym.make_vec("NLGShimmy-v0", num_envs=3, vectorization_mode="vector_entry_point",
                        max_episode_steps=5)
    venv.reset(seed=1)
    acts = _actions(12, seed=4, width=3)[..., None]
    for a in acts[:5]:
        venv.step(a)  # the 5th step truncates every env
    u = venv.unwrapped
    state = u.get_state()
    first = _run(venv, acts[5:])
    u.set_state(state)
    again = _run(venv, acts[5:])
    assert _same(first, again)
    assert first[0][1].tolist() == [0.0, 0.0, 0.0]  # the autoreset step: reward 0
    assert first[1][1].tolist() != [0.0, 0.0, 0.0]


# ---------------------------------------------------------------------------- pickling
DUMPS = {"pickle": pickle.dumps, "cloudpickle": cloudpickle.dumps}


@pytest.mark.parametrize("dumps", list(DUMPS))
@pytest.mark.parametrize("env_id", ["NLGShimmy-v0", "NLGShimmyRealistic-v0"])
def test_single_env_pickles_and_continues(env_id: str, dumps: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=3)
    acts = _actions(60, seed=5)
    _run(env, acts[:20])
    clone = pickle.loads(DUMPS[dumps](env))
    assert type(clone.unwrapped) is type(env.unwrapped) and clone.unwrapped.core is not env.unwrapped.core
    assert _same(_run(env, acts[20:]), _run(clone, acts[20:]))
    # the clone's next reset (no seed) continues too
    (o1, i1), (o2, i2) = env.reset(), clone.reset()
    assert o1.tobytes() == o2.tobytes() and i1 == i2
    assert clone.unwrapped.np_random is clone.unwrapped.core.rngs[0]


@pytest.mark.parametrize("dumps", list(DUMPS))
@pytest.mark.parametrize("env_id", ["NLGShimmy-v0", "NLGShimmyRealistic-v0"])
def test_vector_env_pickles_and_continues(env_id: str, dumps: str) -> None:
    venv = gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point", max_episode_steps=30)
    venv.reset(seed=8)
    acts = _actions(70, seed=6, width=4)[..., None]
    _run(venv, acts[:29])  # the next step truncates: the clone must autoreset as the original
    clone = pickle.loads(DUMPS[dumps](venv))
    assert _same(_run(venv, acts[29:]), _run(clone, acts[29:]))


@pytest.mark.parametrize("dumps", list(DUMPS))
def test_sb3_adapter_pickles_and_continues(dumps: str) -> None:
    pytest.importorskip("stable_baselines3")
    from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv

    venv = NLGShimmySB3VecEnv(3, max_episode_steps=25, seed=2, step_info=True, config=REALISTIC)
    venv.reset()
    acts = _actions(60, seed=7, width=3)

    def run(v: Any, a: np.ndarray) -> list[Any]:
        out = []
        for x in a:
            obs, rew, done, infos = v.step(x[:, None])
            out.append((obs, rew, done, infos))
        return out

    run(venv, acts[:20])
    clone = pickle.loads(DUMPS[dumps](venv))
    first, again = run(venv, acts[20:]), run(clone, acts[20:])
    assert _same(first, again)
    assert any("terminal_observation" in i for step in first for i in step[3])  # an episode end was crossed


def test_core_pickles_unstarted_and_started() -> None:
    core = NLGShimmyCore(2, REALISTIC)
    assert pickle.loads(pickle.dumps(core)).started is False
    core.seed_rows(range(2), [5, 6])
    core.reset_rows(np.arange(2))
    clone = pickle.loads(pickle.dumps(core))
    a = np.array([0.3, -0.2], dtype=np.float32)
    o1, out1, f1, _ = core.step(a)
    o2, out2, f2, _ = clone.step(a)
    assert o1.tobytes() == o2.tobytes() and np.array_equal(out1, out2) and np.array_equal(f1, f2)


@pytest.mark.slow
def test_subproc_vec_env_of_built_envs() -> None:
    """SB3's SubprocVecEnv (cloudpickle through a forkserver) runs two already-built realistic
    envs in workers, step for step as the same envs in-process (about 15 s: the workers import
    the package)."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    envs = [gym.make("NLGShimmyRealistic-v0") for _ in range(2)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    copies = [pickle.loads(pickle.dumps(e)) for e in envs]
    sub = SubprocVecEnv([(lambda e=e: e) for e in envs], start_method="forkserver")
    try:
        ref = DummyVecEnv([(lambda e=e: e) for e in copies])
        sub.seed(3)
        ref.seed(3)
        assert np.array_equal(sub.reset(), ref.reset())
        for a in _actions(40, seed=9, width=2):
            o1, r1, d1, _ = sub.step(a[:, None])
            o2, r2, d2, _ = ref.step(a[:, None])
            assert np.array_equal(o1, o2) and np.array_equal(r1.astype(np.float32), r2) and np.array_equal(d1, d2)
    finally:
        sub.close()


def test_repeat_seeds_copies_of_each_env() -> None:
    src = NLGShimmyCore(2, REALISTIC, measurement_delay_steps=1)
    src.seed_rows(range(2), [3, 4])
    src.reset_rows(np.arange(2))
    src.step(np.array([0.2, -0.4]))
    s = src.snapshot().repeat(3)
    assert s.num_envs == 6 and s.held.shape[1] == 6 and s.E.shape[1] == 6
    with pytest.raises(ValueError, match="integer >= 1"):
        src.snapshot().repeat(0)
    dst = NLGShimmyCore(6, REALISTIC, measurement_delay_steps=1)
    dst.restore(None, s)
    obs, out, _, _ = dst.step(np.zeros(6))
    ref, rout, _, _ = src.step(np.zeros(2))
    obs, ref = obs.reshape(6, -1), ref.reshape(2, -1)
    for i in range(6):
        assert obs[i].tobytes() == ref[i // 3].tobytes() and np.array_equal(out[:, i], rout[:, i // 3])
