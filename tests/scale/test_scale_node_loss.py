"""A lost node loses nothing: on a two-node Ray cluster (on this machine, 1 CPU per node), the
worker node is killed in the middle of a sharded evaluation and of a 2-trial study; both
complete, every shard and trial once, equal to a clean local run.

The drivers run in subprocesses (a Ray driver of their own, connected by address as on a real
cluster), so the session's local Ray of the other scale tests is left alone.
"""

from __future__ import annotations

import collections
import csv
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("ray", reason="the [scale] extra (ray) is not installed: pip install -e '.[scale]'")

from shimmy_env.cli import main  # noqa: E402
from shimmy_env.evaluation import evaluate, write_outputs  # noqa: E402
from shimmy_env.scale import study as study_mod  # noqa: E402
from shimmy_env.scale.cluster import NODE_RETRIES, task_options  # noqa: E402
from tests.scale import node_loss_driver as drv  # noqa: E402

STORE_BYTES = 100 * 1024 * 1024  # object store of each node [B]
TIMEOUT_S = 300.0


@pytest.fixture
def two_nodes() -> Iterator[tuple[Any, Any]]:
    """A head node and a worker node of 1 CPU each (the worker is the one to kill)."""
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "object_store_memory": STORE_BYTES,
                                                           "include_dashboard": False})
    try:
        worker = cluster.add_node(num_cpus=1, object_store_memory=STORE_BYTES)
        yield cluster, worker
    finally:
        cluster.shutdown()


def _wait_for(cond: Callable[[], bool], proc: subprocess.Popen[str], what: str) -> None:
    t0 = time.monotonic()
    while not cond():
        if proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"the driver ended (exit {proc.returncode}) before {what}: {err[-3000:]}")
        if time.monotonic() - t0 > TIMEOUT_S:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.05)


def _finish(proc: subprocess.Popen[str]) -> None:
    try:
        out, err = proc.communicate(timeout=TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, (out + err)[-3000:]


def test_sharded_evaluate_survives_a_lost_node(two_nodes: tuple[Any, Any], tmp_path: Path) -> None:
    cluster, worker = two_nodes
    gate, out = tmp_path / "gate", tmp_path / "ray"
    gate.mkdir()
    proc = subprocess.Popen([sys.executable, drv.__file__, cluster.address, str(out), str(gate)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    try:
        # a shard runs on the worker node (the head's first shard holds its CPU at the gate)
        _wait_for(lambda: (gate / "doomed").is_file()
                  and any(gate.glob(f"started-{(gate / 'doomed').read_text().strip()}-*")), proc,
                  "a shard started on the worker node")
        cluster.remove_node(worker, allow_graceful=False)
        (gate / "go").touch()
    finally:
        _finish(proc)
    doomed = (gate / "doomed").read_text().strip()
    tasks = collections.Counter(p.name.split("-")[1] for p in gate.glob("started-*"))
    assert tasks.pop(doomed) == 1  # the shard that died with its node
    (head_tasks,) = tasks.values()
    assert head_tasks == drv.N_SHARDS  # every shard ran to the end on the head, the lost one again
    local = tmp_path / "local"
    write_outputs(evaluate(list(drv.CONTROLLERS), drv.GRID, out_dir=local, traces=False), local, plots=False)
    assert (out / "episodes.csv").read_bytes() == (local / "episodes.csv").read_bytes()
    assert not (out / "shards").exists()


SMALL = "n_envs=2;n_steps=64;batch_size=64"
METRICS = ("trial", "variant", "seed", "status", "suppression_rate", "mean_effort", "failure_rate", "n_episodes",
           "num_timesteps")


def _study_args(out: Path) -> list[str]:
    return ["study", "--config", "ppo", "--seeds", "0:1", "--set", SMALL, "--n-timesteps", "256", "--t-end", "0.2",
            "--out", str(out)]


def _table(path: Path) -> list[dict[str, str]]:
    with open(path) as f:
        return list(csv.DictReader(f))


def _status(path: Path) -> str | None:
    try:
        return str(json.loads(path.read_text()).get("status"))
    except (OSError, ValueError):
        return None


@pytest.mark.slow
def test_study_survives_a_lost_node(two_nodes: tuple[Any, Any], tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3", reason="the [train] extra is not installed")
    cluster, worker = two_nodes
    out = tmp_path / "ray"
    proc = subprocess.Popen([sys.executable, "-m", "shimmy_env", *_study_args(out), "--executor", "ray",
                             "--address", cluster.address], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ))
    try:
        # both trials are training (one on each node: 1 CPU each), neither is done
        _wait_for(lambda: len(list(out.glob("trials/*/run"))) == 2, proc, "both trials started")
        cluster.remove_node(worker, allow_graceful=False)
        done_at_kill = [_status(p) for p in out.glob("trials/*/trial.json")]
    finally:
        _finish(proc)
    assert "ok" not in done_at_kill  # the worker node's trial died mid-run
    assert not list(out.glob("trials/*/.attempt.json*"))
    # a clean run (local, one trial after the other) gives the same trials, each once
    assert main([*_study_args(tmp_path / "local"), "--executor", "local"]) == 0
    rows, clean = _table(out / "study.csv"), _table(tmp_path / "local" / "study.csv")
    assert [r["seed"] for r in rows] == ["0", "1"] and {r["status"] for r in rows} == {"ok"}
    assert [{k: r[k] for k in METRICS} for r in rows] == [{k: r[k] for k in METRICS} for r in clean]
    assert sorted(p.parent.name for p in out.glob("trials/*/trial.json")) == sorted(r["trial"] for r in rows)


def test_shards_and_trials_retry_system_failures_only() -> None:
    assert task_options()["max_retries"] == 0
    opts = task_options(max_retries=NODE_RETRIES)
    assert opts["max_retries"] == NODE_RETRIES > 0 and opts["retry_exceptions"] is False
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="max_retries"):
            task_options(max_retries=bad)  # type: ignore[arg-type]


def _trial(folder: Path) -> study_mod.Trial:
    return study_mod.Trial("base__seed0", "base", "", 0, {}, None, 64, {"name": "heldout"}, str(folder))


def test_a_retried_trial_starts_from_a_clean_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / "trials" / "base__seed0"
    seen: list[tuple[list[str], dict[str, Any]]] = []

    def fake_run_trial(trial: study_mod.Trial) -> dict[str, Any]:
        marker = json.loads((Path(trial.trial_dir) / study_mod.ATTEMPT_FILE).read_text())
        seen.append((sorted(p.name for p in Path(trial.trial_dir).rglob("*")), marker))
        (Path(trial.trial_dir) / "run").mkdir()
        return {"trial": trial.trial_id, "status": "ok"}

    monkeypatch.setattr(study_mod, "run_trial", fake_run_trial)
    # what an attempt of submission "a" left when its node died: a marker and a torn run dir
    (folder / "run").mkdir(parents=True)
    (folder / "run" / "model.zip").write_bytes(b"PK torn")
    (folder / study_mod.ATTEMPT_FILE).write_text(json.dumps({"token": "a", "attempt": 1}))
    assert study_mod._ray_trial(_trial(folder), "a") == {"trial": "base__seed0", "status": "ok"}
    names, marker = seen[-1]
    assert names == [study_mod.ATTEMPT_FILE] and marker["token"] == "a" and marker["attempt"] == 2
    assert not (folder / study_mod.ATTEMPT_FILE).exists() and (folder / "run").is_dir()
    # a first attempt (another submission's marker: an earlier study run) removes nothing; the
    # files are left to the trial's own resume logic
    (folder / study_mod.ATTEMPT_FILE).write_text(json.dumps({"token": "a", "attempt": 2}))
    (folder / "run").rename(folder / "kept")
    monkeypatch.setattr(study_mod, "run_trial", lambda t: {"trial": t.trial_id, "status": "ok",
                                                           "files": sorted(p.name for p in folder.iterdir())})
    assert study_mod._ray_trial(_trial(folder), "b")["files"] == sorted([study_mod.ATTEMPT_FILE, "kept"])
    assert not (folder / study_mod.ATTEMPT_FILE).exists()
