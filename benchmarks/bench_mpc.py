"""Time per episode of the privileged planner ``mpc_oracle`` against the speed-scheduled ramp law
on the same episodes in the same run.

Usage (on a quiet machine: time one thing at a time)::

    OMP_NUM_THREADS=1 python benchmarks/bench_mpc.py \\
        [--mpc SPEC] [--rounds 1] [--speeds 135,295] [--free-play 1.5e-3,7e-3]

The episodes are points of the realistic held-out grid (seed 200001, its first IC; 5-s episodes,
default 2 speeds x 2 free plays = 4 episodes, run as one batch as the evaluation runs them).
Each controller is first evaluated untimed on 1-s episodes (kernels loaded, caches warm), then
``--rounds`` times alternately; the minimum over rounds is kept.  Prints seconds per episode of each and the
ratio mpc_oracle / ramp law (the number to compare across machines).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

RAMP = "ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200"
#: The study's reference setting (studies/mpc_oracle/README.md).
MPC = "mpc_oracle:horizon=100,samples=128,iterations=2,limit_g=0.15"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mpc", default=MPC, help=f"planner spec (default {MPC})")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--speeds", default="135,295", help="speeds [km/h]")
    ap.add_argument("--free-play", default="1.5e-3,7e-3", help="free plays [rad]")
    args = ap.parse_args(argv)

    from shimmy_env.evaluation import evaluate, named_grid

    grid = dataclasses.replace(named_grid("heldout", env="NLGShimmyRealistic-v0"),
                               speeds_kmh=tuple(float(v) for v in args.speeds.split(",")),
                               free_plays_rad=tuple(float(v) for v in args.free_play.split(",")),
                               n_initial_conditions=1, passive_sweep=(200.0,))
    n = len(grid.speeds_kmh) * len(grid.free_plays_rad)
    best = {RAMP: float("inf"), args.mpc: float("inf")}
    warm = dataclasses.replace(grid, t_end_s=1.0, steady_window_s=0.5)
    for spec in best:
        evaluate([spec], warm, traces=False)  # untimed: kernels and caches warm
    for _ in range(args.rounds):
        for spec in best:
            t = time.perf_counter()
            evaluate([spec], grid, traces=False)
            best[spec] = min(best[spec], time.perf_counter() - t)
    ramp, mpc = best[RAMP] / n, best[args.mpc] / n
    print(f"{n} episodes of {grid.t_end_s:g} s (the passive reference included in each run)")
    print(f"ramp law      {ramp:8.3f} s per episode")
    print(f"mpc_oracle    {mpc:8.3f} s per episode  ({args.mpc})")
    print(f"ratio mpc_oracle / ramp law: {mpc / ramp:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
