"""The rule and the fronts of the mpc_oracle study (studies/mpc_oracle)."""

from __future__ import annotations

import math

import pytest

from studies.mpc_oracle.__main__ import choose, gap_closed, mpc_front, pays, seed_models


def _m(effort: float, peak: float, lco: float = 1.0) -> dict[str, float]:
    return {"mean_effort": effort, "peak_hub_accel_g": peak, "lco_free_rate": lco}


def test_a_larger_setting_pays_only_with_1_percent_less_effort_at_no_higher_peak() -> None:
    v = _m(0.50, 0.30)
    assert pays(_m(0.495, 0.30), v)            # exactly 1 % lower, same peak
    assert not pays(_m(0.4951, 0.20), v)       # less than 1 %
    assert not pays(_m(0.40, 0.3001), v)       # higher peak
    assert not pays(_m(0.40, 0.20, 0.99), v)   # an LCO on one more episode


def test_the_chosen_setting_is_the_smallest_no_larger_one_pays_against() -> None:
    # 25 -> 50 pays; nothing after 50 pays against 50 (100 is flat, 200 is lower but peaks higher)
    axis = [_m(0.50, 0.30), _m(0.45, 0.28), _m(0.449, 0.28), _m(0.40, 0.35)]
    assert choose(axis) == (1, True)
    # a later doubling that pays (a plateau, then a drop) moves the choice past the plateau
    axis[3] = _m(0.40, 0.27)
    assert choose(axis) == (3, False)  # the largest: the stopping claim is not shown


def test_the_planner_front_interpolates_its_non_dominated_points() -> None:
    pts = [(0.20, 0.50), (0.30, 0.40), (0.25, 0.52), (0.40, 0.36)]  # (0.25, 0.52) is dominated
    assert math.isnan(mpc_front(pts, 0.19))
    assert mpc_front(pts, 0.20) == 0.50
    assert mpc_front(pts, 0.25) == pytest.approx(0.45, rel=1e-12)
    assert mpc_front(pts, 0.35) == pytest.approx(0.38, rel=1e-12)
    assert mpc_front(pts, 1.0) == 0.36


def test_gap_closed_is_zero_on_the_laws_front_and_one_on_the_planners() -> None:
    assert gap_closed(0.45, 0.40, 0.45) == 0.0
    assert gap_closed(0.45, 0.40, 0.40) == 1.0
    assert gap_closed(0.45, 0.40, 0.475) == pytest.approx(-0.5, rel=1e-12)
    for lf, pf in ((math.nan, 0.4), (0.45, math.nan), (0.40, 0.40), (0.40, 0.45)):
        assert math.isnan(gap_closed(lf, pf, 0.42))


def test_seed_folders_are_labelled_by_method(tmp_path) -> None:
    for method, s in (("residual", 0), ("residual", 2), ("dagger", 1)):
        d = tmp_path / method / f"seed{s}"
        d.mkdir(parents=True)
        (d / "model.zip").write_bytes(b"")
    got = seed_models([str(tmp_path / "residual" / "seed2"), str(tmp_path / "dagger" / "seed1" / "model.zip")])
    assert [(m, s) for m, s, _ in got] == [("residual", 2), ("dagger", 1)]
    with pytest.raises(ValueError, match="no model.zip"):
        seed_models([str(tmp_path)])


def test_the_planners_defaults_are_the_studys_choice() -> None:
    """A bare ``mpc_oracle`` is the measured reference: its horizon, samples and iterations are
    the ones the study's rule picks from its sweep.csv, at the sweep's limit."""
    from shimmy_env.control.mpc import MPCOracle
    from studies.mpc_oracle.__main__ import LIMIT, chosen_from_csv

    c = MPCOracle()
    assert (c.horizon, c.samples, c.iterations) == chosen_from_csv()
    assert c.limit_g == LIMIT


def test_the_held_out_csv_follows_its_own_fronts() -> None:
    """heldout.csv's fronts, target ratios and gaps are the README's definitions applied to its
    own rows: the laws' front of its eleven law rows and the planner's of its LCO-free points."""
    from studies.mpc_oracle.__main__ import LAWS, front, load_heldout

    rows = load_heldout()
    laws = {r["controller"]: r for r in rows if r["kind"] == "law"}
    assert set(laws) == set(LAWS)
    pts = [(r["peak_hub_accel_g"], r["mean_effort"]) for r in rows if r["kind"] == "mpc" and r["lco_free_rate"] == 1]
    assert pts
    for r in rows:
        f, law = front(laws, r["peak_hub_accel_g"])
        assert r["front_law"] == law
        for got, want in ((r["front_effort"], f), (r["target_ratio"], r["mean_effort"] / f),
                          (r["mpc_front_effort"], mpc_front(pts, r["peak_hub_accel_g"]))):
            assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want, rel=1e-5)
        if r["kind"] == "learned":
            # the CSV holds 6 significant digits and a gap's denominator can be ~1e-3: 1e-2 relative
            want = gap_closed(f, mpc_front(pts, r["peak_hub_accel_g"]), r["mean_effort"])
            got = r["gap_closed"]
            assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want, rel=1e-2)
