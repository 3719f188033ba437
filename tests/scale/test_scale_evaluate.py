"""Sharded evaluation on Ray equals the local run bit for bit (episodes.csv, summary numbers)
and resumes per shard."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("ray", reason="the [scale] extra (ray) is not installed: pip install -e '.[scale]'")

from shimmy_env.cli import main  # noqa: E402
from shimmy_env.evaluation import EvalGrid, evaluate, write_outputs  # noqa: E402
from shimmy_env.evaluation.store import read_episodes_csv, write_csv  # noqa: E402
from shimmy_env.scale import ray_runner, shard_bounds  # noqa: E402

GRID = EvalGrid(speeds_kmh=(60.0, 150.0, 250.0), free_plays_rad=(5e-4, 3e-3), ic_scales=(1.0, -5.0), t_end_s=0.4,
                steady_window_s=0.2, passive_sweep=(0.0, 100.0, 200.0))
CONTROLLERS = ["passive:50", "scheduled", "onoff"]


def _summary_numbers(path: Path) -> Any:
    d = json.loads(path.read_text())
    d.pop("elapsed_s", None)
    d.pop("command", None)
    return {k: v for k, v in d.items() if "elapsed" not in k and "time_s" not in k}


def test_shard_bounds_cover_the_grid() -> None:
    assert shard_bounds(10, 3) == [(0, 3), (3, 6), (6, 10)]
    assert shard_bounds(2, 5) == [(0, 1), (1, 2)]


def test_two_shards_equal_the_local_run(ray_local: Any, tmp_path: Path) -> None:
    loc, sh = tmp_path / "local", tmp_path / "ray"
    r0 = evaluate(CONTROLLERS, GRID, out_dir=loc, traces=False, max_envs=20)  # 2 chunks of controllers
    write_outputs(r0, loc, plots=False)
    r1 = evaluate(CONTROLLERS, GRID, out_dir=sh, traces=False, max_envs=20, runner=ray_runner(sh, n_shards=2))
    write_outputs(r1, sh, plots=False)
    assert (sh / "episodes.csv").read_bytes() == (loc / "episodes.csv").read_bytes()
    assert _summary_numbers(sh / "summary.json") == _summary_numbers(loc / "summary.json")
    assert not (sh / "shards").exists()  # merged into episodes.csv
    # a re-run reuses episodes.csv: nothing runs
    r2 = evaluate(CONTROLLERS, GRID, out_dir=sh, traces=False, max_envs=20, runner=ray_runner(sh, n_shards=2))
    assert set(r2.reused) == set(r1.specs)


def test_sb3_policy_in_three_uneven_shards_equals_the_local_run(ray_local: Any, tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3", reason="the [train] extra is not installed")
    grid = EvalGrid(speeds_kmh=(60.0, 150.0, 250.0, 290.0), free_plays_rad=(5e-4, 3e-3), ic_scales=(1.0, -5.0, 0.1),
                    t_end_s=0.3, steady_window_s=0.2, passive_sweep=(0.0, 200.0))
    ctl = ["ppo_default", "clipped"]
    evaluate(ctl, grid, out_dir=tmp_path / "a", traces=False)
    evaluate(ctl, grid, out_dir=tmp_path / "b", traces=False, runner=ray_runner(tmp_path / "b", n_shards=5))
    assert (tmp_path / "b" / "episodes.csv").read_bytes() == (tmp_path / "a" / "episodes.csv").read_bytes()


def test_resume_per_shard(ray_local: Any, tmp_path: Path) -> None:
    out = tmp_path / "ray"

    def interrupted(*args: Any) -> Any:
        gen = ray_runner(out, n_shards=2)(*args)
        yield next(gen)[:0]  # the first chunk's shards are on disk; then the run "dies"
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        evaluate(CONTROLLERS, GRID, out_dir=out, traces=False, max_envs=20, runner=interrupted)
    files = sorted((out / "shards").glob("*.csv"))
    assert len(files) >= 2  # the first chunk's two shards (later ones may have finished too)
    # mark a row of a finished shard: a resumed run must take the shard from disk
    tab = read_episodes_csv(files[0])
    tab.columns["energy_J"][0] = 12345.5
    files[0].unlink()
    write_csv(files[0], tab)
    res = evaluate(CONTROLLERS, GRID, out_dir=out, traces=False, max_envs=20, runner=ray_runner(out, n_shards=2))
    assert 12345.5 in set(res.episodes["energy_J"].tolist())


def test_cli_ray_executor(ray_local: Any, tmp_path: Path) -> None:
    common = ["evaluate", "--controllers", "passive:50,clipped", "--speeds", "60,250", "--free-play", "5e-4",
              "--t-end", "1.2", "--passive-sweep", "0,200", "--no-plots", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "a")]) == 0
    assert main([*common, "--out", str(tmp_path / "b"), "--executor", "ray", "--shards", "2"]) == 0
    assert (tmp_path / "b" / "episodes.csv").read_bytes() == (tmp_path / "a" / "episodes.csv").read_bytes()


def test_address_without_ray_executor_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--speeds", "60", "--address", "1.2.3.4:6379", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--address" in err and "1.2.3.4:6379" in err and len(err.strip().splitlines()) == 1


def test_sharded_sweep_equals_the_local_sweep(ray_local: Any, tmp_path: Path) -> None:
    common = ["sweep", "--speeds", "60,120,180,240,300", "--free-play", "5e-4,2e-3", "--c-sh", "0,50",
              "--t-end", "0.5", "--no-plots", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "a")]) == 0
    assert main([*common, "--out", str(tmp_path / "b"), "--executor", "ray", "--shards", "3"]) == 0
    assert (tmp_path / "b" / "sweep.csv").read_bytes() == (tmp_path / "a" / "sweep.csv").read_bytes()
    assert not (tmp_path / "b" / "shards").exists()


def test_sweep_shard_resume(ray_local: Any, tmp_path: Path) -> None:
    import numpy as np

    from shimmy_env.physics import KMH, NLGParams
    from shimmy_env.scale.sweep import _arrays, _key, sharded_sweep

    p = NLGParams()
    V = np.array([60.0, 150.0, 250.0]) * KMH
    ref = sharded_sweep(p, V, [5e-4], [50.0], n_shards=1, t_end=0.3)
    # a shard finished by an interrupted run (marked) is taken from disk
    one = sharded_sweep(p, V[:1], [5e-4], [50.0], n_shards=1, t_end=0.3)
    arrays = _arrays(one)
    arrays["theta_amplitude_rad"] = np.full_like(arrays["theta_amplitude_rad"], 7.0)
    (tmp_path / "shards").mkdir()
    np.savez(tmp_path / "shards" / f"sweep-{_key(p, V[:1], [5e-4], [50.0], {'t_end': 0.3})}.npz",
             speeds_mps=one.speeds_mps, t_end=one.t_end, **arrays)
    full = sharded_sweep(p, V, [5e-4], [50.0], n_shards=3, out_dir=tmp_path, t_end=0.3)
    assert full.theta_amplitude_rad[0, 0, 0] == 7.0
    assert np.array_equal(full.theta_amplitude_rad[1:], ref.theta_amplitude_rad[1:])
    assert np.array_equal(full.classification, ref.classification)
    assert not (tmp_path / "shards").exists()


def test_an_unreachable_address_is_named_at_once() -> None:
    from shimmy_env.scale.cluster import ScaleError, check_reachable

    with pytest.raises(ScaleError, match="127.0.0.1:1"):
        check_reachable("127.0.0.1:1", timeout_s=2.0)
