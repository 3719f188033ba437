"""The sustained-contact LCO criterion, the excited-grid metrics, --env and --allow-env-mismatch."""

from __future__ import annotations

import numpy as np
import pytest

from shimmy_env.control.design import steering_free_critical_speed_table
from shimmy_env.evaluation import EvalGrid, evaluate, named_grid
from shimmy_env.evaluation.metrics import LCO_CONTACT_FRACTION, lco_free
from shimmy_env.physics import NLGParams


def test_lco_free_on_synthetic_envelopes():
    fp = np.array([1e-3, 1e-3, 1e-3, 1e-3, 1e-3])
    n = 100
    blocks = np.zeros((n, 5))
    blocks[:, 0] = 3e-3  # a limit cycle: contact in every block
    blocks[:, 1] = 3e-3 * np.exp(-np.arange(n) / 10.0)  # a decaying transient
    blocks[:, 2] = 6e-4 + 3e-4 * (np.arange(n) % 7 == 0)  # a forced response touching now and then
    blocks[:, 3] = np.where(np.arange(n) % 2 == 0, 2e-3, 5e-4)  # contact in half the blocks: a cycle
    failed = np.array([False, False, False, False, True])
    assert lco_free(blocks, fp, failed).tolist() == [False, True, True, False, False]
    assert 0.0 < LCO_CONTACT_FRACTION <= 1.0


def _run(specs, grid):
    r = evaluate(specs, grid, traces=False)
    return {n: r.episodes.select(n) for n in specs}, r


def test_without_excitation_agrees_with_the_steady_criterion():
    grid = EvalGrid(speeds_kmh=(40.0, 120.0, 200.0, 280.0), free_plays_rad=(5e-4, 5e-3), ic_scales=(1.0, -5.0),
                    passive_sweep=(0.0, 100.0, 200.0))
    assert not grid.excited
    tabs, _ = _run(["passive:0", "passive:100", "passive:200", "scheduled", "onoff"], grid)
    for name, t in tabs.items():
        np.testing.assert_array_equal(t["lco_free"], t["suppressed"], err_msg=name)
    assert tabs["passive:200"]["suppressed"].all() and not tabs["passive:0"]["suppressed"].any()


def test_realistic_passive_cmax_is_lco_free_and_passive_zero_is_not():
    v_cr0 = float(steering_free_critical_speed_table(NLGParams(), np.array([0.0, 1.0]), v_max_kmh=400.0)[0])
    speeds = (30.0, 150.0, 300.0)
    assert min(speeds) > v_cr0
    grid = named_grid("tuning", env="NLGShimmyRealistic-v0", speeds_kmh=speeds, free_plays_rad=(5e-4, 1e-2),
                      ic_scales=(1.0, -5.0), passive_sweep=(0.0, 200.0), env_kwargs={"c_min": 0.0})
    assert grid.excited and grid.seed == 100_000 and grid.env_kwargs["track_rms_m"] > 0
    tabs, r = _run(["passive:0", "passive:200"], grid)
    assert tabs["passive:200"]["suppressed"].all()  # suppressed = LCO-free on an excited grid
    assert not tabs["passive:0"]["suppressed"].any()
    s = r.summaries["passive:200"]
    assert s.suppression_rate == 1.0 and s.lco_free_rate == 1.0
    assert 0.0 < s.rms_hub_accel_g <= s.peak_hub_accel_g and s.rms_theta_rad > 0.0
    # the excitation is felt: the steady criterion (0.25 theta_fp) fails somewhere under forcing
    assert (tabs["passive:200"]["theta_amp_over_fp"] > 0.25).any()
    # the episode costs: every limit cycle of passive 0 is at the stops on more steps than full
    # damping's forced response, and pays more in both terms (an episode's cost is their sum)
    p0, p200 = tabs["passive:0"], tabs["passive:200"]
    assert np.all(p0["cost_contact"] > p200["cost_contact"])
    for k in ("cost_contact", "cost_hub_accel_excess"):
        assert r.summaries["passive:0"].cost_terms[k] > r.summaries["passive:200"].cost_terms[k]
    np.testing.assert_allclose(p200["cost"], p200["cost_contact"] + p200["cost_hub_accel_excess"], rtol=1e-12)
    assert s.cost == pytest.approx(float(np.mean(p200["cost"])), rel=1e-15)


def test_realistic_grids_keep_their_seeds_apart():
    t, h = named_grid("tuning", env="NLGShimmyRealistic-v0"), named_grid("heldout", env="NLGShimmyRealistic-v0")
    assert t.seed != h.seed and {t.seed, h.seed}.isdisjoint({0, 1})
    seeds_t = set(range(t.seed, t.seed + t.n_points))
    assert seeds_t.isdisjoint(range(h.seed, h.seed + h.n_points))
    assert set(t.speeds_kmh).isdisjoint(h.speeds_kmh) and set(t.free_plays_rad).isdisjoint(h.free_plays_rad)
    assert named_grid("heldout") == named_grid("heldout", env="NLGShimmy-v0")


def test_model_outside_its_training_env_needs_allow_env_mismatch():
    grid = EvalGrid(speeds_kmh=(150.0,), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=1.0,
                    passive_sweep=(0.0, 200.0), env_kwargs={"actuator_tau_s": 0.015, "track_rms_m": 3e-5})
    with pytest.raises(ValueError, match="allow-env-mismatch"):
        evaluate(["ppo_default"], grid, traces=False)
    r = evaluate(["ppo_default"], grid, traces=False, allow_env_mismatch=True)
    diff = r.env_mismatch["ppo_default"]
    assert any("actuator_tau_s" in d for d in diff) and any("track_rms_m" in d for d in diff)
    assert "env_mismatch" in r.summary_dict()
    from shimmy_env.evaluation import markdown_report

    assert "Environment mismatch" in markdown_report(r)


def test_cli_env_flag(tmp_path, capsys):
    import json

    from shimmy_env.cli.evaluate import main

    pytest.importorskip("stable_baselines3")
    rc = main(["--env", "NLGShimmyRealistic-v0", "--controllers",
               "passive:200,scheduled,onoff,clipped_kf,ppo_realistic", "--speeds", "150",
               "--free-play", "1e-3", "--initial-conditions", "1", "--t-end", "1", "--passive-sweep", "20,200",
               "--json", "--no-plots", "--no-progress", "--out", str(tmp_path)])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    for name in ("passive:200", "scheduled", "onoff", "clipped_kf", "ppo_realistic"):
        c = d["controllers"][name]
        for key in ("suppression_rate", "mean_effort", "rms_hub_accel_g", "peak_hub_accel_g"):
            assert c[key] is not None
    assert d["grid"]["env_kwargs"]["track_rms_m"] == repr(3e-5)
    assert "--env NLGShimmyRealistic-v0" in d["command"]
    assert "env_mismatch" not in d  # the shipped realistic policy runs in its own training env
    assert d["controllers"]["ppo_realistic"]["suppression_rate"] == 1.0


def test_issue_interface_with_the_repository_path(tmp_path, capsys):
    """The issue's interface names the shipped policy by a path to its ``model.zip``: the
    package's copy (``shimmy_env/policies/ppo_realistic/``, the one copy in the repository),
    by path and by name, runs the same files and gives the same numbers."""
    import json

    from shimmy_env.cli.evaluate import main
    from shimmy_env.resources import policy_dir

    pytest.importorskip("stable_baselines3")
    path = str(policy_dir() / "ppo_realistic" / "model.zip")
    common = ["--env", "NLGShimmyRealistic-v0", "--speeds", "150,285", "--free-play", "1e-3",
              "--initial-conditions", "1", "--t-end", "1", "--passive-sweep", "20,200", "--json", "--no-plots",
              "--no-progress"]
    assert main([*common, "--controllers", f"passive:200,{path}", "--out", str(tmp_path / "a")]) == 0
    by_path = json.loads(capsys.readouterr().out)["controllers"][path]
    assert main([*common, "--controllers", "passive:200,ppo_realistic", "--out", str(tmp_path / "b")]) == 0
    by_name = json.loads(capsys.readouterr().out)["controllers"]["ppo_realistic"]
    for key in ("suppression_rate", "mean_effort", "rms_hub_accel_g", "peak_hub_accel_g", "cost"):
        assert by_path[key] == by_name[key]
    assert by_name["cost"] > 0.0 and set(by_name["cost_terms"]) == {"cost_contact", "cost_hub_accel_excess"}
