"""The ``shimmy-env`` command line, run in-process through :func:`shimmy_env.cli.main`.

Expected numbers are the values of docs/physics.md, section "Reading of the paper: results to
reproduce" and docs/physics.md, section "Critical speeds".
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from shimmy_env.cli import main, parse_float_list

SIM_KEYS = {"classification", "theta_amplitude_rad", "y_amplitude_m", "delta_amplitude_m",
            "hub_accel_peak_g", "frequency_hz"}


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    rc, out, err = run(capsys, *argv, "--json")
    assert rc == 0, err
    return json.loads(out)


# ---------------------------------------------------------------------- critical-speed
@pytest.mark.parametrize(("c_sh", "locked", "free"), [
    (50, 266.65, 63.31), (100, 288.21, 134.64), (150, 318.30, 224.58), (200, 355.87, 337.37),
])
def test_critical_speed_json(capsys: pytest.CaptureFixture[str], c_sh: float, locked: float, free: float) -> None:
    d = run_json(capsys, "critical-speed", "--c-sh", str(c_sh))
    assert d["critical_speed_kmh"] == pytest.approx(locked, abs=0.02)
    assert d["steering_free"] is False
    assert d["c_sh"] == c_sh and d["damping"] == "ratio"
    assert d["locked"]["critical_speed_kmh"] == pytest.approx(locked, abs=0.02)
    assert d["free"]["critical_speed_kmh"] == pytest.approx(free, abs=0.02)
    assert d["critical_speed_mps"] == pytest.approx(d["critical_speed_kmh"] / 3.6)


def test_critical_speed_steering_free_and_literal(capsys: pytest.CaptureFixture[str]) -> None:
    d = run_json(capsys, "critical-speed", "--c-sh", "50", "--steering-free")
    assert d["steering_free"] is True
    assert d["critical_speed_kmh"] == pytest.approx(63.31, abs=0.02)
    assert d["frequency_hz"] == pytest.approx(10.5, abs=0.3)
    d = run_json(capsys, "critical-speed", "--damping", "literal")
    assert d["damping"] == "literal"
    assert d["critical_speed_kmh"] == pytest.approx(235.0, abs=0.5)
    assert d["free"]["critical_speed_kmh"] == pytest.approx(56.6, abs=0.1)


def test_critical_speed_text_and_param(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(capsys, "critical-speed", "--c-sh", "75")
    assert rc == 0 and len(out.strip().splitlines()) == 1
    assert "km/h" in out and "steering free" in out
    # --param changes the model: a stiffer tire changes the critical speed
    base = run_json(capsys, "critical-speed")["critical_speed_kmh"]
    other = run_json(capsys, "critical-speed", "--param", "K_Delta=300e3")["critical_speed_kmh"]
    assert other != pytest.approx(base, abs=0.1)


# ---------------------------------------------------------------------- simulate
@pytest.mark.parametrize(("speed", "cls"), [("60", "decay"), ("150", "lco")])
def test_simulate_classification(capsys: pytest.CaptureFixture[str], speed: str, cls: str) -> None:
    d = run_json(capsys, "simulate", "--speed", speed, "--free-play", "5e-4", "--c-sh", "50", "--t-end", "20")
    assert SIM_KEYS <= set(d)
    assert d["classification"] == cls
    if cls == "lco":
        assert d["hub_accel_peak_g"] == pytest.approx(0.125, abs=0.002)  # paper 0.12 g
        assert d["theta_amplitude_rad"] / 5e-4 == pytest.approx(1.13, abs=0.05)
        assert 17.0 < d["frequency_hz"] < 19.0
    else:
        assert d["theta_amplitude_rad"] < 1e-6


def test_simulate_issue_example(capsys: pytest.CaptureFixture[str]) -> None:
    d = run_json(capsys, "simulate", "--speed", "120", "--free-play", "2e-3", "--c-sh", "50", "--t-end", "20")
    assert SIM_KEYS <= set(d)
    for k in SIM_KEYS - {"classification"}:
        assert isinstance(d[k], float) and math.isfinite(d[k]), k
    assert d["classification"] == "lco"
    assert d["initial_state"][2] == pytest.approx(0.2356, abs=1e-4)  # the paper's IC
    assert d["initial_state"][3] == pytest.approx(-3.1416, abs=1e-4)


def test_simulate_initial_state_and_scale(capsys: pytest.CaptureFixture[str]) -> None:
    # 170 km/h: the paper IC lands on the small LCO, a 10x IC on the large one
    # (docs/physics.md, section "Two coexisting limit cycles")
    small = run_json(capsys, "simulate", "--speed", "170", "--free-play", "5e-4")
    large = run_json(capsys, "simulate", "--speed", "170", "--free-play", "5e-4", "--ic-scale", "10")
    assert small["theta_amplitude_rad"] / 5e-4 < 1.5 < 2.0 < large["theta_amplitude_rad"] / 5e-4
    ic = ",".join(str(10 * x) for x in small["initial_state"])
    same = run_json(capsys, "simulate", "--speed", "170", "--free-play", "5e-4", "--initial-state", ic)
    assert same["theta_amplitude_rad"] == pytest.approx(large["theta_amplitude_rad"], rel=1e-9)


def test_simulate_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(capsys, "simulate", "--speed", "150", "--free-play", "5e-4", "--t-end", "5")
    assert rc == 0
    assert "classification" in out and "lco" in out and "km/h" in out


def test_simulate_failed_run_json_has_nulls(capsys: pytest.CaptureFixture[str]) -> None:
    d = run_json(capsys, "simulate", "--speed", "340", "--t-end", "20")  # linear, above V_cr
    assert d["classification"] == "diverge" and d["failed"] is True
    assert d["hub_accel_peak_g"] is None  # inf is not JSON


def test_simulate_plot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "sub" / "run.png"
    rc, out, err = run(capsys, "simulate", "--speed", "150", "--free-play", "5e-4", "--t-end", "3",
                       "--plot", str(png))
    assert rc == 0, err
    assert png.exists() and png.stat().st_size > 20_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_dtau_and_damping_options(capsys: pytest.CaptureFixture[str]) -> None:
    a = run_json(capsys, "simulate", "--speed", "150", "--free-play", "5e-4", "--t-end", "10")
    b = run_json(capsys, "simulate", "--speed", "150", "--free-play", "5e-4", "--t-end", "10", "--dtau", "0.005")
    assert b["dt_s"] == pytest.approx(a["dt_s"] / 2)
    assert b["hub_accel_peak_g"] == pytest.approx(a["hub_accel_peak_g"], rel=0.01)
    c = run_json(capsys, "simulate", "--speed", "150", "--free-play", "5e-4", "--t-end", "5", "--damping", "literal")
    assert c["damping"] == "literal"


# ---------------------------------------------------------------------- bad arguments
@pytest.mark.parametrize(("argv", "needle"), [
    (["simulate", "--speed", "-5"], "-5"),
    (["simulate", "--speed=-5"], "-5"),
    (["simulate", "--speed", "100", "--free-play", "nan"], "nan"),
    (["simulate", "--speed", "inf"], "inf"),
    (["simulate", "--speed", "fast"], "fast"),
    (["simulate"], "--speed"),
    (["frobnicate"], "frobnicate"),
    ([], "COMMAND"),
    (["simulate", "--speed", "100", "--t-end", "0"], "t-end"),
    (["simulate", "--speed", "100", "--dtau", "2"], "dtau"),
    (["simulate", "--speed", "100", "--initial-state", "1,2"], "1,2"),
    (["simulate", "--speed", "100", "--param", "K_S=-1"], "K_S"),
    (["simulate", "--speed", "100", "--param", "nope=1"], "nope"),
    (["simulate", "--speed", "100", "--param", "K_S=abc"], "abc"),
    (["simulate", "--speed", "100", "--param", "damping=wrong"], "wrong"),
    (["critical-speed", "--c-sh", "-1"], "-1"),
    (["critical-speed", "--damping", "foo"], "foo"),
    (["sweep", "--speeds", "10:5:1"], "10:5:1"),
    (["sweep", "--speeds", "10:20:0"], "10:20:0"),
    (["sweep", "--speeds", "10,,20"], "10,,20"),
    (["sweep", "--speeds", "10,20", "--free-play", "-1e-3"], "-0.001"),
])
def test_bad_arguments_exit_2_one_line(capsys: pytest.CaptureFixture[str], argv: list[str], needle: str) -> None:
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "error" in lines[0] and needle in lines[0]
    assert "Traceback" not in err and out == ""


def test_help_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(capsys, "--help")
    assert rc == 0 and "critical-speed" in out
    rc, out, _ = run(capsys, "simulate", "--help")
    assert rc == 0 and "--free-play" in out


def test_parse_float_list() -> None:
    assert parse_float_list("10:350:5")[:3] == [10.0, 15.0, 20.0]
    assert len(parse_float_list("10:350:5")) == 69
    assert parse_float_list("10:30:10,50,60") == [10.0, 20.0, 30.0, 50.0, 60.0]
    assert parse_float_list("0:0.3:0.1") == [0.0, 0.1, 0.2, 0.3]
    assert parse_float_list("5e-4,1e-3") == [5e-4, 1e-3]


# ---------------------------------------------------------------------- sweep
def test_sweep_writes_csv_and_plots(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out_dir = tmp_path / "sw"
    rc, out, err = run(capsys, "sweep", "--speeds", "50:150:50,200", "--free-play", "5e-4,1e-3",
                       "--c-sh", "50,150", "--t-end", "10", "--out", str(out_dir))
    assert rc == 0, err
    with (out_dir / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 * 2 * 2
    assert {float(r["speed_kmh"]) for r in rows} == {50.0, 100.0, 150.0, 200.0}
    assert {float(r["free_play_rad"]) for r in rows} == {5e-4, 1e-3}
    assert {float(r["c_sh"]) for r in rows} == {50.0, 150.0}
    want = {"speed_kmh", "free_play_rad", "c_sh", "classification", "theta_amplitude_rad", "hub_accel_peak_g",
            "frequency_hz"}
    assert want <= set(rows[0])
    by = {(float(r["speed_kmh"]), float(r["free_play_rad"]), float(r["c_sh"])): r for r in rows}
    assert by[(50.0, 5e-4, 50.0)]["classification"] == "decay"
    assert by[(150.0, 5e-4, 50.0)]["classification"] == "lco"
    assert by[(150.0, 5e-4, 150.0)]["classification"] == "decay"
    assert float(by[(150.0, 5e-4, 50.0)]["hub_accel_peak_g"]) == pytest.approx(0.125, abs=0.002)
    for png in ("hub_accel_by_free_play.png", "hub_accel_by_c_sh.png", "classification_map.png"):
        assert (out_dir / png).stat().st_size > 10_000, png
    meta = json.loads((out_dir / "sweep.json").read_text())
    assert meta["n_runs"] == 16 and sum(meta["classification_counts"].values()) == 16


def test_sweep_json_no_plots(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d = run_json(capsys, "sweep", "--speeds", "100,150", "--free-play", "5e-4", "--t-end", "5",
                 "--out", str(tmp_path), "--no-plots", "--no-progress")
    assert d["n_runs"] == 2 and not (tmp_path / "classification_map.png").exists()


# ---------------------------------------------------------------------- validate
def test_validate_full(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, out, err = run(capsys, "validate", "--out", str(tmp_path))
    md = (tmp_path / "validation.md").read_text()
    assert rc == 0, md
    assert "FAIL" not in md and md.count("**PASS**") >= 25
    rep = json.loads((tmp_path / "validation.json").read_text())
    assert rep["passed"] and rep["n_failed"] == 0 and rep["n_checks"] == md.count("**PASS**")
    ids = {c["id"] for c in rep["checks"]}
    assert {"vcr_linear_50", "vcr_free_50", "vcr_literal", "fp_decay_60", "fp_small_lco_zone",
            "fp_large_lco_180", "hub_150_fp5e-4", "hub_150_fp5e-3", "csh150_150_decay",
            "f_steering_free"} <= ids
    for name in ("fig3", "fig5", "fig6", "fig7", "fig8", "fig9"):
        assert Path(rep["figures"][name]).stat().st_size > 20_000, name
    assert "[1/7]" in err  # progress lines (its run time is a benchmark's business, not a test's)


def test_validate_checks_only_json(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d = run_json(capsys, "validate", "--out", str(tmp_path), "--no-figures", "--quiet")
    assert d["passed"] is True and d["figures"] == {}
    folds = {c["id"]: c for c in d["checks"] if c["id"] in ("lco_upper_fold_50", "lco_lower_fold_50")}
    assert set(folds) == {"lco_upper_fold_50", "lco_lower_fold_50"}  # continuation folds vs brute force
    assert all(c["passed"] and c["verdict"] == "PASS" for c in folds.values())
    assert folds["lco_upper_fold_50"]["value"] == pytest.approx(178.95, abs=0.05)
    assert folds["lco_lower_fold_50"]["value"] == pytest.approx(158.24, abs=0.05)
    assert "continuation folds vs brute-force" in (tmp_path / "validation.md").read_text()
    assert (tmp_path / "validation.md").exists()


# ---------------------------------------------------------------------- entry points
def test_python_dash_m(tmp_path: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "shimmy_env", "critical-speed", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["critical_speed_kmh"] == pytest.approx(266.65, abs=0.02)
    r = subprocess.run([sys.executable, "-m", "shimmy_env", "simulate", "--speed", "-5"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
