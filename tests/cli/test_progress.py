"""Progress output knows where it goes: a tqdm bar on a terminal, a few plain lines into a
file or a pipe, never redrawn frames (issue #24)."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest

from shimmy_env.cli.main import main
from shimmy_env.progress import PLAIN_LINES, PlainProgress, interactive, progress_bar


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_tqdm_and_a_file_gets_lines() -> None:
    from tqdm.auto import tqdm

    bar = progress_bar(10, "x", "step", stream=_Terminal())
    assert isinstance(bar, tqdm)
    bar.close()
    buf = io.StringIO()
    plain = progress_bar(1000, "x", "step", stream=buf)
    assert isinstance(plain, PlainProgress) and not interactive(buf)
    for _ in range(1000):
        plain.update(1)
    plain.close()
    lines = buf.getvalue().splitlines()
    assert len(lines) == PLAIN_LINES and lines[-1].startswith("x: 100 % (1000/1000 step)")
    assert "\r" not in buf.getvalue()


def test_plain_progress_takes_big_steps_and_new_labels() -> None:
    buf = io.StringIO()
    plain = PlainProgress(100, "a", "s", buf)
    plain.update(60)  # past two quarters at once: one line
    plain.set_description("b")
    plain.update(40)
    plain.update(10)  # past the end: nothing more
    assert buf.getvalue().splitlines() == [buf.getvalue().splitlines()[0], buf.getvalue().splitlines()[1]]
    first, last = buf.getvalue().splitlines()
    assert first.startswith("a: 50 % (60/100 s)") and last.startswith("b: 100 % (100/100 s)")


@pytest.mark.parametrize("command", [
    ["evaluate", "--controllers", "passive:50", "--speeds", "100,150", "--free-play", "1e-3",
     "--initial-conditions", "1", "--passive-sweep", "50", "--t-end", "1.5", "--no-plots", "--out", "{tmp}/ev"],
    ["sweep", "--speeds", "100,150", "--t-end", "1", "--no-plots", "--out", "{tmp}/sw"],
])
def test_progress_into_a_file_stays_small(command: list[str], tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    log = tmp_path / "stderr.txt"
    with log.open("w") as fh:
        monkeypatch.setattr(sys, "stderr", fh)
        assert main([a.replace("{tmp}", str(tmp_path)) for a in command]) == 0
    text = log.read_text()
    assert "\r" not in text and len(text.encode()) < 1024, text
    assert "100 %" in text  # the lines are there
