"""Tests of the controller evaluation (shimmy_env.evaluation) and its figures."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from shimmy_env.cli.evaluate import main
from shimmy_env.control import ModelCard, NormalizationStats, PassiveController, make_controller
from shimmy_env.envs.core import NLGShimmyCore
from shimmy_env.evaluation import (
    EPISODE_COLUMNS,
    EvalGrid,
    evaluate,
    least_passive,
    read_episodes_csv,
    split_controller_specs,
    write_outputs,
)
from shimmy_env.physics import KMH, NLGParams, paper_initial_state, simulate

FLOAT_COLS = [k for k, t in EPISODE_COLUMNS.items() if t is float]


def _assert_tables_equal(a, b) -> None:
    assert len(a) == len(b)
    for k, t in EPISODE_COLUMNS.items():
        if t is float:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        else:
            assert list(a[k]) == list(b[k]), k


# ---------------------------------------------------------------------------- what it must show
def test_paper_fig9_passive_150_suppresses_and_50_does_not() -> None:
    """Paper Fig. 9: at 150 km/h and theta_fp = 5e-4, C_Sh 50 -> 150 takes the LCO away."""
    grid = EvalGrid(speeds_kmh=(150,), free_plays_rad=(5e-4,), ic_scales=(1.0,), passive_sweep=(50.0, 150.0))
    r = evaluate(["passive:50", "passive:150"], grid, traces=False)
    e50, e150 = r.episodes.select("passive:50"), r.episodes.select("passive:150")
    assert not e50["suppressed"][0] and e150["suppressed"][0]
    assert e50["category"][0] == "small_lco" and e50["physics_class"][0] == "lco"
    assert 1.0 < e50["theta_amp_over_fp"][0] < 1.25  # the small LCO, theta ~ 1.1 theta_fp
    assert e50["hub_accel_peak_g"][0] == pytest.approx(0.125, rel=0.05)  # 0.12 g in the paper
    assert e150["hub_accel_peak_g"][0] < 1e-3  # 0.001 g in the paper (reached near t ~ 3 s)
    assert r.summaries["passive:50"].suppression_rate == 0.0
    assert r.summaries["passive:150"].suppression_rate == 1.0


def test_scheduled_suppresses_wherever_passive_cmax_does_with_less_effort() -> None:
    grid = EvalGrid(speeds_kmh=(20, 60, 140, 220, 300), free_plays_rad=(5e-4, 3e-3),
                    passive_sweep=(0.0, 100.0, 200.0))
    r = evaluate(["passive:200", "scheduled"], grid, traces=False)
    pmax, sch = r.episodes.select("passive:200"), r.episodes.select("scheduled")
    assert pmax["suppressed"].any()
    # every episode (speed x free play x IC) that passive C_max suppresses, scheduled suppresses too
    assert np.all(sch["suppressed"][pmax["suppressed"]])
    for v in grid.speeds_kmh:
        m = pmax["speed_kmh"] == v
        if pmax["suppressed"][m].all():
            assert sch["suppressed"][m].all(), v
    s = r.summaries["scheduled"]
    assert s.missed_vs_passive_max == 0
    assert s.mean_effort < r.summaries["passive:200"].mean_effort - 0.2
    assert s.effort_vs_least_passive is not None and s.effort_vs_least_passive < 0.8


def test_metrics_agree_with_the_physics_core_on_passive_runs() -> None:
    grid = EvalGrid(speeds_kmh=(150.0, 175.0), free_plays_rad=(5e-4, 3e-3), ic_scales=(1.0, -5.0),
                    passive_sweep=(50.0, 150.0))
    r = evaluate(["passive:50", "passive:150"], grid, traces=False)
    p = NLGParams()
    h = NLGShimmyCore(1).substep_s
    classes = set()
    for name, c in (("passive:50", 50.0), ("passive:150", 150.0)):
        tab = r.episodes.select(name)
        for i in range(len(tab)):
            fp, s, v = tab["free_play_rad"][i], tab["ic_scale"][i], tab["speed_kmh"][i]
            sim = simulate(p.replace(theta_fp=fp), v * KMH, 5.0, C_Sh=c, initial_state=s * paper_initial_state(p),
                           dt=h)
            m = sim.steady_state()
            assert tab["theta_amp_rad"][i] == pytest.approx(m.theta_amplitude_rad, rel=1e-9)
            assert tab["hub_accel_peak_g"][i] == pytest.approx(m.hub_accel_peak_g, rel=1e-9)
            assert tab["physics_class"][i] == m.classification
            assert tab["energy_J"][i] == pytest.approx(c * sim.batch.window_stats[0, :, 4].sum(), rel=1e-9)
            assert tab["mean_c_sh"][i] == pytest.approx(c, rel=1e-12)
            assert tab["effort"][i] == pytest.approx(c / 200.0, rel=1e-12)
            classes.add(tab["category"][i])
    # the grid meets decay, the small LCO and (10x IC at 175 km/h, C_Sh = 50) the large one
    assert {"suppressed", "small_lco", "large_lco"} <= classes


def test_results_are_reproducible_for_a_fixed_seed() -> None:
    kw = {"disturbance_rate_hz": 20.0}  # runway disturbances: the seed matters
    g = EvalGrid(speeds_kmh=(80, 160), free_plays_rad=(1e-3,), n_initial_conditions=3, t_end_s=2.0, seed=7,
                 passive_sweep=(100.0, 200.0), env_kwargs=kw)
    a = evaluate(["onoff", "clipped"], g, traces=False)
    b = evaluate(["onoff", "clipped"], g, traces=False)
    _assert_tables_equal(a.episodes, b.episodes)
    assert a.summary_dict()["controllers"] == b.summary_dict()["controllers"]
    # the IC choice and the disturbances follow the seed
    assert g.selected_ic_scales == EvalGrid(n_initial_conditions=3, seed=7).selected_ic_scales
    assert len(set(g.selected_ic_scales)) == 3
    g2 = EvalGrid(speeds_kmh=(80, 160), free_plays_rad=(1e-3,), ic_scales=g.selected_ic_scales, t_end_s=2.0,
                  seed=8, passive_sweep=(100.0, 200.0), env_kwargs=kw)
    c = evaluate(["onoff"], g2, traces=False)
    assert not np.array_equal(c.episodes.select("onoff")["energy_J"], a.episodes.select("onoff")["energy_J"])


# ---------------------------------------------------------------------------- mechanics
def test_least_passive_is_the_smallest_covering_damper() -> None:
    c = np.array([0.0, 50.0, 100.0, 200.0])
    sup = np.array([[0, 0, 0, 0], [1, 0, 0, 0], [1, 1, 0, 1], [1, 1, 1, 1]], dtype=bool)
    assert least_passive(c, sup, np.array([1, 0, 0, 0], bool)) == 50.0
    assert least_passive(c, sup, np.array([0, 1, 0, 1], bool)) == 100.0
    assert least_passive(c, sup, np.array([0, 0, 1, 0], bool)) == 200.0
    assert least_passive(c, sup, np.zeros(4, bool)) == 0.0
    assert least_passive(c[:3], sup[:3], np.array([0, 0, 1, 0], bool)) is None


def test_summary_effort_relative_to_least_passive() -> None:
    grid = EvalGrid(speeds_kmh=(60, 140), free_plays_rad=(5e-4,), ic_scales=(1.0, -1.0), t_end_s=5.0,
                    passive_sweep=tuple(range(0, 201, 10)))
    r = evaluate(["passive:100", "scheduled"], grid, traces=False)
    s = r.summaries["scheduled"]
    sw = r.sweep
    assert s.least_passive_c_sh == sw.least_covering(r.episodes.select("scheduled")["suppressed"])
    assert s.effort_vs_least_passive == pytest.approx(s.mean_effort / (s.least_passive_c_sh / 200.0))
    # a passive damper is its own least passive damper, within the sweep resolution
    p = r.summaries["passive:100"]
    assert p.least_passive_c_sh <= 100.0 and p.effort_vs_least_passive >= 1.0
    # pointwise: least C per episode of the sweep
    least = sw.least_c_sh
    sup = sw.suppressed
    for j in range(sup.shape[1]):
        if np.isfinite(least[j]):
            k = int(np.flatnonzero(sw.c_sh == least[j])[0])
            assert sup[k, j] and not sup[:k, j].any()
    d = r.summary_dict()
    assert set(d["controllers"]) == {"passive:100", "scheduled"}
    for key in ("suppression_rate", "mean_effort", "peak_hub_accel_g", "least_passive_c_sh",
                "effort_vs_least_passive", "effort_vs_pointwise_least_passive"):
        assert key in d["controllers"]["scheduled"]
    json.dumps(d, allow_nan=False)


def test_failed_episodes_are_cut_at_the_failure() -> None:
    # above the linear critical speed an undamped gear really diverges
    # (docs/physics.md, section "Bounded below the linear critical speed")
    grid = EvalGrid(speeds_kmh=(300,), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=2.0, passive_sweep=(0.0,))
    r = evaluate(["passive:0"], grid, traces=True)
    e = r.episodes.select("passive:0")
    assert e["terminated"][0] and e["category"][0] == "diverged" and not e["suppressed"][0]
    assert 0.0 < e["failure_time_s"][0] < 2.0
    assert e["steps"][0] == round(e["failure_time_s"][0] / r.control_period_s)
    assert e["physics_class"][0] == "diverge"
    assert r.summaries["passive:0"].failure_rate == 1.0
    assert np.isnan(r.summaries["passive:0"].peak_hub_accel_g)


def test_non_batch_policies_run_episode_by_episode_with_the_same_results() -> None:
    class OneAtATime:
        supports_batch = False

        def __init__(self) -> None:
            self.inner = make_controller("clipped")
            self.spec = "one-at-a-time clipped"

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            assert np.asarray(obs).shape[0] == 1
            return self.inner.predict(obs, state, episode_start, deterministic)

    grid = EvalGrid(speeds_kmh=(120,), free_plays_rad=(2e-3,), ic_scales=(1.0, -0.1), t_end_s=1.5,
                    passive_sweep=(100.0,))
    r = evaluate({"batch": make_controller("clipped"), "single": OneAtATime()}, grid, traces=False)
    a, b = r.episodes.select("batch"), r.episodes.select("single")
    for k in ("suppressed", "category", "terminated", "steps"):
        assert list(a[k]) == list(b[k])
    for k in FLOAT_COLS:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-7, atol=1e-12, err_msg=k)


def test_resume_skips_controllers_already_computed(tmp_path) -> None:
    grid = EvalGrid(speeds_kmh=(100,), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=1.0,
                    passive_sweep=(0.0, 200.0))
    first = evaluate(["passive:50"], grid, out_dir=tmp_path, traces=False)
    assert first.reused == ()
    rows = read_episodes_csv(tmp_path / "episodes.csv")
    assert set(rows.controllers) == {"passive:50", "passive:0", "passive:200"}
    # an interrupted append leaves a partial line: it is ignored
    with open(tmp_path / "episodes.csv", "a") as f:
        f.write("partial,line")
    second = evaluate(["passive:50", "onoff"], grid, out_dir=tmp_path, traces=False)
    assert set(second.reused) == {"passive:50", "passive:0", "passive:200"}
    _assert_tables_equal(second.episodes.select("passive:50"), first.episodes.select("passive:50"))
    # a different grid does not reuse anything
    other = EvalGrid(speeds_kmh=(100,), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=1.5,
                     passive_sweep=(0.0, 200.0))
    third = evaluate(["passive:50"], other, out_dir=tmp_path, traces=False)
    assert third.reused == ()
    # a controller with the same name but other parameters is re-run
    fourth = evaluate({"onoff": make_controller("onoff:threshold=1e-2")}, grid, out_dir=tmp_path, traces=False)
    assert "onoff" not in fourth.reused
    with open(tmp_path / "episodes.csv", newline="") as f:
        header = next(csv.reader(f))
    assert header == list(EPISODE_COLUMNS)


def test_episode_costs_are_the_sums_of_the_env_step_costs() -> None:
    """The cost columns of an episode are the sums over its steps of the env's info["cost"] and
    its terms, as a single env run by hand with the episode's seed and options gives them."""
    import gymnasium as gym

    grid = EvalGrid(speeds_kmh=(150.0, 250.0), free_plays_rad=(5e-4,), ic_scales=(1.0,), t_end_s=1.0,
                    passive_sweep=(0.0, 200.0))
    r = evaluate(["passive:30", "onoff"], grid, traces=False)
    V, F, S = grid.points()
    for name in ("passive:30", "onoff"):
        tab = r.episodes.select(name)
        ctrl = make_controller(name)
        for i in range(len(tab)):
            env = gym.make("NLGShimmy-v0")
            obs, _ = env.reset(seed=grid.seed + i, options={"speed_kmh": V[i], "free_play_rad": F[i],
                                                              "ic_scale": S[i]})
            sums = dict.fromkeys(("cost", "cost_contact", "cost_hub_accel_excess"), 0.0)
            for k in range(500):
                a, _ = ctrl.predict(obs[None], episode_start=np.array([k == 0]))
                obs, _, term, _, info = env.step(np.asarray(a, np.float32).reshape(1))
                for key in sums:
                    sums[key] += info[key]
                assert not term
            for key, v in sums.items():
                assert tab[key][i] == pytest.approx(v, rel=1e-12, abs=1e-12), (name, i, key)
        s = r.summaries[name]
        assert s.cost == pytest.approx(float(np.mean(tab["cost"])))
        assert s.cost_terms == pytest.approx({k: float(np.mean(tab[k])) for k in ("cost_contact",
                                                                                   "cost_hub_accel_excess")})
    # passive 30 at 250 km/h runs into a limit cycle at the stops, onoff damps it
    assert r.episodes.select("passive:30")["cost_contact"][1] > 200.0
    assert r.episodes.select("onoff")["cost_contact"][1] < r.episodes.select("passive:30")["cost_contact"][1]


def test_a_csv_without_the_cost_columns_is_set_aside(tmp_path) -> None:
    """episodes.csv of the columns before the costs (with a matching code file) is not reused:
    it is kept as episodes.csv.bak and the controllers are run again."""
    grid = EvalGrid(speeds_kmh=(100,), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=1.0,
                    passive_sweep=(0.0, 200.0))
    first = evaluate(["passive:50"], grid, out_dir=tmp_path, traces=False)
    path = tmp_path / "episodes.csv"
    rows = list(csv.reader(open(path, newline="")))
    n_old = rows[0].index("cost")
    assert rows[0][n_old:] == ["cost", "cost_contact", "cost_hub_accel_excess"]
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows([r[:n_old] for r in rows])
    with pytest.raises(ValueError, match="has columns"):
        read_episodes_csv(path)
    again = evaluate(["passive:50"], grid, out_dir=tmp_path, traces=False)
    assert again.reused == () and (tmp_path / "episodes.csv.bak").exists()
    _assert_tables_equal(again.episodes.select("passive:50"), first.episodes.select("passive:50"))
    assert next(csv.reader(open(path, newline=""))) == list(EPISODE_COLUMNS)


def test_grid_validation() -> None:
    with pytest.raises(ValueError, match="free_plays_rad"):
        EvalGrid(free_plays_rad=(0.0,))
    with pytest.raises(ValueError, match="n_initial_conditions"):
        EvalGrid(n_initial_conditions=7)
    with pytest.raises(ValueError, match="max_episode_steps"):
        EvalGrid(env_kwargs={"max_episode_steps": 3})
    g = EvalGrid()
    assert g.shape == (30, 5, 6) and g.n_points == 900
    assert g.sweep_values(0.0, 200.0) == tuple(float(c) for c in range(0, 201, 10))
    with pytest.raises(ValueError, match="observations of shape|damper range"):
        evaluate({"x": PassiveController(50.0)}, EvalGrid(speeds_kmh=(10,), free_plays_rad=(1e-3,),
                                                          env_kwargs={"c_max": 100.0}))


# ---------------------------------------------------------------------------- CLI, report, figures
def test_split_controller_specs_keeps_parameters_together() -> None:
    assert split_controller_specs(["passive:50,passive:150,scheduled:margin=0.2,onoff:threshold=1e-3,low=0,high=200",
                                   "clipped", "runs/a/model.zip"]) == [
        "passive:50", "passive:150", "scheduled:margin=0.2", "onoff:threshold=1e-3,low=0,high=200", "clipped",
        "runs/a/model.zip"]


def test_cli_json_report_and_figures(tmp_path, capsys) -> None:
    out = tmp_path / "ev"
    rc = main(["evaluate", "--controllers", "passive:50,scheduled,onoff:threshold=2e-3,low=0,high=200,clipped",
               "--speeds", "60,140", "--free-play", "5e-4,3e-3", "--initial-conditions", "2", "--t-end", "2",
               "--passive-sweep", "0:200:50", "--out", str(out), "--json", "--no-progress"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert list(d["controllers"]) == ["passive:50", "scheduled", "onoff:threshold=2e-3,low=0,high=200", "clipped"]
    for s in d["controllers"].values():
        for key in ("suppression_rate", "mean_effort", "peak_hub_accel_g", "effort_vs_least_passive",
                    "least_passive_c_sh", "failure_rate", "cost", "cost_terms"):
            assert key in s
    assert d["controllers"]["passive:50"]["cost"] > d["controllers"]["clipped"]["cost"] >= 0.0
    assert d["grid"]["speeds_kmh"] == [60.0, 140.0] and len(d["grid"]["ic_scales"]) == 2
    for f in ("episodes.csv", "summary.json", "report.md", "pareto.png", "stability_maps.png", "accel_vs_speed.png",
              "time_histories.png"):
        assert (out / f).stat().st_size > 0, f
    report = (out / "report.md").read_text()
    assert "shimmy-env evaluate --controllers" in report and "| `clipped` |" in report
    # the recorded command regenerates the same summary (and resumes from the CSV)
    cmd = d["command"].split()
    assert cmd[:2] == ["shimmy-env", "evaluate"]
    assert main(cmd[1:] + ["--json", "--no-progress"]) == 0
    d2 = json.loads(capsys.readouterr().out)
    assert d2["controllers"] == d["controllers"]
    with pytest.raises(ValueError, match="valid controller specs"):
        main(["evaluate", "--controllers", "bogus", "--out", str(out), "--no-progress"])


def test_write_outputs_without_traces(tmp_path) -> None:
    grid = EvalGrid(speeds_kmh=(100,), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=1.0, passive_sweep=(0.0,))
    r = evaluate(["passive:0"], grid, traces=False)
    paths = write_outputs(r, tmp_path)
    assert "time_histories" not in paths and paths["pareto"].exists()


def test_sb3_model_by_path_runs_batched_and_checks_its_training_env(tmp_path) -> None:
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("NLGShimmy-v0")]), norm_reward=False)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    venv.reset()
    for _ in range(20):
        venv.step(np.array([venv.action_space.sample()]))
    model.save(tmp_path / "model.zip")
    stats = NormalizationStats.from_vecnormalize(venv)
    stats.save(tmp_path / "vecnormalize.npz")
    card = ModelCard(algo="ppo", policy="MlpPolicy", env_id="NLGShimmy-v0", env_kwargs={"reward": {"effort": 0.3}},
                     normalization=stats.spec())
    card.write(tmp_path / "model_card.json")

    class Reference:  # the model applied by hand: normalised observation, deterministic action
        spec = "reference"

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return model.predict(venv.normalize_obs(obs), deterministic=True)

    grid = EvalGrid(speeds_kmh=(100, 200), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=0.5, steady_window_s=0.25,
                    passive_sweep=(200.0,))
    path = str(tmp_path / "model.zip")
    r = evaluate({path: make_controller(path), "ref": Reference()}, grid, traces=False)
    a, b = r.episodes.select(path), r.episodes.select("ref")
    for k in FLOAT_COLS:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-6, err_msg=k)
    # resume keys on the model files' content: a retrained model at the same path is re-run
    ev = tmp_path / "ev"
    evaluate([path], grid, out_dir=ev, traces=False)
    assert path in evaluate([path], grid, out_dir=ev, traces=False).reused
    with torch.no_grad():
        next(model.policy.parameters()).add_(0.1)
    model.save(tmp_path / "model.zip")
    assert path not in evaluate([path], grid, out_dir=ev, traces=False).reused
    # a model trained at another control period is not silently evaluated at this one
    replace(card, env_kwargs={"control_period_s": 4e-3}).write(tmp_path / "model_card.json")
    with pytest.raises(ValueError, match="control_period_s"):
        evaluate([path], grid, traces=False)
    ok = EvalGrid(speeds_kmh=(100,), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=0.5, steady_window_s=0.25,
                  passive_sweep=(200.0,), env_kwargs={"control_period_s": 4e-3})
    assert evaluate([path], ok, traces=False).control_period_s == pytest.approx(4e-3)
    venv.close()


def test_suppressed_but_growing_flags_slow_growth_above_the_stability_edge() -> None:
    # 140 km/h is above the steering-free critical speed of C_Sh = 100 (134.6 km/h): a 0.1 x IC
    # grows at only 0.25 1/s and is still inside 0.25 theta_fp after 5 s
    # (docs/physics.md, section "Slow transients near the zone edges")
    grid = EvalGrid(speeds_kmh=(140,), free_plays_rad=(1e-2,), ic_scales=(0.1,), passive_sweep=(100.0, 200.0))
    r = evaluate(["passive:100", "passive:200"], grid, traces=False)
    e = r.episodes.select("passive:100")
    assert e["suppressed"][0] and e["growth_rate_per_s"][0] == pytest.approx(0.25, abs=0.02)
    assert r.summaries["passive:100"].suppressed_but_growing == 1
    assert r.summaries["passive:200"].suppressed_but_growing == 0


def test_heldout_grid_shares_no_speed_free_play_ic_or_seed_with_the_tuning_grid() -> None:
    from shimmy_env.evaluation import named_grid

    tune, held = named_grid("tuning"), named_grid("heldout")
    assert named_grid("default") == tune
    assert not set(tune.speeds_kmh) & set(held.speeds_kmh)
    assert not set(tune.free_plays_rad) & set(held.free_plays_rad)
    assert not set(tune.ic_scales) & set(held.ic_scales)
    assert tune.seed != held.seed
    assert named_grid("heldout", t_end_s=2.0).t_end_s == 2.0
    with pytest.raises(ValueError, match="heldout"):
        named_grid("nope")


def test_cli_grid_option_picks_the_heldout_grid(tmp_path, capsys) -> None:
    rc = main(["--controllers", "passive:200", "--grid", "heldout", "--speeds", "15", "--free-play", "7e-4",
               "--t-end", "1", "--out", str(tmp_path), "--no-plots", "--no-progress", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    grid = json.loads((tmp_path / "grid.json").read_text())
    assert grid["ic_scales"] == [0.3, -0.3, 2.0, -2.0, 8.0, -8.0] and grid["seed"] == 1
    assert "passive:200" in out["controllers"]
