"""Issue #14 guards that are not a command line: env misuse, resource estimates, --max-envs,
figure paths, and resuming a training run (history and best model survive)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from shimmy_env.cli.main import main
from shimmy_env.envs import NLGShimmyEnv, NLGShimmyVectorEnv
from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv
from shimmy_env.limits import Cost, LimitError, available_memory, check, simulate_cost


# ----------------------------------------------------------------------------- envs
def test_non_numeric_reset_option_names_the_option() -> None:
    env = NLGShimmyEnv()
    with pytest.raises(ValueError, match="speed_kmh"):
        env.reset(seed=0, options={"speed_kmh": "fast"})


def test_bad_vector_action_message_is_short() -> None:
    venv = NLGShimmyVectorEnv(num_envs=64)
    venv.reset(seed=0)
    with pytest.raises(ValueError) as e:
        venv.step(np.full((64, 1), "x"))
    msg = str(e.value)
    assert "\n" not in msg and len(msg) < 200, msg


@pytest.mark.parametrize("kind", ["single", "vector"])
def test_step_before_reset_is_refused(kind: str) -> None:
    env: Any = NLGShimmyEnv() if kind == "single" else NLGShimmyVectorEnv(num_envs=3)
    a = np.zeros((1,) if kind == "single" else (3, 1), dtype=np.float32)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(a)
    env.reset(seed=0)
    env.step(a)


def test_sb3_adapter_step_before_reset_and_failed_actions() -> None:
    venv = NLGShimmySB3VecEnv(num_envs=2)
    with pytest.raises(RuntimeError, match="before reset"):
        venv.step(np.zeros((2, 1), dtype=np.float32))
    venv.reset()
    venv.step_async(np.full((2, 1), np.nan, dtype=np.float32))
    with pytest.raises(ValueError, match="not finite"):
        venv.step_wait()
    with pytest.raises(RuntimeError, match="without step_async"):  # the failed actions are not kept
        venv.step_wait()
    venv.step(np.zeros((2, 1), dtype=np.float32))


def test_theta_absmax_after_a_first_substep_failure() -> None:
    env = NLGShimmyEnv(theta_limit_rad=0.4)
    env.reset(seed=0, options={"initial_state": [0.0, 0.399, 0.0, 500.0, 0.0], "speed_kmh": 100.0})
    _, _, term, _, info = env.step(np.array([0.0], dtype=np.float32))
    assert term and info["theta_absmax_rad"] == pytest.approx(0.399)


# ----------------------------------------------------------------------------- limits
def test_limits_check() -> None:
    assert available_memory() > 0
    check(Cost(1.0, 1.0, "tiny"))
    with pytest.raises(LimitError, match="memory"):
        check(Cost(2e9, 1.0, "big"), memory_bytes=1e9)
    with pytest.raises(LimitError, match="work budget"):
        check(Cost(1.0, 1e12, "long"), work_budget=1e11)
    check(Cost(2e9, 1e12, "off"), enabled=False, memory_bytes=1e9, work_budget=1.0)
    c = simulate_cost(20.0, 0.01 / 157.0)
    assert 3e5 < c.work < 4e5 and c.memory_bytes < 1e8


def test_no_limits_flag_parses(capsys: pytest.CaptureFixture[str]) -> None:
    from shimmy_env.cli.main import build_parser

    args = build_parser().parse_args(["simulate", "--speed", "10", "--no-limits"])
    assert args.no_limits


def test_plot_without_extension_reports_the_written_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fig"
    assert main(["simulate", "--speed", "100", "--t-end", "2", "--json", "--plot", str(out)]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["plot"] == str(out) + ".png" and Path(rep["plot"]).is_file()


def test_max_envs_is_honoured_and_results_identical(monkeypatch: pytest.MonkeyPatch) -> None:
    import shimmy_env.evaluation.rollout as ro
    from shimmy_env.evaluation import evaluate, named_grid

    sizes: list[int] = []
    real = ro.make_vec_env

    def spy(num_envs: int, *a: Any, **k: Any) -> Any:
        sizes.append(num_envs)
        return real(num_envs, *a, **k)

    g = named_grid("default", speeds_kmh=(60.0, 150.0, 250.0), free_plays_rad=(5e-4, 2e-3),
                   n_initial_conditions=2, t_end_s=1.0, passive_sweep=(50.0,))
    a = evaluate(["passive:50", "scheduled"], g, traces=False)
    monkeypatch.setattr(ro, "make_vec_env", spy)
    b = evaluate(["passive:50", "scheduled"], g, traces=False, max_envs=5)
    assert sizes and max(sizes) <= 5
    assert set(a.episodes.columns) == set(b.episodes.columns) and len(a.episodes) == 2 * g.n_points
    for k in a.episodes.columns:
        x, y = a.episodes[k], b.episodes[k]
        assert np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f" else np.array_equal(x, y), k


# ----------------------------------------------------------------------------- training resume
pytest.importorskip("stable_baselines3")


def test_restore_eval_history_keeps_points_and_best(tmp_path: Path) -> None:
    from shimmy_env.train.resume import restore_eval_history

    (tmp_path / "eval").mkdir()
    (tmp_path / "best").mkdir()
    (tmp_path / "best" / "best_model.zip").write_bytes(b"x")
    np.savez(tmp_path / "eval" / "evaluations.npz", timesteps=np.array([100, 200, 300]),
             results=np.array([[-5.0], [-2.0], [-9.0]]), ep_lengths=np.array([[10], [10], [10]]))

    class CB:
        best_mean_reward = -np.inf
        evaluations_timesteps: list[int] = []
        evaluations_results: list[list[float]] = []
        evaluations_length: list[list[int]] = []

    cb = CB()
    restore_eval_history(cb, tmp_path, start_steps=250)
    assert cb.evaluations_timesteps == [100, 200] and cb.best_mean_reward == -2.0


def test_interrupt_exits_130_and_resume_continues_from_model_zip(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    import stable_baselines3 as sb3
    import yaml

    from shimmy_env import ENV_ID
    from shimmy_env.resources import config_path

    raw = yaml.safe_load(config_path("ppo").read_text())
    raw[ENV_ID].update(n_timesteps=256, n_envs=2, n_steps=64, batch_size=64, n_epochs=1)
    raw["shimmy_env"].update(checkpoint_freq=None, progress_bar=False, max_episode_steps=100, max_wall_time_s=0.0)
    raw["shimmy_env"]["eval"] = {"freq": 128, "speeds_kmh": [150.0], "free_plays_rad": [1.0e-3], "ic_scales": [1.0]}
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    run = tmp_path / "run"
    learn = sb3.PPO.learn

    def interrupted(self: Any, total_timesteps: int, **kw: Any) -> Any:
        learn(self, 128, **kw)
        raise KeyboardInterrupt

    monkeypatch.setattr(sb3.PPO, "learn", interrupted)
    assert main(["train", "--config", str(cfg), "--run-dir", str(run), "--no-progress"]) == 130
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "interrupted" and meta["num_timesteps"] == 128
    assert not (run / "checkpoints").exists()  # checkpoint_freq: null
    monkeypatch.setattr(sb3.PPO, "learn", learn)
    capsys.readouterr()
    assert main(["train", "--resume", str(run), "--no-progress"]) == 0
    assert "from model.zip (128 steps)" in capsys.readouterr().err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "completed" and meta["num_timesteps"] == 256
    with np.load(run / "eval" / "evaluations.npz") as z:
        assert list(z["timesteps"]) == [128, 256]  # the first session's point survives
    if (run / "eval" / "domain.npz").is_file():
        with np.load(run / "eval" / "domain.npz") as z:
            assert list(z["timesteps"]) == [128.0, 256.0]
    assert main(["train", "--resume", str(run)]) == 2  # complete: refused
    assert "complete at 256" in capsys.readouterr().err


def test_evaluate_cost_counts_the_steps_of_a_tiny_control_period() -> None:
    from shimmy_env.limits import STEP_OVERHEAD_SUBSTEPS, WORK_BUDGET, evaluate_cost

    # 2 controllers x 1 episode at a 1e-9 s control period: 5e9 steps of one substep each
    tiny = evaluate_cost(1, 2, 5_000_000_000, 1, 12_000)
    assert tiny.work == 2 * 5e9 * 2 + 5e9 * STEP_OVERHEAD_SUBSTEPS > WORK_BUDGET
    with pytest.raises(LimitError, match="work budget"):
        check(tiny)
    # the default grid (28 controllers x 900 episodes x 2500 steps of 32 substeps) is far inside it
    default = evaluate_cost(900, 28, 2500, 32, 12_000)
    assert default.work == 900 * 28 * 2500 * 33 + 3 * 2500 * STEP_OVERHEAD_SUBSTEPS < WORK_BUDGET / 10


def test_check_nesting() -> None:
    from shimmy_env.limits import MAX_NESTING, check_nesting

    check_nesting("[" * MAX_NESTING + "]" * MAX_NESTING, "x")
    with pytest.raises(LimitError, match="x nests brackets more than 100 deep"):
        check_nesting("[" * (MAX_NESTING + 1), "x")
    check_nesting('{"a": "' + "[" * 500 + '"}', "x")  # inside a string: not nesting
    check_nesting('["\\"' + "[" * 500 + '"]', "x")  # an escaped quote does not end the string
    check_nesting("['" + "{" * 500 + "']", "x")  # YAML's single quotes
    with pytest.raises(LimitError):
        check_nesting('["a", ' + "{" * 101 + "}" * 101 + "]", "x")
