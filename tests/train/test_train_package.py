"""shimmy_env.train as a package: packaged config names, the model card and vecnormalize.npz
of a run, the git SHA rule, training from outside the checkout, importing without SB3."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]


def _env() -> dict[str, str]:
    """Subprocess environment that imports this checkout's shimmy_env first."""
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    return {**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def test_import_without_sb3_and_shimmy_env_does_not_import_train() -> None:
    code = (
        "import sys\n"
        "sys.modules['stable_baselines3'] = None; sys.modules['torch'] = None\n"
        "import shimmy_env\n"
        "assert 'shimmy_env.train' not in sys.modules\n"
        "import argparse, shimmy_env.train as t\n"
        "p = argparse.ArgumentParser(); t.add_arguments(p)\n"
        "a = p.parse_args(['--config', 'ppo', '--n-timesteps', '10'])\n"
        "assert a.config == 'ppo' and a.n_timesteps == 10\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]


pytest.importorskip("stable_baselines3")

from shimmy_env import ENV_ID  # noqa: E402
from shimmy_env.resources import CONFIG_NAMES, config_path  # noqa: E402
from shimmy_env.train import (  # noqa: E402
    MODEL_CARD_FORMAT,
    ConfigError,
    artifacts,  # noqa: E402
    export_model_card,
    load,
    main,
    train,
)


def _tiny(name: str = "ppo", n_timesteps: int = 256) -> dict:
    """A packaged config shrunk to a few hundred steps (same env kwargs)."""
    raw = yaml.safe_load(config_path(name).read_text())
    hp = raw[ENV_ID]
    hp.update(n_timesteps=n_timesteps, n_envs=2, n_steps=64, batch_size=64, n_epochs=1)
    raw["shimmy_env"].update(checkpoint_freq=128, progress_bar=False, max_episode_steps=100, max_wall_time_s=0.0)
    raw["shimmy_env"]["eval"] = {"freq": 128, "speeds_kmh": [150.0], "free_plays_rad": [1.0e-3], "ic_scales": [1.0]}
    return raw


def test_packaged_config_names_load(tmp_path: Path) -> None:
    assert {"ppo", "sac", "td3"} <= set(CONFIG_NAMES)
    for name in CONFIG_NAMES:
        cfg = load(name)
        # the algorithm configs are named by their algorithm; a track config by algorithm_track
        assert cfg.name == name and cfg.settings.algo == name.split("_")[0]
        assert Path(cfg.source) == config_path(name)
    # a path still works, and names the config by its stem
    own = tmp_path / "mine.yaml"
    own.write_text(config_path("ppo").read_text())
    assert load(own).name == "mine"
    with pytest.raises(ConfigError, match="ppo, ppo_realistic, sac, td3"):
        load("no_such_config")
    assert main(["--config", "no_such_config"]) == 2


def _rollout(env, steps: int = 60) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    obs, _ = env.reset(seed=3)
    out_obs, out_rew = [obs], []
    for k in range(steps):
        obs, rew, term, trunc, _ = env.step(np.array([np.sin(0.3 * k)], dtype=np.float32))
        out_obs.append(obs)
        out_rew.append(rew)
        if term or trunc:
            break
    env.close()
    return np.array(out_obs), np.array(out_rew)


def test_model_card_and_npz_written_and_reproduce_the_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecNormalize, unwrap_vec_normalize

    from shimmy_env.train import core

    built: list[Any] = []  # the training VecEnv (its VecNormalize keeps the final statistics)
    build = core.build_train_env

    def recording(*args: Any, **kwargs: Any) -> Any:
        built.append(build(*args, **kwargs))
        return built[-1]

    monkeypatch.setattr(core, "build_train_env", recording)
    raw = _tiny()
    res = train(raw, run_dir=tmp_path / "run")
    run = res.run_dir
    assert res.status == "completed" and res.num_timesteps >= 256
    assert res.model_path == run / "model.zip" and res.model_path.is_file()
    card = json.loads(res.model_card_path.read_text())
    assert list(card) == ["format", "algo", "policy", "env_id", "env_kwargs", "frame_stack", "normalization",
                          "n_timesteps", "seed", "package_version", "git_sha", "config_name", "env_steps",
                          "demo_env_steps"]
    assert card["format"] == MODEL_CARD_FORMAT
    assert (card["algo"], card["policy"], card["env_id"]) == ("ppo", "MlpPolicy", ENV_ID)
    assert card["frame_stack"] == raw[ENV_ID]["frame_stack"] == 4  # the packaged ppo config stacks 4 frames
    assert card["n_timesteps"] == 256 and card["seed"] == 0 and card["config_name"] is None
    import shimmy_env

    assert card["package_version"] == shimmy_env.__version__
    assert card["git_sha"] == json.loads((run / "meta.json").read_text())["git_sha"]
    assert card["normalization"] == {"file": "vecnormalize.npz", "norm_obs": True, "norm_reward": False,
                                     "clip_obs": 10.0, "epsilon": 1e-08}
    # the npz holds exactly the statistics of the training VecNormalize; no pickle beside the model
    assert not (run / "vecnormalize.pkl").exists()
    assert len(built) == 1
    vn = unwrap_vec_normalize(built[0])
    assert isinstance(vn, VecNormalize)
    with np.load(run / "vecnormalize.npz", allow_pickle=False) as z:
        stats = {k: z[k] for k in z.files}
    assert sorted(stats) == ["clip_obs", "epsilon", "obs_count", "obs_mean", "obs_var", "ret_count", "ret_mean",
                             "ret_var"]
    assert (stats["clip_obs"], stats["epsilon"]) == (card["normalization"]["clip_obs"],
                                                     card["normalization"]["epsilon"])
    obs_rms: Any = vn.obs_rms
    np.testing.assert_array_equal(stats["obs_mean"], obs_rms.mean)
    np.testing.assert_array_equal(stats["obs_var"], obs_rms.var)
    assert stats["obs_count"] == obs_rms.count and stats["ret_count"] == vn.ret_rms.count
    # env_kwargs (plain JSON) rebuild the training env: same observations and rewards
    assert card["env_kwargs"] == json.loads(json.dumps(raw[ENV_ID]["env_kwargs"]))
    o1, r1 = _rollout(gym.make(card["env_id"], **card["env_kwargs"]))
    o2, r2 = _rollout(gym.make(ENV_ID, **raw[ENV_ID]["env_kwargs"]))
    _, r0 = _rollout(gym.make(ENV_ID))
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert r0.shape != r1.shape or not np.array_equal(r0, r1)  # the kwargs matter (reward weights)

    # export_model_card rebuilds the same card and npz from the pickle of a pre-card run
    # (simulated: the training VecNormalize saved as such a run held it)
    card_text = res.model_card_path.read_text()
    npz_bytes = {k: v.copy() for k, v in stats.items()}
    (run / "model_card.json").unlink()
    (run / "vecnormalize.npz").unlink()
    vn.save(str(run / "vecnormalize.pkl"))
    export_model_card(run)
    assert res.model_card_path.read_text() == card_text
    with np.load(run / "vecnormalize.npz", allow_pickle=False) as z:
        for k, v in npz_bytes.items():
            np.testing.assert_array_equal(z[k], v)


def test_one_model_card_implementation() -> None:
    """shimmy_env.train writes the card with shimmy_env.control.model_card, the loader's module."""
    import shimmy_env.control.model_card as mc
    import shimmy_env.train as t

    assert t.ModelCard is mc.ModelCard and t.NormalizationStats is mc.NormalizationStats
    assert (t.MODEL_CARD_FORMAT, t.MODEL_CARD_FILE, t.NORMALIZATION_FILE) == (
        mc.MODEL_CARD_FORMAT, mc.MODEL_CARD_FILE, mc.NORMALIZATION_FILE)
    for name in t.__all__:
        assert hasattr(t, name), name
    for gone in ("MODEL_CARD_NAME", "VECNORMALIZE_NPZ", "save_vecnormalize_npz"):  # the former duplicates
        assert not hasattr(t, gone) and not hasattr(artifacts, gone), gone
    assert artifacts.ModelCard is mc.ModelCard


def test_model_card_without_normalization_and_with_frame_stack(tmp_path: Path) -> None:
    raw = _tiny()
    raw[ENV_ID]["normalize"] = False
    raw[ENV_ID]["frame_stack"] = 2
    res = train(raw, run_dir=tmp_path / "run")
    card = json.loads(res.model_card_path.read_text())
    assert card["normalization"] is None and card["frame_stack"] == 2
    assert not (res.run_dir / "vecnormalize.npz").exists() and not (res.run_dir / "vecnormalize.pkl").exists()


def test_git_sha_only_in_the_packages_own_checkout(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import shimmy_env

    pkg = tmp_path / "repo" / "shimmy_env"
    pkg.mkdir(parents=True)
    monkeypatch.setattr(shimmy_env, "__file__", str(pkg / "__init__.py"))
    assert artifacts.git_sha() is None  # no pyproject.toml: an installed package
    (pkg.parent / "pyproject.toml").write_text('[project]\nname = "something-else"\n')
    assert artifacts.git_sha() is None
    (pkg.parent / "pyproject.toml").write_text('[project]\nname = "shimmy-damper-env"\n')
    assert artifacts.git_sha() is None  # not a git checkout
    monkeypatch.undo()
    if (ROOT / ".git").exists():
        sha = artifacts.git_sha()
        assert sha is not None and len(sha.split("-")[0]) == 40


@pytest.mark.parametrize("module", ["shimmy_env.train", "agents.train"])
def test_training_smoke(module: str, tmp_path: Path) -> None:
    """5000 env-steps of the packaged ppo config: ``python -m shimmy_env.train`` from a cwd
    outside the repository, ``python -m agents.train`` in the checkout."""
    cwd = tmp_path if module == "shimmy_env.train" else ROOT
    run = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", module, "--config", "ppo", "--n-timesteps", "5000",
                           "--run-dir", str(run), "--no-progress"], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert Path(proc.stdout.strip().splitlines()[-1]) == run
    for f in ("model.zip", "model_card.json", "vecnormalize.npz", "config.yaml", "meta.json"):
        assert (run / f).is_file(), f
    card = json.loads((run / "model_card.json").read_text())
    assert card["config_name"] == "ppo" and card["n_timesteps"] == 5000
    assert json.loads((run / "meta.json").read_text())["num_timesteps"] >= 5000
    assert load(run / "config.yaml").hyperparams["n_timesteps"] == 5000


def test_agents_evaluate_passes_packaged_policy_names_through() -> None:
    from agents.evaluate import build_argv
    from shimmy_env.resources import POLICY_NAMES

    if "ppo_default" not in POLICY_NAMES:
        pytest.skip("no shipped policy")
    assert build_argv(["ppo_default"], baselines=False) == ["evaluate", "--controllers", "ppo_default"]


def test_shipped_realistic_policy_was_trained_by_the_packaged_config() -> None:
    """Provenance of shimmy_env/policies/ppo_realistic: its model card and meta.json record the
    packaged ppo_realistic config's env, frame stack, length, seed and warm start, so the config
    and the shipped policy cannot drift apart unnoticed (retrain and reship when the config
    changes)."""
    from shimmy_env.resources import config_dir, policy_dir
    from shimmy_env.train import config as cfgmod

    cfg = cfgmod.load("ppo_realistic")
    pol = policy_dir() / "ppo_realistic"
    card = json.loads((pol / "model_card.json").read_text())
    meta = json.loads((pol / "meta.json").read_text())
    raw = yaml.safe_load((config_dir() / "ppo_realistic.yaml").read_text())
    hp = raw["NLGShimmy-v0"]
    assert card["config_name"] == meta["config_name"] == "ppo_realistic"
    assert card["env_kwargs"] == hp["env_kwargs"] and card["frame_stack"] == hp["frame_stack"]
    assert card["n_timesteps"] == int(float(hp["n_timesteps"])) and meta["status"] == "completed"
    pre, rec = cfg.settings.pretrain, meta["pretrain"]
    assert rec["controller"] == pre.controller and rec["critic_env_steps"] == pre.critic_env_steps
    assert rec["demo_env_steps"] == pre.env_steps and rec["target_scale"] == pre.target_scale
    assert meta["num_timesteps"] >= card["n_timesteps"]
