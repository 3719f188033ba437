"""A study trial interrupted on Ray is recorded ``interrupted``, not ``failed``, and the next
run trains it again: the driver's Ctrl-C (it cancels the running trials) and a SIGTERM in the
trial's worker (Ray's handler raises SystemExit; the worker exits).  The trials train a few
hundred env-steps when they are not stopped."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("ray", reason="the [scale] extra (ray) is not installed: pip install -e '.[scale]'")
pytest.importorskip("stable_baselines3", reason="the [train] extra is not installed")

from shimmy_env.scale import study as study_mod  # noqa: E402

SMALL = "n_envs=2;n_steps=64;batch_size=64;n_epochs=1"
#: Budget of a trial that is stopped while it trains (it never gets there) [env-steps].
LONG = 200_000
TRIAL = f"{study_mod._variant_name(0, SMALL)}__seed0"


def _training(trial_dir: Path, proc: subprocess.Popen[str] | None = None, timeout_s: float = 240.0) -> dict[str, Any]:
    """The attempt marker of the trial's Ray task once its training is in ``model.learn`` (the
    run's TensorBoard folder exists, and half a second more); fails the test after
    ``timeout_s`` [s]."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the study ended first (exit {proc.returncode}): {proc.communicate()[1][-2000:]}")
        marker = trial_dir / study_mod.ATTEMPT_FILE
        if marker.is_file() and (trial_dir / "run" / "tb").is_dir():
            time.sleep(0.5)
            try:
                return dict(json.loads(marker.read_text()))
            except ValueError:
                pass
        time.sleep(0.2)
    raise AssertionError(f"the trial did not start training within {timeout_s:g} s")


def _statuses(out: Path) -> list[str]:
    with open(out / "study.csv") as f:
        return [r["status"] for r in csv.DictReader(f)]


def _rerun_trains_it(out: Path) -> None:
    """The next run (local, a 256-step budget) trains the interrupted trial again, to ok."""
    (row,) = study_mod.run_study("ppo", [0], out, overrides=[SMALL], n_timesteps=256,
                                 grid={"name": "heldout", "t_end_s": 0.2, "steady_window_s": 0.1})
    assert row["trial"] == TRIAL and row["status"] == "ok", row
    assert _statuses(out) == ["ok"]
    assert json.loads((out / "trials" / TRIAL / "trial.json").read_text())["num_timesteps"] == 256


@pytest.mark.slow
def test_ctrl_c_of_the_ray_driver_records_the_running_trial_interrupted(tmp_path: Path) -> None:
    out = tmp_path / "study"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[2]),
                                                        os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    argv = [sys.executable, "-m", "shimmy_env", "study", "--config", "ppo", "--seeds", "0", "--set", SMALL,
            "--n-timesteps", str(LONG), "--t-end", "0.2", "--executor", "ray", "--out", str(out)]
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _training(out / "trials" / TRIAL, proc)
        proc.send_signal(signal.SIGINT)  # the driver only: Ctrl-C lands in its ray.wait
        _, err = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "shimmy-env: interrupted" and "Traceback" not in err, err
    assert f"[study] {TRIAL}: INTERRUPTED" in err
    assert _statuses(out) == ["interrupted"]
    row = json.loads((out / "trials" / TRIAL / "trial.json").read_text())
    assert row["status"] == "interrupted" and f"of {LONG:,} env-steps" in row["error"]
    assert row.get("suppression_rate") is None
    _rerun_trains_it(out)


@pytest.mark.slow
def test_a_sigterm_in_the_ray_worker_records_the_trial_interrupted(ray_local: Any, tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    # no retry after the worker exits: the attempt that Ray reports is the interrupted one
    monkeypatch.setattr(study_mod, "NODE_RETRIES", 0)
    out = tmp_path / "study"
    killed: list[int] = []

    def terminate_the_worker() -> None:
        marker = _training(out / "trials" / TRIAL)
        killed.append(int(marker["pid"]))
        os.kill(int(marker["pid"]), signal.SIGTERM)

    thread = threading.Thread(target=terminate_the_worker, daemon=True)
    thread.start()
    rows = study_mod.run_study("ppo", [0], out, overrides=[SMALL], n_timesteps=LONG,
                               grid={"name": "heldout", "t_end_s": 0.2, "steady_window_s": 0.1}, executor="ray")
    thread.join(timeout=10)
    assert killed, "the worker was not signalled"
    (row,) = rows
    assert row["status"] == "interrupted" and row["trial"] == TRIAL, row
    assert _statuses(out) == ["interrupted"]
    assert json.loads((out / "trials" / TRIAL / "trial.json").read_text())["status"] == "interrupted"
    _rerun_trains_it(out)
