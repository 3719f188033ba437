"""``tune`` after a ``kill -9``: the trial the killed process was running is not left
``RUNNING`` in the storage for ever; the next run over the same storage and ``--out`` marks it
interrupted, runs its parameters again and ends with the requested number of complete trials
(local executor, a few hundred env-steps a trial)."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("stable_baselines3", reason="the [train] extra is not installed")
pytest.importorskip("optuna", reason="the [scale] extra (optuna) is not installed")

from shimmy_env.cli import main  # noqa: E402
from shimmy_env.scale import tune as tune_mod  # noqa: E402

SMALL = "n_envs=2;n_steps=64;batch_size=64;n_epochs=1"
BUDGET = 256
N_TRIALS = 2

#: The killed process: ``shimmy-env tune`` whose training, after its first rollout, writes
#: the marker file named by argv[1] and then waits (to be killed there, mid-trial).
HANGING_TUNE = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    import shimmy_env.train.core as core
    from shimmy_env.cli import main

    real = core._callbacks

    class Hang(BaseCallback):
        def _on_step(self):
            if self.num_timesteps > 64:
                Path(sys.argv[1]).write_text("training\\n")
                time.sleep(600)
            return True

    core._callbacks = lambda *a, **kw: CallbackList([real(*a, **kw), Hang()])
    sys.exit(main(sys.argv[2:]))
""")


def _trials(storage: Path) -> list[Any]:
    import optuna

    study = optuna.load_study(study_name="tune-ppo", storage=optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(storage))))
    return study.get_trials(deepcopy=False)


@pytest.mark.slow
def test_a_trial_of_a_killed_tune_is_interrupted_and_run_again(tmp_path: Path,
                                                              capfd: pytest.CaptureFixture[str]) -> None:
    from optuna.trial import TrialState

    out, storage, marker = tmp_path / "tune", tmp_path / "tune.log", tmp_path / "training"
    argv = ["tune", "--config", "ppo", "--n-trials", str(N_TRIALS), "--storage", str(storage), "--out", str(out),
            "--set", SMALL, "--n-timesteps", str(BUDGET), "--stages", "1", "--t-end", "0.2"]
    root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)}
    proc = subprocess.Popen([sys.executable, "-c", HANGING_TUNE, str(marker), *argv], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not marker.is_file():
            assert proc.poll() is None, f"tune ended first (exit {proc.returncode}): {proc.communicate()[1][-2000:]}"
            assert time.monotonic() - t0 < 300, "the trial did not start training within 300 s"
            time.sleep(0.2)
        proc.send_signal(signal.SIGKILL)  # kill -9: no handler runs, the trial stays RUNNING
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    (killed,) = _trials(storage)
    assert killed.state == TrialState.RUNNING
    assert killed.user_attrs[tune_mod.OWNER]["pid"] == proc.pid

    assert main(argv) == 0  # the next run: same storage, same --out
    capfd.readouterr()
    trials = _trials(storage)
    assert not [t.number for t in trials if t.state == TrialState.RUNNING]
    first = trials[0]
    assert first.number == killed.number and first.state == TrialState.FAIL
    assert first.user_attrs.get(tune_mod.INTERRUPTED) is True
    reruns = [t for t in trials if t.user_attrs.get(tune_mod.RERUN_OF) == killed.number]
    assert len(reruns) == 1 and reruns[0].params == killed.params and reruns[0].state == TrialState.COMPLETE
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert len(complete) == N_TRIALS
    assert all(t.user_attrs["stage1"]["num_timesteps"] == BUDGET for t in complete)
    with open(out / "tune_trials.csv") as f:
        assert [r["state"] for r in csv.DictReader(f)] == ["INTERRUPTED", *["COMPLETE"] * N_TRIALS]


def test_a_running_trial_of_a_live_process_elsewhere_is_left_alone(tmp_path: Path) -> None:
    """Only a trial whose process is gone is stale: the same output folder (its lock is ours),
    or this host and a PID that no longer exists."""
    out, host = str(tmp_path.resolve()), "this-host"
    other = str(tmp_path.resolve() / "other")
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    assert tune_mod._stale({"pid": os.getpid(), "host": host, "out": out}, out, host)
    assert tune_mod._stale({"pid": gone.pid, "host": host, "out": other}, out, host)
    assert not tune_mod._stale({"pid": os.getpid(), "host": host, "out": other}, out, host)
    assert not tune_mod._stale({"pid": gone.pid, "host": "another-host", "out": other}, out, host)
    assert not tune_mod._stale(None, out, host)  # no record (an older release): not guessed
