"""The realistic held-out targets table and front (studies.results.realistic) on hand-made rows."""

from __future__ import annotations

from pathlib import Path

import pytest

from studies.results.realistic import BASELINE_FACTOR, best_baseline, main, plot_front, targets_table


def _row(label: str, rate: float, effort: float, peak: float, group: str = "", seed: str = "",
         shipped: str = "0", least_passive: float = 180.0) -> dict[str, str]:
    return {"label": label, "group": group, "title": group, "seed": seed, "shipped": shipped, "measures": "x",
            "lco_free_rate": repr(rate), "mean_effort": repr(effort), "least_passive_c_sh": repr(least_passive),
            "effort_vs_least_passive": repr(effort / (least_passive / 200.0)), "rms_hub_accel_g": "0.05",
            "peak_hub_accel_g": repr(peak)}


ROWS = [
    _row("passive:200", 1.0, 0.997, 0.40),
    _row("onoff", 1.0, 0.50, 0.45),
    _row("cheap_but_lossy", 0.9, 0.20, 0.60),  # less suppression: not a baseline of equal suppression
    _row("a seed 0", 1.0, 0.449, 0.39, group="a", seed="0", shipped="1"),
    _row("a seed 1", 1.0, 0.451, 0.41, group="a", seed="1"),
]


def test_best_baseline_is_the_least_effort_law_of_equal_suppression() -> None:
    assert best_baseline(ROWS, 1.0)["label"] == "onoff"
    assert best_baseline(ROWS, 0.9)["label"] == "cheap_but_lossy"
    with pytest.raises(ValueError, match="no baseline"):
        best_baseline(ROWS, 0.5)


def test_targets_table_marks_each_target() -> None:
    table = targets_table(ROWS).splitlines()
    assert len(table) == 4  # header, rule, two seeds
    s0, s1 = table[2], table[3]
    # 0.449 / 0.5 = 0.898 <= 0.9 (met), 0.451 / 0.5 = 0.902 (missed); peaks 0.39 / 0.40 and 0.41 / 0.40
    assert "`a` seed 0 (shipped)" in s0 and "0.898: met" in s0 and "0.975: met" in s0
    assert "0.902: **missed**" in s1 and "1.025: **missed**" in s1
    assert "(`onoff`, 0.500)" in table[0]  # one binding baseline: named once, in the header
    # seeds of another suppression meet another baseline, named in their cell
    mixed = targets_table([*ROWS, _row("b seed 0", 0.9, 0.19, 0.39, group="b", seed="0")]).splitlines()
    assert "(`onoff`" not in mixed[0] and "of `onoff`'s 0.500" in mixed[2]
    assert "0.950 of `cheap_but_lossy`'s 0.200: **missed**" in mixed[4] and "90.0 %: **missed**" in mixed[4]
    # effort / least passive = 0.449 / 0.9 = 0.499 <= 0.6
    assert "0.499: met" in s0
    assert BASELINE_FACTOR == 0.9


def test_targets_need_the_reference_row(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="passive:200"):
        targets_table(ROWS[1:])
    assert main([str(tmp_path / "missing.csv")]) == 2


def test_plot_front_writes_a_figure(tmp_path: Path) -> None:
    out = plot_front(ROWS, tmp_path / "front.png")
    assert out.is_file() and out.stat().st_size > 10_000


def test_ramp_picks_follow_their_rules_and_are_the_tables_baselines() -> None:
    from studies import ramp_tuning
    from studies.results.realistic import DEFAULT, read_rows

    rows = ramp_tuning.read_rows()
    picks = ramp_tuning.pick(rows)
    assert [r["spec"] for r in rows] == ["passive:200", *ramp_tuning.sweep_specs(),
                                         *ramp_tuning.schedule_specs(picks["least_effort_peak"])]
    assert len(rows) == 1 + 170 + 12
    # the rules, re-checked here: LCO-free everywhere, nothing cheaper among those (and with the peak bound)
    ref_peak = float(rows[0]["peak_hub_accel_g"])
    n_plain = len(ramp_tuning.sweep_specs())
    plain, sched = rows[1:1 + n_plain], rows[1 + n_plain:]
    for key, pool, bound in (("least_effort", plain, float("inf")), ("least_effort_peak", plain, ref_peak),
                             ("scheduled", sched, ramp_tuning.TEACHER_PEAK_G)):
        best = next(r for r in pool if r["spec"] == picks[key])
        assert float(best["lco_free_rate"]) == 1.0 and float(best["peak_hub_accel_g"]) <= bound
        assert not any(float(r["lco_free_rate"]) == 1.0 and float(r["peak_hub_accel_g"]) <= bound
                       and float(r["mean_effort"]) < float(best["mean_effort"]) for r in pool)
    # the picks (and no other ramp) are baselines of the held-out table
    held = {r["label"] for r in read_rows(DEFAULT) if not r["group"] and r["label"].startswith("ramp")}
    assert held == set(picks.values())


def test_ramp_pick_on_hand_made_rows() -> None:
    from studies.ramp_tuning import pick

    def r(spec: str, rate: float, eff: float, pk: float) -> dict[str, str]:
        return {"spec": spec, "deadband": "", "saturation": "", "speed_exponent": "0", "ref_speed_kmh": "150",
                "lco_free_rate": repr(rate),
                "mean_effort": repr(eff), "peak_hub_accel_g": repr(pk)}

    rows = [r("passive:200", 1.0, 1.0, 0.5), r("a", 0.99, 0.1, 0.1), r("b", 1.0, 0.3, 0.6), r("c", 1.0, 0.4, 0.45)]
    assert pick(rows) == {"least_effort": "b", "least_effort_peak": "c"}  # no schedule rows: two picks
    with pytest.raises(ValueError, match="no swept law"):
        pick(rows[:2])


def test_oracle_effort_picks_the_cheapest_lco_free_law_per_group() -> None:
    import numpy as np

    from studies.ramp_tuning import oracle_effort

    # 3 laws x 4 episodes; episodes 0, 1 in group A, 2, 3 in group B
    ok = np.array([[1, 1, 1, 1], [1, 0, 1, 1], [1, 1, 0, 1]], dtype=bool)
    eff = np.array([[0.5, 0.5, 0.5, 0.5], [0.1, 0.1, 0.2, 0.2], [0.3, 0.3, 0.1, 0.1]])
    groups = np.array(["A", "A", "B", "B"])
    # A: law 1 fails episode 1, law 2 (0.6) beats law 0 (1.0); B: law 2 fails, law 1 (0.4)
    assert oracle_effort(ok, eff, groups) == pytest.approx((0.6 + 0.4) / 4)
    # one group: the single law LCO-free everywhere; one group per episode: the cheapest per episode
    assert oracle_effort(ok, eff, np.zeros(4)) == pytest.approx(0.5)
    assert oracle_effort(ok, eff, np.arange(4)) == pytest.approx((0.1 + 0.3 + 0.2 + 0.1) / 4)
    # two-column labels group like their tuples
    two = np.array([[1, 0], [1, 0], [2, 0], [2, 0]])
    assert oracle_effort(ok, eff, two) == pytest.approx(oracle_effort(ok, eff, groups))
    with pytest.raises(ValueError, match="no law is feasible"):
        oracle_effort(ok[1:], eff[1:], np.zeros(4))
    with pytest.raises(ValueError, match="n_laws, n_episodes"):
        oracle_effort(ok, eff[:, :3], groups)


def test_oracle_csv_is_ordered_and_relative_to_the_least_effort_pick() -> None:
    from studies import ramp_tuning

    rows = ramp_tuning.read_rows()
    least = next(float(r["mean_effort"]) for r in rows if r["spec"] == ramp_tuning.pick(rows)["least_effort"])
    peak_pick = next(float(r["mean_effort"]) for r in rows
                     if r["spec"] == ramp_tuning.pick(rows)["least_effort_peak"])
    oracle = {(r["scope"], r["constraint"]): r for r in ramp_tuning.read_oracle()}
    assert list(oracle) == [(s, c) for c in ramp_tuning.ORACLE_CONSTRAINTS for s in ramp_tuning.ORACLE_SCOPES]
    for c, single in zip(ramp_tuning.ORACLE_CONSTRAINTS, (least, peak_pick)):
        eff = [float(oracle[s, c]["mean_effort"]) for s in ramp_tuning.ORACLE_SCOPES]
        # finer groups can only lower the bound, and the coarsest is at most the single best law
        # under the same constraint (the least_effort pick, or least_effort_peak with the peak)
        assert eff[2] <= eff[1] <= eff[0] <= single
        for s, e in zip(ramp_tuning.ORACLE_SCOPES, eff):
            assert float(oracle[s, c]["vs_least_effort"]) == pytest.approx(e / least, rel=1e-5)
        groups = [int(oracle[s, c]["groups"]) for s in ramp_tuning.ORACLE_SCOPES]
        assert groups[0] < groups[1] < groups[2]
    # a further constraint can only raise the bound
    for s in ramp_tuning.ORACLE_SCOPES:
        assert float(oracle[s, "lco_free_peak"]["mean_effort"]) >= float(oracle[s, "lco_free"]["mean_effort"])


def test_oracle_table_pivots_the_constraints_and_refuses_gaps() -> None:
    from studies.ramp_tuning import ORACLE_CONSTRAINTS, ORACLE_SCOPES, oracle_table

    rows = [{"scope": s, "constraint": c, "groups": str(10 ** i), "mean_effort": f"{0.3 + 0.01 * i + 0.1 * j}",
             "vs_least_effort": f"{0.9 + 0.01 * i + 0.1 * j}"}
            for j, c in enumerate(ORACLE_CONSTRAINTS) for i, s in enumerate(ORACLE_SCOPES)]
    lines = oracle_table(rows).splitlines()
    assert len(lines) == 2 + len(ORACLE_SCOPES)
    assert lines[3].endswith("| 10 | 0.310 | 0.910 | 0.410 | 1.010 |")
    with pytest.raises(ValueError, match="lacks a constraint"):
        oracle_table(rows[:-1])
    with pytest.raises(ValueError, match="unknown oracle constraint"):
        oracle_table([{**rows[0], "constraint": "peak_only"}])


def test_variant_table_needs_every_variant_per_controller() -> None:
    from studies.results.realistic import variant_table

    def r(name: str, v: str, rate: float) -> dict[str, str]:
        return {"controller": name, "variant": v, "env_kwargs": '{"x": 1}', "lco_free_rate": repr(rate),
                "mean_effort": "0.5", "rms_hub_accel_g": "0.05", "peak_hub_accel_g": "0.4"}

    table = variant_table([r("a", "plain", 1.0), r("a", "late", 0.9), r("b", "plain", 1.0), r("b", "late", 1.0)])
    lines = table.splitlines()
    assert "late (`{\"x\": 1}`)" in lines[0]
    assert lines[2] == "| `a` | 100.0 % / 0.500 / 0.400 | 90.0 % / 0.500 / 0.400 |"
    with pytest.raises(ValueError, match="lacks a row"):
        variant_table([r("a", "plain", 1.0), r("a", "late", 0.9), r("b", "plain", 1.0)])
