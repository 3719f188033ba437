"""``lco-branches`` and ``coexistence-map`` through :func:`shimmy_env.cli.main` (in-process)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from shimmy_env.cli import coexistence_map, lco_branches, main


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_lco_branches_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = run(capsys, "lco-branches", "--c-sh", "50", "--speeds", "150:180:15", "--t-end", "10",
                       "--out", str(tmp_path), "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert set(d) >= {"folds_kmh", "branches", "start_kmh", "end_kmh"}
    assert [round(f) for f in d["folds_kmh"]] == [158, 179]
    assert d["start_kmh"] == pytest.approx(63.31, abs=0.01) and d["end_kmh"] == pytest.approx(266.65, abs=0.01)
    b = d["branches"][0]
    assert set(b) >= {"stable", "speeds_kmh", "theta_amplitude_rel", "hub_accel_g_per_rad", "frequency_hz"}
    assert any(x["stable"] for x in d["branches"]) and any(not x["stable"] for x in d["branches"])
    assert len(d["simulation"]["amplitude_rel"]) == 3
    assert json.loads((tmp_path / "lco_branches.json").read_text())["folds_kmh"] == d["folds_kmh"]
    assert (tmp_path / "lco_branches.png").stat().st_size > 10_000


def test_coexistence_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = run(capsys, "coexistence-map", "--c-sh", "50,100", "--out", str(tmp_path), "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert d["c_sh"] == [50.0, 100.0]
    lo, hi = d["coexistence_kmh"][0]
    assert lo == pytest.approx(158.24, abs=0.05) and hi == pytest.approx(178.95, abs=0.05)
    lo, hi = d["coexistence_kmh"][1]  # C_Sh = 100: a separate large branch, lower fold ~220.6 km/h
    assert 215 < lo < 225 and hi == pytest.approx(d["linear_kmh"][1])
    assert (tmp_path / "coexistence.png").exists() and (tmp_path / "coexistence.json").exists()


@pytest.mark.parametrize("argv, word", [
    (["lco-branches", "--c-sh", "-5", "--out", "x"], "'-5'"),
    (["lco-branches", "--free-play", "0", "--out", "x"], "'0'"),
    (["lco-branches", "--speeds", "100:50:1", "--out", "x"], "100:50:1"),
    (["lco-branches", "--speeds", "0:10:1", "--out", "x"], "0"),
    (["coexistence-map", "--c-sh", "50,abc", "--out", "x"], "'abc'"),
    (["coexistence-map", "--out", "x"], "--c-sh"),
])
def test_bad_input_is_one_line_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], word: str) -> None:
    rc, out, err = run(capsys, *argv)
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and word in err


def test_register_protocol() -> None:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    lco_branches.register(sub)
    coexistence_map.register(sub)
    a = parser.parse_args(["lco-branches", "--out", "d"])
    assert callable(a.func) and a.c_sh == 50.0 and a.free_play == 5e-4
    b = parser.parse_args(["coexistence-map", "--c-sh", "50:100:25", "--out", "d"])
    assert b.c_sh == [50.0, 75.0, 100.0] and callable(b.func)
