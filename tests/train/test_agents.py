"""Training infrastructure: smoke training per algorithm config, resume, config validation,
rl-zoo3 compatibility, the shipped policy."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from shimmy_env.resources import config_dir, policy_path  # noqa: E402
from shimmy_env.train import config as cfgmod  # noqa: E402
from shimmy_env.train import latest_checkpoint, train  # noqa: E402
from shimmy_env.train.config import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = config_dir()
PRETRAINED = policy_path("ppo_default")


def main(config: str | Path | dict | None = None, **kwargs: object) -> Path:
    """:func:`shimmy_env.train.train`, returning the run directory."""
    return train(config, **kwargs).run_dir  # type: ignore[arg-type]


def _raw(name: str) -> dict:
    return yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())


def _tiny(name: str, n_timesteps: int = 256, checkpoint_freq: int = 128) -> dict:
    """A config file's content shrunk to a few hundred steps (same keys, same env kwargs)."""
    raw = copy.deepcopy(_raw(name))
    hp = raw["NLGShimmy-v0"]
    hp["n_timesteps"] = n_timesteps
    hp["n_envs"] = 2
    if name.startswith("ppo"):
        hp["n_steps"] = 64
        hp["batch_size"] = 64
        hp["n_epochs"] = 1
    else:
        hp["learning_starts"] = 50
        hp["buffer_size"] = 2000
        hp["batch_size"] = 32
    s = raw["shimmy_env"]
    s.update(checkpoint_freq=checkpoint_freq, progress_bar=False, max_episode_steps=100, max_wall_time_s=0.0)
    s["eval"] = {"freq": 128, "speeds_kmh": [150.0], "free_plays_rad": [1.0e-3], "ic_scales": [1.0]}
    return raw


def _record_train_envs(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The training VecEnvs :func:`train` builds, in order (their VecNormalize keeps the final
    statistics after the run)."""
    from shimmy_env.train import core

    built: list[Any] = []
    build = core.build_train_env

    def recording(*args: Any, **kwargs: Any) -> Any:
        venv = build(*args, **kwargs)
        built.append(venv)
        return venv

    monkeypatch.setattr(core, "build_train_env", recording)
    return built


def _card_statistics(run: Path, venv: Any) -> Any:
    """The run's model card + vecnormalize.npz, read as the loader reads them, checked bit for
    bit against the training VecNormalize of ``venv``; returns the NormalizationStats."""
    import numpy as np
    from stable_baselines3.common.vec_env import unwrap_vec_normalize

    from shimmy_env.control import ModelCard, NormalizationStats

    card = ModelCard.read(run / "model_card.json")
    assert card.normalization is not None and card.normalization.file == "vecnormalize.npz"
    stats = NormalizationStats.load(run / card.normalization.file, card.normalization)
    vn = unwrap_vec_normalize(venv)
    assert vn is not None
    obs_rms: Any = vn.obs_rms
    for got, ref in ((stats.obs_mean, obs_rms.mean), (stats.obs_var, obs_rms.var)):
        ref = np.asarray(ref)
        assert got.dtype == ref.dtype == np.float64 and got.shape == ref.shape
        assert got.tobytes() == ref.tobytes()  # bit for bit
    assert stats.obs_count == obs_rms.count
    assert (stats.clip_obs, stats.epsilon) == (vn.clip_obs, vn.epsilon)
    return stats


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_config_files_validate(algo: str) -> None:
    cfg = cfgmod.load(CONFIGS / f"{algo}.yaml")
    assert cfg.settings.algo == algo
    assert cfg.hyperparams["n_timesteps"] >= 100_000


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_smoke_training(algo: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    built = _record_train_envs(monkeypatch)
    run = main(_tiny(algo), run_dir=tmp_path / "run")
    for f in ("model.zip", "config.yaml", "meta.json", "model_card.json", "vecnormalize.npz"):
        assert (run / f).is_file(), f
    # the statistics are the npz (the same as the training VecNormalize's), no pickle beside the model
    assert len(built) == 1
    _card_statistics(run, built[0])
    assert not (run / "vecnormalize.pkl").exists()
    meta = json.loads((run / "meta.json").read_text())
    assert meta["algo"] == algo and meta["num_timesteps"] >= 256
    assert meta["git_sha"] and meta["versions"]["stable-baselines3"] != "not installed"
    assert meta["torch_threads"] == 1
    assert latest_checkpoint(run) is not None
    assert (run / "tb").is_dir() and (run / "eval" / "evaluations.npz").is_file()
    # the resolved config is itself a valid config
    assert cfgmod.load(run / "config.yaml").settings.algo == algo


def test_resume_from_checkpoint(tmp_path: Path) -> None:
    run = main(_tiny("ppo", n_timesteps=256), run_dir=tmp_path / "run")
    ckpt = latest_checkpoint(run)
    assert ckpt is not None and ckpt[1] == 256
    run2 = main(resume=run, n_timesteps=512, progress_bar=False)
    assert run2 == run
    meta = json.loads((run / "meta.json").read_text())
    assert len(meta["sessions"]) == 2
    assert meta["sessions"][1]["started_from_steps"] == 256
    assert meta["num_timesteps"] == 512
    assert latest_checkpoint(run)[1] == 512  # type: ignore[index]


def test_frame_stack_training_resume_and_evaluation(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """rl-zoo3's frame_stack: VecFrameStack over VecNormalize in training, kept on resume,
    and reproduced by SB3Controller (the frame buffer is its recurrent state)."""
    import numpy as np

    from shimmy_env.control import SB3Controller
    from shimmy_env.train import build_train_env

    built = _record_train_envs(monkeypatch)
    raw = _tiny("ppo", n_timesteps=256)
    raw["NLGShimmy-v0"]["frame_stack"] = 3
    run = main(raw, run_dir=tmp_path / "run")
    run = main(resume=run, n_timesteps=384, progress_bar=False)
    assert len(built) == 2
    # the card + npz hold the resumed session's final statistics, bit for bit
    stats = _card_statistics(run, built[-1])
    assert not (run / "vecnormalize.pkl").exists()
    ctrl = SB3Controller(run / "model.zip")
    n_obs = 7
    assert ctrl.frame_stack == 3 and ctrl.observation_shape == (n_obs,)
    assert ctrl.model.observation_space.shape == (3 * n_obs,)
    assert ctrl.vecnormalize_path == run / "vecnormalize.npz"
    # the same policy inputs as training: VecFrameStack(VecNormalize(env)) with the npz's frozen statistics
    cfg = cfgmod.load(run / "config.yaml")
    venv = build_train_env(cfg, seed=123)
    obs_rms: Any = venv.venv.obs_rms
    obs_rms.mean, obs_rms.var, obs_rms.count = stats.obs_mean.copy(), stats.obs_var.copy(), stats.obs_count
    assert (venv.venv.clip_obs, venv.venv.epsilon) == (stats.clip_obs, stats.epsilon)
    venv.venv.training = False
    obs = venv.reset()
    raw_obs = venv.venv.get_original_obs()
    state, start = None, np.ones(venv.num_envs, dtype=bool)
    ended = 0
    for _ in range(130):  # max_episode_steps = 100: crosses an episode boundary
        ref, _ = ctrl.model.predict(obs, deterministic=True)
        act, state = ctrl.predict(raw_obs, state, start)
        np.testing.assert_allclose(act, ref, rtol=1e-5, atol=1e-6)
        obs, _, done, _ = venv.step(ref)
        raw_obs = venv.venv.get_original_obs()
        start = done
        ended += int(done.sum())
    assert ended >= 2
    venv.close()


def test_config_frame_stack_validated() -> None:
    raw = _raw("ppo")
    raw["NLGShimmy-v0"]["frame_stack"] = 0
    with pytest.raises(ConfigError, match="frame_stack"):
        cfgmod.validate(raw)
    raw["NLGShimmy-v0"]["frame_stack"] = 2.5
    with pytest.raises(ConfigError, match="frame_stack"):
        cfgmod.validate(raw)


def test_config_unknown_key_named() -> None:
    raw = _raw("ppo")
    raw["NLGShimmy-v0"]["learning_rat"] = 1e-3
    with pytest.raises(ConfigError, match="learning_rat"):
        cfgmod.validate(raw)
    raw = _raw("ppo")
    raw["shimmy_env"]["eval"]["sped"] = [1.0]
    with pytest.raises(ConfigError, match=r"shimmy_env\.eval\.sped"):
        cfgmod.validate(raw)
    raw = _raw("ppo")
    raw["NLGShimmy-v0"]["env_kwargs"]["speed_rang_kmh"] = [10.0, 20.0]
    with pytest.raises(ConfigError, match="speed_rang_kmh"):
        cfgmod.validate(raw)
    raw = _raw("ppo")
    raw["extra"] = {}
    with pytest.raises(ConfigError, match="extra"):
        cfgmod.validate(raw)


def test_config_string_number_rejected_with_hint() -> None:
    raw = _raw("ppo")
    raw["NLGShimmy-v0"]["n_timesteps"] = "1e5"
    with pytest.raises(ConfigError, match=r"1\.0e\+5"):
        cfgmod.validate(raw)
    raw = _raw("ppo")
    raw["NLGShimmy-v0"]["learning_rate"] = "3e-4"
    with pytest.raises(ConfigError, match="string"):
        cfgmod.validate(raw)


def test_config_bad_algo_and_missing_file(tmp_path: Path) -> None:
    raw = _raw("ppo")
    raw["shimmy_env"]["algo"] = "dqn"
    with pytest.raises(ConfigError, match="dqn"):
        cfgmod.validate(raw)
    with pytest.raises(ConfigError, match="does not exist"):
        cfgmod.load(tmp_path / "nope.yaml")
    raw = _raw("ppo")
    raw["NLGShimmy-v0"]["batch_size"] = 1000  # does not divide n_steps * n_envs
    with pytest.raises(ConfigError, match="batch_size"):
        cfgmod.validate(raw)


def test_cli_reports_config_error(tmp_path: Path) -> None:
    from agents.train import main as cli

    bad = tmp_path / "bad.yaml"
    raw = _raw("ppo")
    raw["shimmy_env"]["speling"] = 1
    bad.write_text(yaml.safe_dump(raw))
    assert cli(["--config", str(bad)]) == 2


def test_evaluate_wrapper_argv(tmp_path: Path) -> None:
    from agents.evaluate import BASELINES, build_argv

    (tmp_path / "model.zip").write_bytes(b"")
    argv = build_argv([tmp_path], ["--json"], out="x")
    assert argv[:2] == ["evaluate", "--controllers"]
    assert argv[2:2 + len(BASELINES)] == list(BASELINES)
    assert argv[2 + len(BASELINES)] == str(tmp_path / "model.zip")
    assert argv[-3:] == ["--out", "x", "--json"]
    with pytest.raises(FileNotFoundError):
        build_argv([tmp_path / "missing"])


@pytest.mark.parametrize("algo", ["ppo", "td3"])
def test_rl_zoo3_accepts_config(algo: str, tmp_path: Path) -> None:
    import importlib.util

    if importlib.util.find_spec("rl_zoo3") is None:  # (not imported here: it patches Gymnasium's TimeLimit)
        pytest.skip("the [zoo] extra (rl_zoo3) is not installed")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", "NLGShimmy-v0", "--gym-packages",
         "shimmy_env", "--conf-file", str(CONFIGS / f"{algo}.yaml"), "-n", "2000", "--log-folder", str(tmp_path),
         "--eval-freq", "-1", "--n-eval-envs", "1", "--seed", "0"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert list(tmp_path.rglob("NLGShimmy-v0.zip")), proc.stdout[-2000:]


@pytest.mark.skipif(not PRETRAINED.is_file(), reason="no shipped policy")
def test_shipped_policy_suppresses_where_passive_50_does_not() -> None:
    from shimmy_env.evaluation import EvalGrid, evaluate

    # docs/results/v0: passive 50 fails at every one of these points, the policy suppresses them
    # (its failures are the +-5 x paper IC at theta_fp <= 1e-3 and V >= 230 km/h; see studies/v0_seeds/README.md)
    grid = EvalGrid(speeds_kmh=(100.0, 200.0), free_plays_rad=(5e-4, 1e-2), ic_scales=(1.0, -5.0),
                    passive_sweep=(50.0,), t_end_s=5.0)
    name = str(PRETRAINED)
    res = evaluate(["passive:50", name], grid, traces=False)
    p50 = res.episodes.select("passive:50")
    pol = res.episodes.select(name)
    assert not p50["suppressed"].astype(bool).any()
    assert pol["suppressed"].astype(bool).all()
    assert res.summaries[name].mean_effort < 0.451  # below the clipped-optimal baseline's grid mean
