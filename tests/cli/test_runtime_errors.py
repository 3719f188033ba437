"""Runtime failures and signals keep the error contract: one line on stderr, no traceback,
exit 1 for a failure (a full disk), 130 on Ctrl-C (issue #26): ``python -m
shimmy_env.cli.evaluate`` in-process through runpy, and ``tune``."""

from __future__ import annotations

import errno
import runpy
import sys
from pathlib import Path
from typing import Any

import pytest

TINY = ["--controllers", "passive:50", "--speeds", "100", "--free-play", "1e-3", "--initial-conditions", "1",
        "--passive-sweep", "50", "--t-end", "1", "--no-plots", "--no-progress"]


def _full_disk(*a: Any, **k: Any) -> None:
    raise OSError(errno.ENOSPC, "No space left on device")


def _ctrl_c(*a: Any, **k: Any) -> None:
    raise KeyboardInterrupt


@pytest.mark.parametrize("fault,status,needle", [(_full_disk, 1, "No space left on device"),
                                                 (_ctrl_c, 130, "interrupted")])
def test_python_m_evaluate_on_a_full_disk_and_on_ctrl_c(fault: Any, status: int, needle: str, tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    import shimmy_env.evaluation.api as api

    monkeypatch.setattr(api, "write_csv", fault)  # the first write of episodes.csv
    monkeypatch.setattr(sys, "argv", ["evaluate", *TINY, "--out", str(tmp_path / "ev")])
    monkeypatch.delitem(sys.modules, "shimmy_env.cli.evaluate", raising=False)  # as in a fresh `python -m`
    with pytest.raises(SystemExit) as e:
        runpy.run_module("shimmy_env.cli.evaluate", run_name="__main__")
    err = capsys.readouterr().err
    assert e.value.code == status, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err and needle in err, err


def test_evaluate_from_python_still_raises_on_a_bad_command_line(tmp_path: Path) -> None:
    from shimmy_env.cli.evaluate import main

    with pytest.raises(ValueError, match="valid controller specs"):
        main(["--controllers", "bogus", "--out", str(tmp_path)])


def test_tune_on_ctrl_c_is_one_line_exit_130(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capfd: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("optuna")
    pytest.importorskip("stable_baselines3")
    import shimmy_env.train as train_pkg
    from shimmy_env.cli.main import main

    monkeypatch.setattr(train_pkg, "train", _ctrl_c)  # Ctrl-C in the first trial's training
    code = main(["tune", "--config", "ppo", "--n-trials", "1", "--n-timesteps", "256", "--storage",
                 str(tmp_path / "tune.log"), "--out", str(tmp_path / "tune")])
    err = capfd.readouterr().err  # Optuna's logger writes to the process's stderr
    assert code == 130, err
    assert err.splitlines() == ["shimmy-env: interrupted"], err
