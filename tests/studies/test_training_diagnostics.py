"""The training diagnostics of ``studies/``: controllers scored by a config's own reward
(``studies.training_reward``) and the free-play observation channel
(``studies.free_play_diagnostic``)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from studies.free_play_diagnostic import FREE_PLAY_REF_RAD, _free_play_channel_class  # noqa: E402
from studies.training_reward import main as training_reward_main  # noqa: E402
from studies.training_reward import score  # noqa: E402


def test_training_reward_terms_sum_and_effort_follows_the_damper() -> None:
    res = score("ppo_realistic", ["passive:200", "passive:20"], n_envs=4, steps=300, seed=5)
    for v in res.values():
        terms = sum(x for k, x in v.items() if k.startswith("term:"))
        assert v["reward"] == pytest.approx(terms, rel=1e-6, abs=1e-9)
        assert v["reward"] < 0.0
    # c_min 20 of c_max 200; the 15-ms damper lag starts from the env's initial C_Sh
    assert res["passive:20"]["effort"] == pytest.approx(0.1, abs=0.02)
    assert res["passive:200"]["effort"] > 0.95
    # the effort term is -w_eff * effort with the config's w_eff = 0.75
    assert res["passive:200"]["term:effort"] == pytest.approx(-0.75 * res["passive:200"]["effort"], rel=1e-6)


def test_training_reward_cli_refuses_a_bad_spec(capsys: pytest.CaptureFixture[str]) -> None:
    assert training_reward_main(["ppo_realistic", "onof", "--steps", "2", "--envs", "1"]) == 2
    assert "unknown controller spec" in capsys.readouterr().err


def test_free_play_channel_is_the_episode_free_play() -> None:
    from stable_baselines3.common.vec_env import VecMonitor

    from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv

    base = NLGShimmySB3VecEnv(num_envs=3, max_episode_steps=5, seed=2)
    venv = _free_play_channel_class()(VecMonitor(base), base.core)
    assert venv.observation_space.shape == (base.observation_space.shape[0] + 1,)
    obs = venv.reset()
    np.testing.assert_allclose(obs[:, -1], np.log10(base.core.free_plays() / FREE_PLAY_REF_RAD), rtol=1e-6)
    np.testing.assert_array_equal(obs[:, :-1], base.core.reset_observations())
    for _ in range(5):
        fp_before = np.array(base.core.free_plays(), copy=True)
        obs, _, dones, infos = venv.step(np.zeros((3, 1), dtype=np.float32))
    assert dones.all()  # the time limit of 5 steps: every env reset to a new episode
    fp_after = base.core.free_plays()
    assert not np.allclose(fp_after, fp_before)
    np.testing.assert_allclose(obs[:, -1], np.log10(fp_after / FREE_PLAY_REF_RAD), rtol=1e-6)
    for i in range(3):  # the terminal observation carries the ended episode's free play
        assert infos[i]["terminal_observation"][-1] == pytest.approx(np.log10(fp_before[i] / FREE_PLAY_REF_RAD),
                                                                     rel=1e-6)
