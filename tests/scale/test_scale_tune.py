"""Hyperparameter search: one tune trial as a storage worker on Ray writes a best config that
training loads; SQLite with parallel workers and bad search spaces are refused."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("ray", reason="the [scale] extra (ray) is not installed: pip install -e '.[scale]'")
pytest.importorskip("optuna", reason="the [scale] extra (optuna) is not installed: pip install -e '.[scale]'")
pytest.importorskip("stable_baselines3", reason="the [train] extra is not installed")

from shimmy_env.cli import main  # noqa: E402
from shimmy_env.scale.tune import load_space, validation_grid  # noqa: E402
from shimmy_env.train import config as train_config  # noqa: E402

SMALL = "n_envs=4;n_steps=256;batch_size=256"


def _args(out: Path, storage: str, *extra: str) -> list[str]:
    return ["tune", "--config", "ppo", "--n-trials", "1", "--storage", storage, "--out", str(out), "--set", SMALL,
            "--n-timesteps", "2048", "--stages", "2", "--t-end", "0.2", *extra]


def test_one_trial_on_ray_writes_a_trainable_best_config(ray_local: Any, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "tune"
    assert main(_args(out, str(tmp_path / "journal.log"), "--executor", "ray", "--json")) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["states"]["COMPLETE"] == 1 and summary["best"]["number"] == 0
    cfg = train_config.load(out / "best_config.yaml")
    for key, value in summary["best"]["params"].items():
        node: Any = cfg.hyperparams
        for part in key.split("."):
            node = node[part]
        assert node == pytest.approx(value)
    assert cfg.hyperparams["n_timesteps"] == 6_000_000  # the config's own budget, not the trial's
    # the objective's grid: the config's validation points, none of them on the held-out grid
    from shimmy_env.evaluation import named_grid

    val, held = validation_grid(cfg.to_dict()), named_grid("heldout")
    assert not set(val.speeds_kmh) & set(held.speeds_kmh) and val.seed != held.seed
    # a re-run with the same storage continues the study: 1 trial is there already
    assert main(_args(out, str(tmp_path / "journal.log"))) == 0
    assert "1 trials" in capsys.readouterr().out


def test_sqlite_with_parallel_workers_is_refused(ray_local: Any, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    url = f"sqlite:///{tmp_path}/t.db"
    argv = ["tune", "--config", "ppo", "--n-trials", "4", "--storage", url, "--out", str(tmp_path), "--executor",
            "ray", "--workers", "2"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "SQLite" in err and url in err and len(err.splitlines()) == 1


@pytest.mark.parametrize(("space", "named"), [
    ({"learning_rate": {"type": "float", "low": 1.0, "high": 0.5}}, "learning_rate"),
    ({"learning_rate": {"type": "uniform", "low": 0.1, "high": 0.5}}, "learning_rate"),
    ({"lr": {"type": "float", "low": 0.0, "high": 1.0, "log": True}}, "lr"),
])
def test_bad_space_is_refused(space: dict[str, Any], named: str) -> None:
    with pytest.raises(ValueError, match=named):
        load_space(space)


def test_space_key_unknown_to_the_config_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                                            ) -> None:
    space = tmp_path / "space.yaml"
    space.write_text("learning_rat: {type: float, low: 1.0e-5, high: 1.0e-3}\n")
    assert main(_args(tmp_path, str(tmp_path / "j.log"), "--space", str(space))) == 2
    err = capsys.readouterr().err.strip()
    assert "learning_rat" in err and len(err.splitlines()) == 1
