"""The CEM search of a feature ramp (studies.cem_law): the law by hand, the optimiser on a toy
problem, the CSV against its rule and the study's block."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from shimmy_env.control import ControllerConfig, RampController
from studies import cem_law as cl

CFG = ControllerConfig(observation_mode="sensor", c_min=20.0, c_max=200.0)
STUDY = Path(__file__).resolve().parents[2] / "studies" / "realistic_rounds" / "README.md"


def _obs(rate: np.ndarray, theta: float = 0.0, accel: float = 0.0) -> np.ndarray:
    n = len(rate)
    return CFG.obs_codec.encode_sensor(np.full(n, accel), np.full(n, theta), rate, np.full(n, 50.0), np.full(n, 20.0))


def test_the_start_point_is_the_ramp_pick() -> None:
    rate = np.array([0.0, 0.019, 0.02, 0.0275, 0.035, 0.3, -0.03])
    law = cl.FeatureRamp(cl.ramp_parameters(), CFG)
    ramp = RampController(deadband=cl.RAMP[0], saturation=cl.RAMP[1], config=CFG)
    a, _ = law.predict(_obs(rate), None, np.ones(len(rate), dtype=bool))
    b, _ = ramp.predict(_obs(rate))
    np.testing.assert_allclose(a, b, atol=2e-6)  # float32 observations: rates to ~1e-7 rad/s


def test_lagged_rates_shift_and_restart_per_episode() -> None:
    # only the lag-2 weight: u = |theta'| two steps back / 0.01
    p = np.zeros(len(cl.FEATURES) + 1)
    p[2] = 1.0
    law = cl.FeatureRamp(p, CFG)
    start = np.array([True, True])
    _, s = law.predict(_obs(np.array([0.005, 0.005])), None, start)
    _, s = law.predict(_obs(np.array([0.0, 0.0])), s, np.array([False, False]))
    a, s = law.predict(_obs(np.array([0.0, 0.0])), s, np.array([False, True]))  # env 1 restarts
    np.testing.assert_allclose(law.action_from_c_sh(np.array([20.0 + 180.0 * 0.5, 20.0])), a[:, 0], atol=2e-6)
    np.testing.assert_allclose(s[0], [0.0, 0.0, 0.005], atol=1e-7)
    with pytest.raises(ValueError, match="finite numbers"):
        cl.FeatureRamp([1.0, 2.0], CFG)


def test_other_features_enter_with_their_scales() -> None:
    law = cl.FeatureRamp(np.zeros(len(cl.FEATURES) + 1), CFG)
    f = law.features({"theta_dot": np.array([-0.02]), "theta": np.array([-2e-3]), "hub_accel": np.array([2 * 0.980665]),
                      "V": np.array([50.0])}, np.array([[0.01, 0.0, 0.03]]))
    np.testing.assert_allclose(f[0], [2.0, 1.0, 0.0, 3.0, 2.0, 2.0, 1.0], rtol=1e-6)


def test_cem_finds_a_quadratic_minimum_and_never_loses_its_best() -> None:
    target = np.array([1.0, -2.0, 0.5])
    x, hist = cl.cem(lambda p: ((p - target) ** 2).sum(axis=1), np.zeros(3), 1.0, population=20, elites=5,
                     generations=40, seed=1)
    np.testing.assert_allclose(x, target, atol=1e-2)
    assert all(b <= a for a, b in zip(hist, hist[1:]))
    with pytest.raises(ValueError, match="elites"):
        cl.cem(lambda p: p.sum(axis=1), np.zeros(2), 1.0, population=4, elites=4)


def test_the_csv_matches_the_study_and_its_rule() -> None:
    rows = cl.read_rows()
    seeds = sorted({r["seed"] for r in rows})
    assert len(seeds) >= 3 and {r["grid"] for r in rows} == {"tuning", "heldout"}
    for s in seeds:
        assert sorted(r["grid"] for r in rows if r["seed"] == s) == ["heldout", "tuning"]
    ramp = cl.ramp_efforts()
    table = cl.cem_table(rows, ramp)
    m = re.search(r"<!-- cem-law -->\n(.*?)\n<!-- /cem-law -->", STUDY.read_text(), re.S)
    assert m, "the study lacks the cem-law block"
    assert m.group(1).strip() == table.strip()
    # the study's verdict follows the rule on the CSV
    verdict = "passes" if len(cl.passing(rows, ramp["tuning"])) == len(seeds) else "no"
    assert (verdict == "passes") == ("every seed passes" in STUDY.read_text())
