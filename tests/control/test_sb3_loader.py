"""The pickle-free SB3 policy loader: model card, normalisation statistics, packaged names,
and proof that no pickled code runs on the default path."""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import shimmy_env  # noqa: F401  (registers NLGShimmy-v0)
from shimmy_env.control import (
    MODEL_CARD_FORMAT,
    ModelCard,
    ModelCardError,
    NormalizationSpec,
    NormalizationStats,
    make_controller,
    parse_spec,
    valid_specs,
)
from shimmy_env.resources import POLICY_NAMES, policy_path

SHIPPED = "ppo_default"
needs_shipped = pytest.mark.skipif(SHIPPED not in POLICY_NAMES, reason="no shipped policy")


class _WritesMarker:
    """Unpickling this creates the file ``path`` (``open(path, "w")``): proof that pickled code ran."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (open, (self.path, "w"))


def _sb3():  # type: ignore[no-untyped-def]
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    return pytest.importorskip("stable_baselines3")


def _obs_batch(n: int = 64, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    low = np.array([-1, -1, -1, -1, -1, 0, 0], dtype=np.float64)
    high = np.array([1, 1, 1, 1, 1, 1.1111112, 1], dtype=np.float64)
    return rng.uniform(low, high, size=(n, 7)).astype(np.float32)


def _copy_shipped(dst: Path, *, card: bool = True, npz: bool = True) -> Path:
    src = policy_path(SHIPPED).parent
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy(src / "model.zip", dst / "model.zip")
    if card:
        shutil.copy(src / "model_card.json", dst / "model_card.json")
    if npz:
        shutil.copy(src / "vecnormalize.npz", dst / "vecnormalize.npz")
    return dst / "model.zip"


# ---------------------------------------------------------------------------- model card
def _card() -> ModelCard:
    return ModelCard(algo="ppo", policy="MlpPolicy", env_id="NLGShimmy-v0", env_kwargs={"reward": {"effort": 0.3}},
                     frame_stack=2, normalization=NormalizationSpec(), n_timesteps=1000, seed=3,
                     package_version="0.1.0", git_sha=None, config_name="ppo")


def test_model_card_round_trip_and_format(tmp_path: Path) -> None:
    card = _card()
    p = card.write(tmp_path / "model_card.json")
    d = json.loads(p.read_text())
    assert d["format"] == MODEL_CARD_FORMAT == "shimmy_env.model_card/1"
    assert list(d)[:7] == ["format", "algo", "policy", "env_id", "env_kwargs", "frame_stack", "normalization"]
    assert d["normalization"] == {"file": "vecnormalize.npz", "norm_obs": True, "norm_reward": False,
                                  "clip_obs": 10.0, "epsilon": 1e-08}
    assert ModelCard.read(p) == card
    # keys of a newer writer are kept, not lost
    d["trained_by"] = "someone"
    again = ModelCard.from_dict(d)
    assert again.extra == {"trained_by": "someone"} and again.to_dict()["trained_by"] == "someone"


@pytest.mark.parametrize("key,value,match", [
    ("format", "shimmy_env.model_card/0", "format"),
    ("frame_stack", 0, "frame_stack"),
    ("frame_stack", 2.5, "frame_stack"),
    ("algo", None, "algo"),
    ("env_kwargs", [1], "env_kwargs"),
    ("normalization", {"file": "../x.npz", "norm_obs": True, "norm_reward": False, "clip_obs": 10.0,
                       "epsilon": 1e-8}, "file"),
    ("normalization", {"file": "v.npz", "norm_obs": True, "norm_reward": False, "clip_obs": -1.0,
                       "epsilon": 1e-8}, "clip_obs"),
    ("seed", "0", "seed"),
])
def test_model_card_errors_name_the_key(key: str, value: object, match: str) -> None:
    d = _card().to_dict()
    d[key] = value
    with pytest.raises(ModelCardError, match=match):
        ModelCard.from_dict(d, "card.json")


def test_model_card_writer_checks_as_the_reader_and_writes_plain_json(tmp_path: Path) -> None:
    # a card the reader would refuse is not written
    for bad in (replace(_card(), frame_stack=0), replace(_card(), seed=-1),
                replace(_card(), normalization=NormalizationSpec(file="sub/v.npz"))):
        with pytest.raises(ModelCardError):
            bad.write(tmp_path / "bad.json")
        assert not (tmp_path / "bad.json").exists()
    # YAML / numpy values become plain JSON (tuples -> lists, numpy scalars -> numbers)
    card = replace(_card(), env_kwargs={"speed_range_kmh": (10.0, np.float64(310.0)), "n": np.int64(3)})
    d = json.loads(card.write(tmp_path / "model_card.json").read_text())
    assert d["env_kwargs"] == {"speed_range_kmh": [10.0, 310.0], "n": 3}
    assert type(d["env_kwargs"]["n"]) is int
    assert ModelCard.read(tmp_path / "model_card.json").env_kwargs == d["env_kwargs"]


def test_normalization_stats_npz_round_trip_and_card_check(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    s = NormalizationStats(obs_mean=rng.normal(size=7), obs_var=rng.uniform(0.1, 1, 7), obs_count=123.0,
                           ret_mean=np.float64(-3.0), ret_var=np.float64(4.0), ret_count=99.0, clip_obs=5.0,
                           epsilon=1e-6)
    p = s.save(tmp_path / "vecnormalize.npz")
    with np.load(p, allow_pickle=False) as z:  # plain arrays only
        assert sorted(z.files) == sorted(["obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count",
                                          "clip_obs", "epsilon"])
    t = NormalizationStats.load(p, s.spec())
    np.testing.assert_array_equal(t.obs_mean, s.obs_mean)
    np.testing.assert_array_equal(t.obs_var, s.obs_var)
    assert (t.obs_count, t.clip_obs, t.epsilon) == (123.0, 5.0, 1e-6)
    obs = rng.uniform(-3, 3, size=(10, 7)).astype(np.float32)
    np.testing.assert_array_equal(t.normalize_obs(obs), s.normalize_obs(obs))
    assert np.abs(t.normalize_obs(100 * obs)).max() == 5.0  # clipped
    with pytest.raises(ModelCardError, match="clip_obs"):
        NormalizationStats.load(p, NormalizationSpec(clip_obs=10.0, epsilon=1e-6))


def test_normalization_matches_vecnormalize_exactly() -> None:
    _sb3()
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("NLGShimmy-v0")]), norm_reward=False)
    venv.reset()
    for _ in range(30):
        venv.step(np.array([venv.action_space.sample()]))
    stats = NormalizationStats.from_vecnormalize(venv)
    obs = _obs_batch(200, seed=5) * 3.0
    np.testing.assert_array_equal(stats.normalize_obs(obs), venv.normalize_obs(obs))
    assert stats.spec() == NormalizationSpec(norm_obs=True, norm_reward=False, clip_obs=venv.clip_obs,
                                             epsilon=venv.epsilon)
    venv.close()
    # the card records the reward switch of the VecNormalize the statistics come from
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("NLGShimmy-v0")]), norm_reward=True, clip_obs=5.0)
    stats = NormalizationStats.from_vecnormalize(venv)
    assert stats.norm_reward and stats.spec() == NormalizationSpec(norm_reward=True, clip_obs=5.0)
    venv.close()


# ---------------------------------------------------------------------------- packaged policy
@needs_shipped
def test_packaged_policy_by_name(monkeypatch: pytest.MonkeyPatch) -> None:
    _sb3()
    import cloudpickle

    def refuse(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise AssertionError("a pickle was loaded")

    # nothing on the default path unpickles (torch.load with weights_only=True has its own unpickler)
    monkeypatch.setattr(cloudpickle, "loads", refuse)
    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    assert parse_spec(SHIPPED) == ("sb3", {})
    assert SHIPPED in valid_specs()
    ctl = make_controller(SHIPPED)
    assert ctl.spec == SHIPPED and ctl.algo == "PPO" and ctl.path == policy_path(SHIPPED)
    card = ctl.model_card
    from shimmy_env.train.config import load

    packaged = load("ppo").hyperparams  # the packaged ppo config trained the shipped policy
    assert card is not None and card.env_id == "NLGShimmy-v0" and card.config_name == "ppo"
    assert card.frame_stack == packaged["frame_stack"] and dict(card.env_kwargs) == packaged["env_kwargs"]
    assert ctl.train_env_kwargs == dict(card.env_kwargs) and "reward" in ctl.train_env_kwargs
    assert ctl.vecnormalize_path is not None and ctl.vecnormalize_path.name == "vecnormalize.npz"
    assert ctl.observation_shape == (7,) and ctl.fingerprint.startswith(f"{SHIPPED}#sha1:")
    a, state = ctl.predict(_obs_batch())
    assert a.shape == (64, 1) and a.dtype == np.float32 and np.all(np.abs(a) <= 1.0)
    assert state is None if card.frame_stack == 1 else state.shape == (64, 7 * card.frame_stack)  # frame buffer
    # the same model by path and by folder
    by_path = make_controller(str(ctl.path))
    np.testing.assert_array_equal(by_path.predict(_obs_batch())[0], a)
    assert not (policy_path(SHIPPED).parent / "vecnormalize.pkl").exists()


def test_unknown_policy_name_lists_the_packaged_ones() -> None:
    with pytest.raises(ValueError) as e:
        make_controller("ppo_nonexistent")
    assert "packaged policy" in str(e.value)


# ---------------------------------------------------------------------------- pickle refusal
@needs_shipped
def test_pickle_beside_a_model_is_not_loaded_by_default(tmp_path: Path) -> None:
    _sb3()
    marker = tmp_path / "PWNED"
    model = _copy_shipped(tmp_path / "run", card=False, npz=False)
    (model.parent / "vecnormalize.pkl").write_bytes(pickle.dumps(_WritesMarker(marker)))
    # no card, no npz, a pkl beside the model: a clear error, no code run
    with pytest.raises(ValueError, match=r"pickle.*trust_pickle"):
        make_controller(str(model))
    from shimmy_env.control import SB3Controller

    with pytest.raises(ValueError, match="trust_pickle"):
        SB3Controller(model, vecnormalize=model.parent / "vecnormalize.pkl")
    # a card naming a pkl is refused the same way
    card = ModelCard.read(policy_path(SHIPPED).with_name("model_card.json"))
    assert card.normalization is not None
    pkl_card = replace(card, normalization=replace(card.normalization, file="vecnormalize.pkl"))
    pkl_card.write(model.with_name("model_card.json"))
    with pytest.raises(ValueError, match="trust_pickle"):
        SB3Controller(model)
    # with a card and its npz, a stray pkl is simply ignored
    _copy_shipped(model.parent)
    ctl = SB3Controller(model)
    assert ctl.vecnormalize_path == model.with_name("vecnormalize.npz")
    assert not marker.exists()
    # the crafted pickle is live: trusting it runs it (and then fails, it is no VecNormalize)
    (model.parent / "model_card.json").unlink()
    (model.parent / "vecnormalize.npz").unlink()
    with pytest.raises((TypeError, AttributeError)):
        SB3Controller(model, trust_pickle=True)
    assert marker.exists()


@needs_shipped
def test_serialized_entries_of_the_zip_are_never_deserialised(tmp_path: Path) -> None:
    sb3 = _sb3()
    marker = tmp_path / "PWNED"
    src = _copy_shipped(tmp_path / "src")
    run = tmp_path / "run"
    run.mkdir()
    for f in ("model_card.json", "vecnormalize.npz"):
        shutil.copy(src.with_name(f), run / f)
    payload = base64.b64encode(pickle.dumps(_WritesMarker(marker))).decode()
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(run / "model.zip", "w") as zout:
        for item in zin.infolist():
            raw = zin.read(item.filename)
            if item.filename == "data":
                data = json.loads(raw)
                serialized = [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
                assert {"observation_space", "action_space", "policy_class", "lr_schedule",
                        "clip_range"} <= set(serialized)
                for k in serialized:  # every pickled entry (keeping its readable description)
                    data[k][":serialized:"] = payload
                data["crafted_entry"] = {":type:": "<class 'builtins.object'>", ":serialized:": payload}
                raw = json.dumps(data).encode()
            zout.writestr(item, raw)
    ctl = make_controller(str(run / "model.zip"))
    assert not marker.exists()
    ref = make_controller(SHIPPED)
    np.testing.assert_array_equal(ctl.predict(_obs_batch())[0], ref.predict(_obs_batch())[0])
    # the crafted entries are live: SB3's own deserialisation runs them
    from stable_baselines3.common.save_util import json_to_data

    with zipfile.ZipFile(run / "model.zip") as z:
        json_to_data(z.read("data").decode())
    assert marker.exists() and sb3 is not None


# ---------------------------------------------------------------------------- frame stacking
def test_frame_stacked_model_reproduces_vecframestack(tmp_path: Path) -> None:
    _sb3()
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize

    def make():  # type: ignore[no-untyped-def]
        return gym.make("NLGShimmy-v0", max_episode_steps=15)

    vn = VecNormalize(DummyVecEnv([make, make]), norm_reward=False)
    venv = VecFrameStack(vn, 3)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    venv.reset()
    for _ in range(10):
        venv.step(np.stack([venv.action_space.sample() for _ in range(2)]))
    model.save(tmp_path / "model.zip")
    stats = NormalizationStats.from_vecnormalize(vn)
    stats.save(tmp_path / "vecnormalize.npz")
    ModelCard(algo="ppo", policy="MlpPolicy", env_id="NLGShimmy-v0", env_kwargs={}, frame_stack=3,
              normalization=stats.spec()).write(tmp_path / "model_card.json")
    ctl = make_controller(str(tmp_path / "model.zip"))
    assert ctl.frame_stack == 3 and ctl.observation_shape == (7,)
    vn.training = False
    obs = venv.reset()
    raw = vn.get_original_obs()
    state, start, ended = None, np.ones(2, dtype=bool), 0
    for _ in range(40):  # crosses episode boundaries (15 steps)
        ref, _ = model.predict(obs, deterministic=True)
        act, state = ctl.predict(raw, state, start)
        np.testing.assert_array_equal(act, ref)
        np.testing.assert_array_equal(state, obs)  # the frame buffer is VecFrameStack's observation
        obs, _, done, _ = venv.step(ref)
        raw = vn.get_original_obs()
        start = done
        ended += int(done.sum())
    assert ended >= 4
    # a single observation keeps a buffer of one
    a1, s1 = ctl.predict(raw[0])
    assert a1.shape == (1,) and s1.shape == (1, 21)
    venv.close()
