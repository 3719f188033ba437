"""An rl-zoo3 run of NLGShimmy-v0 (issue #15): rl-zoo3 accepts the packaged config with the
shared ``policy_kwargs`` syntax; the loader refuses its ``vecnormalize.pkl`` with a message that
names the conversion; ``python -m shimmy_env.train.zoo --trust-pickle`` writes the model card
and the npz, after which the run loads without any pickle."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
# rl_zoo3 is run in subprocesses only: importing it here would patch Gymnasium's TimeLimit
# for every later test in this process (rl_zoo3.gym_patches: no ``truncated`` on a terminated step)
if importlib.util.find_spec("rl_zoo3") is None:
    pytest.skip("the [zoo] extra (rl_zoo3) is not installed", allow_module_level=True)

from shimmy_env.control import SB3Controller  # noqa: E402
from shimmy_env.train.zoo import convert_zoo_run, main, read_zoo_yaml  # noqa: E402
from tests.train.tiny_config import tiny_zoo_run  # noqa: E402

POLICY_KWARGS = "dict(activation_fn=nn.Tanh, net_arch=dict(pi=[16], vf=[16]), log_std_init=-1.0)"


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = tiny_zoo_run(tmp_path_factory.mktemp("zoo"), seed=3, n_envs=2, n_timesteps=128,
                       policy_kwargs=POLICY_KWARGS)
    assert (run / "NLGShimmy-v0.zip").is_file() and (run / "NLGShimmy-v0" / "vecnormalize.pkl").is_file()
    return run


def test_loader_names_the_conversion_and_the_converter_needs_trust(zoo_run: Path) -> None:
    with pytest.raises(ValueError, match=r"rl-zoo3 run .*shimmy_env\.train\.zoo .*--trust-pickle"):
        SB3Controller(zoo_run / "NLGShimmy-v0.zip")
    with pytest.raises(ValueError, match="--trust-pickle"):
        convert_zoo_run(zoo_run)
    assert main([str(zoo_run)]) == 2
    assert not (zoo_run / "model_card.json").exists()


def test_converted_run_loads_without_pickle_like_rl_zoo3_normalises(zoo_run: Path) -> None:
    hyper = read_zoo_yaml(zoo_run / "NLGShimmy-v0" / "config.yml")
    assert hyper["policy_kwargs"] == POLICY_KWARGS and hyper["n_envs"] == 2
    assert main([str(zoo_run), "--trust-pickle"]) == 0
    assert (zoo_run / "model_card.json").is_file() and (zoo_run / "vecnormalize.npz").is_file()
    ctrl = SB3Controller(zoo_run / "NLGShimmy-v0.zip")
    assert ctrl.vecnormalize_path == zoo_run / "vecnormalize.npz" and ctrl.model_card is not None
    assert ctrl.model_card.seed == 3 and ctrl.model_card.algo == "ppo"
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    assert ctrl.model.policy.activation_fn is torch.nn.Tanh
    # the reference: rl-zoo3's own (pickled) statistics and a plain PPO.load
    with open(zoo_run / "NLGShimmy-v0" / "vecnormalize.pkl", "rb") as f:
        import pickle

        vn: VecNormalize = pickle.load(f)  # noqa: S301 - the test's own file
    ref = PPO.load(zoo_run / "NLGShimmy-v0.zip", device="cpu")
    obs = np.random.default_rng(0).normal(size=(5, *ctrl.observation_shape)).astype(np.float32)
    # the packaged ppo config stacks 4 frames; rl-zoo3's VecFrameStack (over VecNormalize) after a
    # reset holds zeros and the normalised observation in the last slot
    assert ctrl.frame_stack == 4 and ctrl.observation_shape == (7,)
    norm = vn.normalize_obs(obs)
    stacked = np.concatenate([np.zeros((5, 3 * norm.shape[1]), dtype=np.float32), norm], axis=1)
    want, _ = ref.predict(stacked, deterministic=True)
    got, _ = ctrl.predict(obs, deterministic=True)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)


def test_read_zoo_yaml_refuses_other_python_tags(tmp_path: Path) -> None:
    bad = tmp_path / "config.yml"
    bad.write_text("!!python/object/apply:os.system ['true']\n")
    with pytest.raises(ValueError, match="not an rl-zoo3 hyperparameter file"):
        read_zoo_yaml(bad)


@pytest.mark.parametrize("damage", ["config_tag", "pickle_of_an_int", "torn_pickle"])
def test_converter_on_a_malformed_run_is_one_line_exit_2(zoo_run: Path, tmp_path: Path, damage: str,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    import pickle
    import shutil

    run = tmp_path / "run"
    shutil.copytree(zoo_run, run)
    (run / "model_card.json").unlink(missing_ok=True)  # an earlier test converted the shared run
    params = run / "NLGShimmy-v0"
    if damage == "config_tag":
        (params / "config.yml").write_text("!!python/object/apply:os.system ['true']\n")
    elif damage == "pickle_of_an_int":
        (params / "vecnormalize.pkl").write_bytes(pickle.dumps(3))
    else:
        data = (params / "vecnormalize.pkl").read_bytes()
        (params / "vecnormalize.pkl").write_bytes(data[: len(data) // 2])
    assert main([str(run), "--trust-pickle"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err and "error:" in err, err
    assert not (run / "model_card.json").exists()
