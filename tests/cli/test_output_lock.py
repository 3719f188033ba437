"""One writer per output folder: ``evaluate``, ``sweep``, ``study`` and ``tune`` refuse an
``--out`` another process is writing (exit 2, one line naming its PID); a lock left by a
dead process is taken over."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from shimmy_env.cli import main
from shimmy_env.evaluation import EvalGrid, evaluate
from shimmy_env.outlock import LOCK_FILE, OutputLocked, output_lock

HOLD = ("import sys, time; from shimmy_env.outlock import output_lock\n"
        "with output_lock(sys.argv[1], 'holder'):\n"
        "    print('locked', flush=True); sys.stdin.read()\n")


@pytest.fixture
def held(tmp_path: Path) -> Iterator[tuple[Path, int]]:
    """A folder locked by another process (released when the test ends)."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
        yield out, proc.pid
    finally:
        assert proc.stdin is not None
        proc.stdin.close()
        proc.wait(timeout=30)


COMMANDS = {
    "evaluate": ["evaluate", "--controllers", "passive:50", "--speeds", "100", "--free-play", "1e-3",
                 "--initial-conditions", "1", "--t-end", "2", "--passive-sweep", "50", "--no-plots",
                 "--no-progress"],
    "sweep": ["sweep", "--speeds", "100", "--t-end", "0.1", "--no-plots", "--no-progress"],
    "study": ["study", "--config", "ppo", "--seeds", "0", "--n-timesteps", "64"],
    "tune": ["tune", "--config", "ppo", "--n-trials", "1", "--n-timesteps", "64"],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_second_writer_is_refused_naming_the_holder(command: str, held: tuple[Path, int],
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out, pid = held
    argv = [*COMMANDS[command], "--out", str(out)]
    if command == "tune":
        argv += ["--storage", str(out.parent / "tune.log")]
    assert main(argv) == 2
    cap = capsys.readouterr()
    err = cap.err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in cap.err
    assert f"PID {pid} " in err and socket.gethostname() in err and "holder" in err
    assert sorted(p.name for p in out.iterdir()) == [LOCK_FILE]  # nothing written beside the lock


def test_the_python_api_takes_the_same_lock(held: tuple[Path, int]) -> None:
    out, pid = held
    grid = EvalGrid(speeds_kmh=(100.0,), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=0.1,
                    steady_window_s=0.05, passive_sweep=(50.0,))
    with pytest.raises(OutputLocked, match=f"PID {pid} "):
        evaluate(["passive:50"], grid, out_dir=out, traces=False)
    assert not (out / "episodes.csv").exists()


def test_a_stale_lock_of_a_dead_process_is_taken_over(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (out / LOCK_FILE).write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(), "command": "x",
                                             "started": "2026-01-01T00:00:00Z"}) + "\n")
    assert main([*COMMANDS["evaluate"], "--out", str(out)]) == 0
    assert (out / "episodes.csv").is_file() and (out / "summary.json").is_file()
    assert not (out / LOCK_FILE).exists()  # released at the end
    capsys.readouterr()


def test_a_killed_holder_leaves_a_lock_that_is_taken_over(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
    with pytest.raises(OutputLocked), output_lock(out):
        pass
    proc.kill()  # SIGKILL: no clean-up ran, the lock file stays
    proc.wait(timeout=30)
    assert proc.stdin is not None
    proc.stdin.close()
    assert json.loads((out / LOCK_FILE).read_text())["pid"] == proc.pid
    with output_lock(out, "me"):
        assert json.loads((out / LOCK_FILE).read_text())["pid"] == os.getpid()
        with output_lock(out):  # re-entrant in one process
            pass
        assert (out / LOCK_FILE).exists()
    assert not (out / LOCK_FILE).exists()
