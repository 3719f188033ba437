"""Limit-cycle continuation benchmark: the C_Sh = 50 diagram without simulation dots.

Run::

    OMP_NUM_THREADS=1 python benchmarks/bench_lco.py [--repeats 3] [--check] [--json]

Times :func:`shimmy_env.physics.lco.continuation.lco_diagram` at C_Sh = 50 N m s/rad (the
symmetric branch through both folds to theta_max = 1000 theta_fp, the separate large-branch
search when needed, and the asymmetric pair) plus the describing-function curve
(:func:`shimmy_env.physics.lco.describing_function.df_branch`), i.e. everything ``shimmy-env lco-branches
--no-sim`` computes.  Best of ``--repeats`` wall times after one warm-up call.

Target: < 10 s on 2 cores (the continuation is serial Python + LAPACK; it uses one core).
``--check`` exits with status 1 if missed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

TARGET_S = 10.0


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return 0, or 1 if ``--check`` and the target is missed."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed repetitions (best is reported)")
    ap.add_argument("--check", action="store_true", help="exit 1 if the target is missed")
    ap.add_argument("--json", action="store_true", help="print JSON")
    args = ap.parse_args(argv)

    from shimmy_env.physics import NLGParams
    from shimmy_env.physics.lco import df_branch, lco_diagram

    p = NLGParams(theta_fp=5e-4)

    def once() -> tuple[float, float, object]:
        t0 = time.perf_counter()
        d = lco_diagram(p, 50.0)
        t1 = time.perf_counter()
        df_branch(p, 50.0)
        t2 = time.perf_counter()
        return t1 - t0, t2 - t1, d

    once()  # warm-up (imports, first LAPACK calls)
    runs = [once() for _ in range(max(1, args.repeats))]
    best = min(runs, key=lambda r: r[0] + r[1])
    d = best[2]
    res = {
        "continuation_s": best[0], "describing_function_s": best[1], "total_s": best[0] + best[1],
        "target_s": TARGET_S, "folds_kmh": list(d.folds_kmh), "n_points": d.n_points,  # type: ignore[attr-defined]
        "cpu_count": os.cpu_count(), "python": platform.python_version(),
    }
    if args.json:
        print(json.dumps(res))
    else:
        print(f"C_Sh = 50 diagram: continuation {res['continuation_s']:.2f} s, describing function "
              f"{res['describing_function_s']:.2f} s, total {res['total_s']:.2f} s (target < {TARGET_S:g} s); "
              f"{res['n_points']} orbits, folds {', '.join(f'{f:.3f}' for f in res['folds_kmh'])} km/h")
    return 1 if args.check and res["total_s"] > TARGET_S else 0


if __name__ == "__main__":
    sys.exit(main())
