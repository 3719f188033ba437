"""The law families outside the ramp (studies.law_families): the laws by hand, the CSV against
its rule and the study's block."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from shimmy_env.control import ControllerConfig
from studies import law_families as lf

CFG = ControllerConfig(observation_mode="sensor", c_min=20.0, c_max=200.0)
STUDY = Path(__file__).resolve().parents[2] / "studies" / "realistic_rounds" / "README.md"


def test_gated_ramp_damps_in_full_only_in_its_phase() -> None:
    # theta theta' > 0 for entries 0 and 3 (moving away from centre), < 0 for 1 and 2; |theta'|
    # above saturation, so the plain ramp gives c_max everywhere
    phys = {"theta": np.array([1e-3, 1e-3, -1e-3, -1e-3]), "theta_dot": np.array([0.1, -0.1, 0.1, -0.1])}
    away = lf.GatedRamp("away", 0.25, deadband=0.02, saturation=0.035, config=CFG).damping(phys)
    toward = lf.GatedRamp("toward", 0.25, deadband=0.02, saturation=0.035, config=CFG).damping(phys)
    part = 20.0 + 0.25 * 180.0
    np.testing.assert_allclose(away, [200.0, part, part, 200.0])
    np.testing.assert_allclose(toward, [part, 200.0, 200.0, part])
    # level 1 is the plain ramp, and below the deadband both give c_min
    plain = lf.GatedRamp("away", 1.0, deadband=0.02, saturation=0.035, config=CFG).damping(phys)
    np.testing.assert_allclose(plain, 200.0)
    slow = {"theta": np.array([1e-3]), "theta_dot": np.array([0.01])}
    assert lf.GatedRamp("away", 0.0, config=CFG).damping(slow)[0] == pytest.approx(20.0)
    with pytest.raises(ValueError, match="phase"):
        lf.GatedRamp("sideways", 0.5, config=CFG)
    with pytest.raises(ValueError, match="level"):
        lf.GatedRamp("away", 1.5, config=CFG)


def test_envelope_ramp_holds_the_peak_rate_and_restarts_per_episode() -> None:
    T, tau = 2e-3, 0.01
    law = lf.EnvelopeRamp(tau, T, deadband=0.0, saturation=0.1, config=CFG)
    codec = CFG.obs_codec

    def obs(rate: float) -> np.ndarray:
        z = np.zeros(2)
        return codec.encode_sensor(z, z, np.full(2, rate), np.full(2, 50.0), np.full(2, 20.0))

    a, e = law.predict(obs(0.05), None, np.array([True, True]))
    np.testing.assert_allclose(e, 0.05, rtol=1e-4)  # the first sample is the envelope
    a, e = law.predict(obs(0.0), e, np.array([False, True]))  # env 1 starts a new episode
    np.testing.assert_allclose(e, [0.05 * math.exp(-T / tau), 0.0], rtol=1e-4)
    # the action commands the ramp of the envelope: C_Sh = 20 + 180 * e / 0.1
    c = 20.0 + 180.0 * e / 0.1
    np.testing.assert_allclose(a[:, 0], law.action_from_c_sh(c), atol=1e-6)
    with pytest.raises(ValueError, match="must be > 0"):
        lf.EnvelopeRamp(0.0, T, config=CFG)


def test_shaped_ramp_is_the_ramp_fraction_to_a_power() -> None:
    phys = {"theta_dot": np.array([0.0, 0.02, 0.0275, 0.035, 0.5])}
    sq = lf.ShapedRamp(2.0, deadband=0.02, saturation=0.035, config=CFG).damping(phys)
    np.testing.assert_allclose(sq, [20.0, 20.0, 20.0 + 180.0 * 0.25, 200.0, 200.0])
    one = lf.ShapedRamp(1.0, deadband=0.02, saturation=0.035, config=CFG).damping(phys)
    np.testing.assert_allclose(one, lf.RampController(deadband=0.02, saturation=0.035, config=CFG).damping(phys))
    with pytest.raises(ValueError, match="power"):
        lf.ShapedRamp(0.0, config=CFG)


def _row(family: str, law: str, rate: float, effort: float) -> dict[str, str]:
    return {"family": family, "law": law, "deadband": "0.02", "saturation": "0.035", "parameter": "",
            "lco_free_rate": f"{rate}", "mean_effort": f"{effort}", "peak_hub_accel_g": "0.5"}


def test_passing_needs_every_episode_lco_free_and_the_margin() -> None:
    rows = [_row("ramp", "ramp", 1.0, 0.4), _row("shape", "a", 1.0, 0.36), _row("shape", "b", 1.0, 0.361),
            _row("gated", "c", 0.999, 0.2)]
    assert lf.passing(rows) == ["a"]
    assert "| shape | – | 0.02, 0.035 | 100.0 % | 0.360 | 0.900 | 0.5 |" in lf.families_table(rows)
    with pytest.raises(ValueError, match="exactly one 'ramp' row"):
        lf.passing(rows[1:])


def test_the_csv_matches_the_study_and_no_law_passes() -> None:
    rows = lf.read_rows()
    # the reference is studies.ramp_tuning's least-effort pick, on the same grid
    from studies import ramp_tuning

    tuned = ramp_tuning.read_rows()
    pick = ramp_tuning.pick(tuned)["least_effort"]
    assert pick == f"ramp:deadband={lf.REFERENCE[0]:g},saturation={lf.REFERENCE[1]:g}"
    ref = next(float(r["mean_effort"]) for r in tuned if r["spec"] == pick)
    assert lf.reference_effort(rows) == pytest.approx(ref, rel=1e-5)
    assert {r["family"] for r in rows} == set(lf.FAMILIES)
    assert lf.passing(rows) == []  # the study says none passes
    m = re.search(r"<!-- law-families -->\n(.*?)\n<!-- /law-families -->", STUDY.read_text(), re.S)
    assert m, "the study lacks the law-families block"
    assert m.group(1).strip() == lf.families_table(rows).strip()


def test_the_command_line_prints_the_block_and_refuses_a_missing_csv(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert lf.main([]) == 0
    out = capsys.readouterr().out
    assert out.startswith(lf.families_table(lf.read_rows()).splitlines()[0]) and "passing the rule" in out
    assert lf.main([str(tmp_path / "none.csv")]) == 2
    assert "does not exist (write it with 'run')" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("family,law\nramp,x\n")
    assert lf.main([str(bad)]) == 2
    assert "expected columns" in capsys.readouterr().err
