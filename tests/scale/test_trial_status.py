"""A trial is finished only when it is: Ctrl-C during a study's or a tune's training records
the trial as interrupted (not ok, not complete), stops the command (exit 130, one line) and
the next run trains it again (local executor, a few hundred env-steps)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("stable_baselines3", reason="the [train] extra is not installed")

from shimmy_env.cli import main  # noqa: E402

SMALL = "n_envs=2;n_steps=64;batch_size=64;n_epochs=1"
BUDGET = 256


@pytest.fixture
def interrupt_training(monkeypatch: pytest.MonkeyPatch) -> None:
    """Training sees a Ctrl-C (KeyboardInterrupt inside ``model.learn``, where SIGINT lands)
    after its first rollout, as in a run stopped a few seconds in."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    import shimmy_env.train.core as core

    real = core._callbacks

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps > 64:
                raise KeyboardInterrupt
            return True

    monkeypatch.setattr(core, "_callbacks", lambda *a, **kw: CallbackList([real(*a, **kw), CtrlC()]))


def _study(out: Path) -> list[str]:
    return ["study", "--config", "ppo", "--seeds", "0", "--set", SMALL, "--n-timesteps", str(BUDGET),
            "--t-end", "0.2", "--out", str(out), "--json"]


def test_an_interrupted_study_trial_is_not_ok_and_runs_again(tmp_path: Path, interrupt_training: None,
                                                              monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "study"
    assert main(_study(out)) == 130
    cap = capsys.readouterr()
    assert cap.err.strip().splitlines()[-1] == "shimmy-env: interrupted" and "Traceback" not in cap.err
    (trial,) = (out / "trials").iterdir()
    row = json.loads((trial / "trial.json").read_text())
    assert row["status"] == "interrupted" and f"of {BUDGET} env-steps" in row["error"]
    assert row.get("suppression_rate") is None  # no metrics of a partial model
    with open(out / "study.csv") as f:
        assert [r["status"] for r in csv.DictReader(f)] == ["interrupted"]
    # the next run trains it again, from the start, to its budget
    monkeypatch.undo()
    assert main(_study(out)) == 0
    (res,) = json.loads(capsys.readouterr().out)
    assert res["status"] == "ok" and res["trial"] == trial.name
    row = json.loads((trial / "trial.json").read_text())
    assert row["num_timesteps"] == BUDGET
    meta = json.loads((trial / "run" / "meta.json").read_text())
    assert [s["started_from_steps"] for s in meta["sessions"]] == [0]  # one session: a clean folder


def test_an_interrupted_tune_trial_is_not_complete_and_runs_again(tmp_path: Path, interrupt_training: None,
                                                                  monkeypatch: pytest.MonkeyPatch,
                                                                  capfd: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("optuna", reason="the [scale] extra (optuna) is not installed")
    import optuna
    from optuna.trial import TrialState

    out, storage = tmp_path / "tune", tmp_path / "tune.log"
    argv = ["tune", "--config", "ppo", "--n-trials", "1", "--storage", str(storage), "--out", str(out),
            "--set", SMALL, "--n-timesteps", str(BUDGET), "--stages", "1", "--t-end", "0.2"]
    assert main(argv) == 130
    err = capfd.readouterr().err  # Optuna's logger writes to the process's stderr
    assert err.strip().splitlines()[-1] == "shimmy-env: interrupted" and "Traceback" not in err, err

    def trials() -> list[Any]:
        st = optuna.load_study(study_name="tune-ppo", storage=optuna.storages.JournalStorage(
            optuna.storages.journal.JournalFileBackend(str(storage))))
        return st.get_trials(deepcopy=False)

    (first,) = trials()
    assert first.state == TrialState.FAIL and first.user_attrs.get("interrupted") is True
    monkeypatch.undo()
    assert main(argv) == 0
    capfd.readouterr()
    again = trials()
    assert [t.state for t in again] == [TrialState.FAIL, TrialState.COMPLETE]
    assert again[1].params == first.params  # the interrupted trial, run again
    assert again[1].user_attrs["stage1"]["num_timesteps"] == BUDGET
    with open(out / "tune_trials.csv") as f:
        assert [r["state"] for r in csv.DictReader(f)] == ["INTERRUPTED", "COMPLETE"]
