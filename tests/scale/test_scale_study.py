"""Training studies: a 2-trial study on Ray (a few thousand env-steps each), re-run skipping,
failed trials recorded, and the command-line input checks."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("ray", reason="the [scale] extra (ray) is not installed: pip install -e '.[scale]'")
pytest.importorskip("stable_baselines3", reason="the [train] extra is not installed")

from shimmy_env.cli import main  # noqa: E402
from shimmy_env.scale import study as study_mod  # noqa: E402

SMALL = "n_envs=4;n_steps=256;batch_size=256"


def _args(out: Path, *extra: str) -> list[str]:
    return ["study", "--config", "ppo", "--seeds", "0:1", "--set", SMALL, "--n-timesteps", "2048",
            "--t-end", "0.2", "--out", str(out), *extra]


def test_two_trial_study_on_ray(ray_local: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "study"
    assert main([*_args(out, "--executor", "ray", "--json")]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["seed"] for r in rows] == [0, 1] and all(r["status"] == "ok" for r in rows)
    assert all(0.0 <= r["suppression_rate"] <= 1.0 and 0.0 <= r["mean_effort"] <= 1.0 for r in rows)
    with open(out / "study.csv") as f:
        table = list(csv.DictReader(f))
    assert [int(r["seed"]) for r in table] == [0, 1] and {r["num_timesteps"] for r in table} == {"2048"}
    for r in table:
        assert (Path(r["run_dir"]) / "model.zip").is_file() and (Path(r["run_dir"]) / "model_card.json").is_file()
    summary = json.loads((out / "study_summary.json").read_text())["variants"]
    (v,) = summary.values()
    s = v["suppression_rate"]
    assert v["n_ok"] == 2 and s["min"] <= s["mean"] <= s["max"]
    assert (out / "study.png").stat().st_size > 0
    # a re-run skips the finished trials (their results are kept as they were)
    before = (out / "study.csv").read_text()
    assert main([*_args(out, "--json")]) == 0
    assert json.loads(capsys.readouterr().out) == rows
    assert (out / "study.csv").read_text() == before


def test_a_failed_trial_is_recorded_and_the_study_goes_on(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def fake_train(cfg: Any, *, seed: int, **kw: Any) -> Any:
        raise RuntimeError(f"boom at seed {seed}") if seed == 1 else KeyError("no model")

    import shimmy_env.train as train_pkg

    monkeypatch.setattr(train_pkg, "train", fake_train)
    rows = study_mod.run_study("ppo", [0, 1], tmp_path, overrides=[SMALL], n_timesteps=64)
    assert [r["status"] for r in rows] == ["failed", "failed"]
    assert "boom at seed 1" in rows[1]["error"]
    assert json.loads((tmp_path / "study_summary.json").read_text())["variants"]
    with open(tmp_path / "study.csv") as f:
        assert [r["status"] for r in csv.DictReader(f)] == ["failed", "failed"]


@pytest.mark.parametrize(("argv", "named"), [
    (["--seeds", "5:2"], "5:2"),
    (["--seeds", "x"], "x"),
    (["--set", "learning_rat=1.0e-4"], "learning_rat"),
    (["--set", "novalue"], "novalue"),
    (["--address", "h:1"], "h:1"),
])
def test_bad_input_is_one_line_exit_2(argv: list[str], named: str, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    base = {"--seeds": "0:1", "--set": SMALL}
    args = ["study", "--config", "ppo", "--out", str(tmp_path)]
    for k, v in base.items():
        if k not in argv:
            args += [k, v]
    assert main([*args, *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert named in err and len(err.splitlines()) == 1
