"""Learning curves and TensorBoard domain metrics (issue #15): a run shorter than the
evaluation interval still gets a curve point (an end-of-run evaluation), the title names the
run itself, the band stays within attainable returns (<= 0), and each evaluation logs
suppression, effort and mean C_Sh."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from shimmy_env import ENV_ID  # noqa: E402
from shimmy_env.resources import config_path  # noqa: E402
from shimmy_env.train import train  # noqa: E402
from shimmy_env.train.artifacts import learning_curve_band, learning_curve_title, plot_learning_curve  # noqa: E402

DOMAIN_TAGS = ("eval/suppression_rate", "eval/effort", "eval/mean_c_sh")


def _short_run_config(eval_freq: int) -> dict:
    raw = yaml.safe_load(config_path("ppo").read_text())
    raw[ENV_ID].update(n_timesteps=256, n_envs=2, n_steps=64, batch_size=64, n_epochs=1)
    raw["shimmy_env"].update(checkpoint_freq=10_000, progress_bar=False, max_episode_steps=100, max_wall_time_s=0.0)
    raw["shimmy_env"]["eval"] = {"freq": eval_freq, "speeds_kmh": [10.0, 300.0], "free_plays_rad": [1.0e-3],
                                 "ic_scales": [1.0]}
    return raw


def _scalars(run: Path) -> dict[str, list[tuple[int, float]]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out: dict[str, list[tuple[int, float]]] = {}
    for events in (run / "tb").rglob("events.out.tfevents.*"):
        acc = EventAccumulator(str(events.parent))
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            out.setdefault(tag, []).extend((e.step, e.value) for e in acc.Scalars(tag))
    return out


@pytest.mark.parametrize("eval_freq", [1_000_000, 128])
def test_curve_point_and_domain_metrics_at_each_evaluation(eval_freq: int, tmp_path: Path) -> None:
    run = tmp_path / "run"
    result = train(_short_run_config(eval_freq), run_dir=run)
    ev = np.load(run / "eval" / "evaluations.npz")
    steps = list(ev["timesteps"])
    assert steps[-1] == result.num_timesteps  # the end-of-run point
    assert len(steps) == (1 if eval_freq > 256 else len(set(steps)))
    assert (run / "learning_curve.png").is_file()
    dom = np.load(run / "eval" / "domain.npz")
    assert list(dom["timesteps"]) == steps
    assert np.all((dom["suppression_rate"] >= 0) & (dom["suppression_rate"] <= 1))
    assert np.all((dom["effort"] >= 0) & (dom["effort"] <= 1))
    np.testing.assert_allclose(dom["mean_c_sh"], dom["effort"] * 200.0)
    scalars = _scalars(run)
    for tag in DOMAIN_TAGS:
        assert sorted(s for s, _ in scalars.get(tag, [])) == steps, tag
    # the passive-C_max start (init_action 1.0) damps hard: effort near 1
    assert dom["effort"][0] > 0.5


def test_band_is_clipped_to_attainable_returns() -> None:
    res = np.array([[-1.0, -1.0, -1.0, -100.0], [-0.1, -0.2, -50.0, -0.1]])
    mean, lo, hi = learning_curve_band(res)
    np.testing.assert_allclose(mean, res.mean(axis=1))
    assert np.all(hi <= 0) and np.all(hi <= res.max(axis=1)) and np.all(lo >= res.min(axis=1))
    assert np.all(lo <= mean) and np.all(mean <= hi)
    assert hi[0] == -1.0 and lo[0] == res[0].mean() - res[0].std()  # mean + std would be > 0: clipped


def test_title_names_the_run_not_another_candidate(tmp_path: Path) -> None:
    run = tmp_path / "my_run"
    (run / "eval").mkdir(parents=True)
    np.savez(run / "eval" / "evaluations.npz", timesteps=[100], results=[[-3.0, -1.0]], ep_lengths=[[10, 10]])
    assert learning_curve_title(run) == "Learning curve: my_run"
    (run / "meta.json").write_text(json.dumps({"config_name": "ppo"}))
    assert learning_curve_title(run) == "Learning curve: ppo (my_run)"
    assert plot_learning_curve(run) == run / "learning_curve.png"
