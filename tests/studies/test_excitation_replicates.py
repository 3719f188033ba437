"""``studies.excitation_replicates``: the held-out peak comparison over excitation seeds."""

from __future__ import annotations

from pathlib import Path

import pytest

from studies.excitation_replicates import main, read_rows, replicate_table, run, write_rows

#: A small piece of the held-out grid: one high speed, one large free play (6 ICs).
SMALL = {"speeds_kmh": (285.0,), "free_plays_rad": (7e-3,)}


def test_replicates_pair_every_episode_with_passive_cmax(tmp_path: Path) -> None:
    rows = run(["cmax=passive:200", "passive:182", "onoff"], [400001, 500001], progress=False, **SMALL)
    assert [(r["controller"], r["seed"]) for r in rows] == [
        (c, s) for s in (400001, 500001) for c in ("cmax", "passive:182", "onoff")]
    for r in rows:
        assert r["n_episodes"] == 6
    cmax = [r for r in rows if r["controller"] == "cmax"]
    # passive 200 under another name is the reference itself: same episodes, same excitation
    for r in cmax:
        assert r["peak_hub_accel_g"] == r["reference_peak_hub_accel_g"]
        assert r["paired_median_ratio"] == 1.0 and r["frac_episodes_le_cmax"] == 1.0
    # another excitation seed is another runway: the reference's worst peak changes
    assert cmax[0]["reference_peak_hub_accel_g"] != cmax[1]["reference_peak_hub_accel_g"]
    # 182 at 285 km/h, 7e-3 rad rattles inside the gap (README: 1-3 g at 295 km/h): worse than C_max
    soft = [r for r in rows if r["controller"] == "passive:182"]
    assert all(float(r["paired_median_ratio"]) > 1.0 for r in soft)  # type: ignore[arg-type]

    path = write_rows(rows, tmp_path / "r.csv")
    text = replicate_table(read_rows(path))
    line = {ln.split(" | ")[0]: ln for ln in text.splitlines()}
    cmax_line = line["| `cmax`"]
    assert cmax_line.startswith("| `cmax` | 100.0 % |") and cmax_line.endswith("| 2 of 2 | 100 % | 1.000 |")
    assert "| 0 of 2 | 0 % |" in line["| `passive:182`"]
    assert text.count("\n") == 2 + 3  # header, rule, reference, three controllers
    assert main([str(path), "--plot", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").stat().st_size > 10_000


def test_replicates_refuse_the_tuning_seed_and_the_reference_name() -> None:
    with pytest.raises(ValueError, match="tuning grid"):
        run(["onoff"], [100000], progress=False, **SMALL)
    with pytest.raises(ValueError, match="reference"):
        run(["passive:200"], [400001], progress=False, **SMALL)
    assert main(["run", "--seeds", "100000", "--controllers", "onoff"]) == 2
    assert main(["/nonexistent.csv"]) == 2
