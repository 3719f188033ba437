"""Scale-out speed-up on one machine: a local Ray with 2 CPUs against 1 (needs the [scale] and
[train] extras).

Two workloads, each timed in a fresh local Ray of 1 and then of 2 CPUs, after a warm-up of
the same kind in that session (worker start-up, imports and numba cache loads are not
timed):

* study: ``run_study`` of ``--seeds`` seeds (default 4) of short PPO runs
  (``--study-timesteps``, default 100 000 env-steps each), evaluated on the held-out grid
  (``--study-t-end``, default 5 s); one Ray task per trial;
* evaluation: the default-grid evaluation (default controllers, 900 episodes x 5 s) sharded
  into as many shards as CPUs (``--eval-speeds`` / ``--eval-t-end`` shrink it).

Prints the wall times and the ratios (1-CPU time / 2-CPU time) as ``SPEEDUP_STUDY`` and
``SPEEDUP_EVAL``, and writes them to ``--out``/bench_scale.json.
Run it on an otherwise idle machine::

    OMP_NUM_THREADS=1 python benchmarks/bench_scale.py --out runs/bench_scale

A quick check that it works (tiny sizes, meaningless ratios)::

    python benchmarks/bench_scale.py --seeds 2 --study-timesteps 512 --study-t-end 0.2 \\
        --eval-speeds 60,150 --eval-t-end 0.2 --out /tmp/bench_scale
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

#: Small PPO rollouts so that short runs are whole rollouts (n_envs x n_steps = 2048).
STUDY_SET = "n_envs=8;n_steps=256;batch_size=512"


def _study(out: Path, seeds: int, timesteps: int, t_end: float) -> float:
    """Wall time [s] of a fresh study (one Ray task per trial)."""
    from shimmy_env.scale.study import run_study

    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    rows = run_study("ppo", list(range(seeds)), out, overrides=[STUDY_SET], n_timesteps=timesteps,
                     grid={"name": "heldout", "t_end_s": t_end, "steady_window_s": min(1.0, t_end / 2)},
                     executor="ray")
    wall = time.perf_counter() - t0
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        raise RuntimeError(f"study trial failed: {bad[0].get('error')}")
    return wall


def _evaluate(out: Path, cpus: int, speeds: list[float] | None, t_end: float) -> float:
    """Wall time [s] of a fresh sharded evaluation (``cpus`` shards per chunk)."""
    from shimmy_env.evaluation import EvalGrid, evaluate
    from shimmy_env.scale import ray_runner

    kw: dict[str, Any] = {"t_end_s": t_end, "steady_window_s": min(1.0, t_end / 2)}
    if speeds:
        kw["speeds_kmh"] = tuple(speeds)
    grid = EvalGrid(**kw)
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    evaluate(list(_default_controllers()), grid, out_dir=out, traces=False,
             runner=ray_runner(out, n_shards=cpus, resume=False))
    return time.perf_counter() - t0


def _default_controllers() -> tuple[str, ...]:
    from shimmy_env.evaluation import DEFAULT_CONTROLLERS

    return DEFAULT_CONTROLLERS


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=4, help="seeds of the study (default 4)")
    ap.add_argument("--study-timesteps", type=int, default=100_000, help="env-steps per trial (default 100000)")
    ap.add_argument("--study-t-end", type=float, default=5.0, help="held-out episode length [s] (default 5)")
    ap.add_argument("--eval-speeds", default=None, help="comma list of grid speeds [km/h] (default the grid's 30)")
    ap.add_argument("--eval-t-end", type=float, default=5.0, help="evaluation episode length [s] (default 5)")
    ap.add_argument("--out", default="runs/bench_scale", help="scratch and result folder")
    ap.add_argument("--skip-study", action="store_true")
    ap.add_argument("--skip-eval", action="store_true")
    args = ap.parse_args(argv)
    import ray

    out = Path(args.out)
    speeds = [float(v) for v in args.eval_speeds.split(",")] if args.eval_speeds else None
    walls: dict[str, dict[int, float]] = {"study": {}, "eval": {}}
    for cpus in (1, 2):
        ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
        try:
            if not args.skip_eval:
                _evaluate(out / "warmup_eval", cpus, [60.0], 0.1)
                walls["eval"][cpus] = _evaluate(out / f"eval_{cpus}cpu", cpus, speeds, args.eval_t_end)
                print(f"evaluation, {cpus} CPU: {walls['eval'][cpus]:.1f} s", flush=True)
            if not args.skip_study:
                _study(out / "warmup_study", cpus, 256, 0.1)
                walls["study"][cpus] = _study(out / f"study_{cpus}cpu", args.seeds, args.study_timesteps,
                                              args.study_t_end)
                print(f"study ({args.seeds} seeds x {args.study_timesteps} steps), {cpus} CPU: "
                      f"{walls['study'][cpus]:.1f} s", flush=True)
        finally:
            ray.shutdown()
    result: dict[str, Any] = {"walls_s": walls, "args": vars(args), "ray": ray.__version__,
                              "cpu_count": os.cpu_count()}
    for name, key in (("study", "SPEEDUP_STUDY"), ("eval", "SPEEDUP_EVAL")):
        w = walls[name]
        if 1 in w and 2 in w:
            result[key] = w[1] / w[2]
            print(f"{key} = {w[1] / w[2]:.2f}x  (1 CPU {w[1]:.1f} s / 2 CPUs {w[2]:.1f} s)")
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_scale.json").write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
