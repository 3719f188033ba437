"""Speed of NLGShimmy-v0 relative to CartPole-v1, measured in the same run.

Targets (GitHub issue 3):

* single env through ``gym.make``: steps/s >= 1.2 x CartPole-v1's (also through gym.make),
* native vector env, 1024 envs (``vector_entry_point``): env-steps/s >= 1.0 x CartPole's
  native vector env with 1024 envs.

Both envs are timed in alternating rounds (so machine load hits both alike); the ratio
reported is the median over rounds of the per-round ratios (the best round is shown too).
The vector env's step runs the physics as one threaded kernel (the block driver, B >= 128;
the pre- and post-step kernels are serial): on a machine whose other cores are busy,
its parallel region can wait a scheduler time slice per step, so run this on an idle
machine.  (Measured on the 2-core benchmark machine with a CPU-bound process on the
second core: about 10x slower per step with numba's default ``omp`` threading layer,
about 2x with ``NUMBA_THREADING_LAYER=tbb`` (pip package ``tbb``, its library on the
loader path), which in turn costs about 10 % on an idle machine.  CartPole's vector env
is single-threaded and barely notices.)

Usage::

    OMP_NUM_THREADS=1 python benchmarks/bench_env.py [--check] [--rounds 7] [--quick]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from typing import Any

import gymnasium as gym
import numba
import numpy as np

import shimmy_env  # noqa: F401  (registers NLGShimmy-v0)

SINGLE_TARGET = 1.2
VECTOR_TARGET = 1.0


def _time_single(env: gym.Env, action: Any, n: int) -> float:
    """Seconds per step of env through its wrappers (resets included when episodes end)."""
    step = env.step
    t0 = time.perf_counter()
    for _ in range(n):
        _, _, term, trunc, _ = step(action)
        if term or trunc:
            env.reset()
    return (time.perf_counter() - t0) / n


def _time_vector(env: gym.vector.VectorEnv, action: Any, n: int) -> float:
    step = env.step
    t0 = time.perf_counter()
    for _ in range(n):
        step(action)
    return (time.perf_counter() - t0) / n


def _alternate(timer: Any, cp: Any, nlg: Any, a_cp: Any, a_nlg: Any, n: int, rounds: int) -> dict[str, float]:
    """Time CartPole and NLGShimmy in alternating rounds; median times [us] and ratios."""
    ratios, t_cp, t_nlg = [], [], []
    for _ in range(rounds):
        tc = timer(cp, a_cp, n)
        tn = timer(nlg, a_nlg, n)
        t_cp.append(tc)
        t_nlg.append(tn)
        ratios.append(tc / tn)
    return {"cartpole_us": 1e6 * statistics.median(t_cp), "nlg_us": 1e6 * statistics.median(t_nlg),
            "ratio": statistics.median(ratios), "best_ratio": max(ratios)}


def bench_single(rounds: int, n: int) -> dict[str, float]:
    cp = gym.make("CartPole-v1")
    nlg = gym.make("NLGShimmy-v0")
    cp.reset(seed=0)
    nlg.reset(seed=0)
    a_cp = 1
    a_nlg = np.zeros(1, dtype=np.float32)
    _time_single(cp, a_cp, n // 10)  # warm-up (compiles / loads the numba kernels)
    _time_single(nlg, a_nlg, n // 10)
    return _alternate(_time_single, cp, nlg, a_cp, a_nlg, n, rounds)


def bench_vector(rounds: int, n: int, num_envs: int) -> dict[str, float]:
    cp = gym.make_vec("CartPole-v1", num_envs=num_envs, vectorization_mode="vector_entry_point")
    nlg = gym.make_vec("NLGShimmy-v0", num_envs=num_envs, vectorization_mode="vector_entry_point")
    cp.reset(seed=0)
    nlg.reset(seed=0)
    a_cp = np.ones(num_envs, dtype=np.int64)
    a_nlg = np.zeros((num_envs, 1), dtype=np.float32)
    _time_vector(cp, a_cp, max(1, n // 10))
    _time_vector(nlg, a_nlg, max(1, n // 10))
    res = {**_alternate(_time_vector, cp, nlg, a_cp, a_nlg, n, rounds), "num_envs": num_envs}
    # Diagnostic (not part of the ratio): the NLG step on one thread, alternated with two, so
    # the report shows whether the second core was available while the ratio was measured.
    threads = numba.get_num_threads()
    if threads > 1:
        speedups = []
        for _ in range(rounds):
            numba.set_num_threads(1)
            t1 = _time_vector(nlg, a_nlg, max(1, n // 4))
            numba.set_num_threads(threads)
            speedups.append(t1 / _time_vector(nlg, a_nlg, max(1, n // 4)))
        res["thread_speedup"] = statistics.median(speedups)
        res["threads"] = threads
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="exit 1 if a ratio is below its target")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="fewer steps per round")
    ap.add_argument("--num-envs", type=int, default=1024)
    args = ap.parse_args(argv)
    n_single = 5_000 if args.quick else 20_000
    n_vec = 100 if args.quick else 400

    s = bench_single(args.rounds, n_single)
    sps_cp, sps_nlg = 1e6 / s["cartpole_us"], 1e6 / s["nlg_us"]
    print(f"single env (gym.make): CartPole-v1 {s['cartpole_us']:.2f} us/step ({sps_cp:,.0f} steps/s), "
          f"NLGShimmy-v0 {s['nlg_us']:.2f} us/step ({sps_nlg:,.0f} steps/s)")
    print(f"  ratio NLG/CartPole steps/s = {s['ratio']:.2f}  (target >= {SINGLE_TARGET}; best round "
          f"{s['best_ratio']:.2f})")
    v = bench_vector(args.rounds, n_vec, args.num_envs)
    ne = args.num_envs
    print(f"vector env ({ne} envs, vector_entry_point): CartPole {v['cartpole_us']:.1f} us/step "
          f"({ne * 1e6 / v['cartpole_us']:,.0f} env-steps/s), NLGShimmy {v['nlg_us']:.1f} us/step "
          f"({ne * 1e6 / v['nlg_us']:,.0f} env-steps/s)")
    print(f"  ratio NLG/CartPole env-steps/s = {v['ratio']:.2f}  (target >= {VECTOR_TARGET}; best round "
          f"{v['best_ratio']:.2f})")
    if "thread_speedup" in v:
        print(f"  diagnostic: the NLG step runs {v['thread_speedup']:.2f}x faster on {v['threads']:.0f} threads than "
              "on 1 (about 1.7x with the second core free; near 1x means another process or the host "
              "had it, and the ratio above is then low)")
    print(f"load average {os.getloadavg()[0]:.2f} (1 min); the threaded physics kernel is sensitive to other "
          "processes on a 2-core machine")
    ok = s["ratio"] >= SINGLE_TARGET and v["ratio"] >= VECTOR_TARGET
    if args.check and not ok:
        print("FAIL: a ratio is below its target", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
