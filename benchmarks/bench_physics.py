"""Physics benchmarks: integrator throughput, speed-up over LSODA, the paper's Fig. 7 sweep.

Run::

    OMP_NUM_THREADS=1 python benchmarks/bench_physics.py [--check] [--json]

(a) One long simulation (paper case: theta_fp = 5e-4 rad, V = 150 km/h, C_Sh = 50 N m s/rad,
    paper IC, d tau = 0.01, ~20 s simulated) through
    :func:`shimmy_env.physics.run_windows` with ``parallel=False`` (one core): Newmark
    substeps per second, best of ``--repeats`` after a warm-up.  The same interval is then
    integrated by ``scipy.integrate.solve_ivp(method="LSODA")`` with a plain scalar Python
    right-hand side of eqs. (1)-(5) (rtol 1e-8, atol 1e-12, no dense output), and the wall-time ratio
    LSODA / Newmark is reported, with the two solutions' steady amplitudes as a sanity check.
(b) The paper's Fig. 7 sweep: V = 10...350 km/h step 5, theta_fp = 5e-4, 1e-3, 2e-3, 5e-3,
    1e-2 rad, C_Sh = 50, 20 s each (345 runs), through :func:`shimmy_env.physics.sweep`
    (batched, threaded), wall time including the steady-state analysis; best of 3 after
    a warm-up (the cold first call, which loads the numba cache, is printed too).

Targets: >= 80 M substeps/s, >= 500x LSODA, Fig. 7 sweep < 5 s on 2 cores.  ``--check``
exits with status 1 if one is missed.

A/B against another checkout (e.g. main before a change of the drivers)::

    OMP_NUM_THREADS=1 python benchmarks/bench_physics.py --ab /path/to/other/checkout [--ab-repeats 5]

runs real workloads, each in a fresh subprocess with ``PYTHONPATH`` set to A (the other
checkout) or B (this one): the vector env's step (``NLGShimmyVectorEnv``, a fixed
chattering on-off action pattern, default thread policy) at B = 1, 8, 64, 127, 200 and 1024 envs,
and a default-grid ``shimmy-env evaluate`` (four baseline controllers, passive sweep 0 and
200, no plots); with ``--ab-recorded``, the recorded runs instead (``AB_RECORDED``: one
20 s ``simulate``, ``simulate_batch`` of 8, 64 and 200 runs, the Fig. 7 ``sweep``; each a
median of 5 after a warm-up).  A and B
alternate within each repeat (ABBA order over repeats), and each repeat gives a ratio
B / A of two runs measured back to back, so a load change on a shared machine hits both
sides of most ratios; the median ratio per workload is reported (> 1: B is slower).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

import numpy as np

TARGET_MSTEPS = 80.0  # M substeps/s, one core
TARGET_RATIO = 500.0  # LSODA wall time / Newmark wall time
TARGET_SWEEP_S = 5.0  # Fig. 7 sweep wall time [s]


def bench_newmark(t_sim: float, repeats: int) -> dict[str, float]:
    """Newmark substeps/s of one run on one core; returns timings [s] and amplitudes."""
    from shimmy_env.physics import KMH, STAT_INDEX, NLGParams, pack_coefficients, paper_initial_state, run_windows

    p = NLGParams(theta_fp=5e-4)
    V = 150 * KMH
    h = p.dt_from_dtau(0.01)
    n_sub = int(round(0.05 / h))  # 0.05 s statistics windows, as the simulation front ends use
    W = int(math.ceil(t_sim / (n_sub * h)))
    coef = pack_coefficients(p)
    Vw = np.full((1, W), V)
    Cw = np.full((1, W), 50.0)

    def once() -> tuple[float, np.ndarray]:
        x = paper_initial_state(p)[None].copy()
        stats = np.zeros((1, W, len(STAT_INDEX)))
        t0 = time.perf_counter()
        run_windows(x, coef, Vw, Cw, h, n_sub, stats=stats, parallel=False)
        return time.perf_counter() - t0, stats

    _, stats = once()  # warm-up (JIT / cache load)
    best = math.inf
    for _ in range(repeats):
        dt, stats = once()
        best = min(best, dt)
    n = W * n_sub
    last = int(round(1.0 / (n_sub * h)))
    return {
        "t_sim_s": W * n_sub * h, "substeps": n, "best_s": best, "msteps_per_s": n / best / 1e6,
        "theta_amp_last_1s": float(stats[0, -last:, STAT_INDEX["theta_absmax"]].max()),
        "y_amp_last_1s": float(stats[0, -last:, STAT_INDEX["y_absmax"]].max()),
    }


def bench_lsoda(t_sim: float, rtol: float, atol: float, repeats: int = 2, rhs_kind: str = "scalar"
                ) -> dict[str, float]:
    """LSODA on the same run (best of ``repeats``).

    ``rhs_kind="scalar"``: a hand-written right-hand side on Python floats (the fastest a
    pure-Python RHS gets); ``"numpy"``: the library's numpy reference RHS
    :func:`shimmy_env.physics.derivative` (matrices and a 2x2 solve per call, what a user
    writing the model in numpy would integrate)."""
    from scipy.integrate import solve_ivp

    from shimmy_env.physics import KMH, NLGParams, paper_initial_state

    p = NLGParams(theta_fp=5e-4)
    V = 150 * KMH
    m, I, L, mLcg = p.m, p.I, p.L, p.m * p.L_cg  # noqa: E741
    K_S, C_S, K_th, C_t = p.K_S, p.C_S, p.K_theta, p.C_theta + 50.0
    K_D, C_D, fp = p.K_Delta, p.C_Delta, p.theta_fp
    det = m * I - mLcg * mLcg

    def rhs(t: float, x: np.ndarray) -> list[float]:
        y, th, vy, vt, D = x.tolist()  # Python floats: faster scalar arithmetic than numpy scalars
        if th > fp:
            M = K_th * (th - fp)
        elif th < -fp:
            M = K_th * (th + fp)
        else:
            M = 0.0
        Dd = V * th + vy + L * vt  # eq. (5)
        FN = K_D * D + C_D * Dd  # eq. (4)
        r1 = -(C_S * vy + K_S * y + FN)
        r2 = -(C_t * vt + M + L * FN)
        return [vy, vt, (I * r1 - mLcg * r2) / det, (m * r2 - mLcg * r1) / det, Dd]

    if rhs_kind == "numpy":
        from shimmy_env.physics import derivative

        def rhs(t: float, x: np.ndarray) -> list[float]:  # noqa: F811
            return derivative(x, p, V, 50.0)  # type: ignore[return-value]

    x0 = paper_initial_state(p)
    tt = np.linspace(t_sim - 1.0, t_sim, 20_001)
    wall = math.inf
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        # t_eval only over the last second (for the amplitude check): no dense output elsewhere
        sol = solve_ivp(rhs, (0.0, t_sim), x0, method="LSODA", rtol=rtol, atol=atol, t_eval=tt)
        wall = min(wall, time.perf_counter() - t0)
    if not sol.success:
        raise RuntimeError(f"LSODA failed: {sol.message}")
    xs = sol.y
    return {"wall_s": wall, "nfev": int(sol.nfev), "theta_amp_last_1s": float(np.abs(xs[1]).max()),
            "y_amp_last_1s": float(np.abs(xs[0]).max())}


def bench_fig7(repeats: int = 3) -> dict[str, float]:
    """Wall time of the paper's Fig. 7 sweep (345 runs x 20 s) including the analysis."""
    from shimmy_env.physics import KMH, NLGParams, get_num_threads, sweep

    p = NLGParams()
    V = np.arange(10.0, 350.0 + 1e-9, 5.0) * KMH
    fps = [5e-4, 1e-3, 2e-3, 5e-3, 1e-2]

    def once() -> tuple[float, object]:
        t0 = time.perf_counter()
        r = sweep(p, V, fps, [50.0], t_end=20.0)
        return time.perf_counter() - t0, r

    cold, _ = once()
    times = []
    res = None
    for _ in range(repeats):
        dt, res = once()
        times.append(dt)
    hub = res.hub_accel_peak_g  # type: ignore[attr-defined]
    i150 = int(np.argmin(np.abs(V / KMH - 150)))
    return {"runs": V.size * len(fps), "cold_s": cold, "best_s": min(times), "median_s": float(np.median(times)),
            "threads": get_num_threads(), "hub_150_fp5e-4_g": float(hub[i150, 0, 0]),
            "hub_150_fp5e-3_g": float(hub[i150, 3, 0])}


# ------------------------------------------------------------------------------------ A/B
#: Env batch sizes of the A/B: one env, and both sides of a block (64) and of the threaded
#: driver's threshold (BLOCK_MIN_BATCH = 128).
AB_BATCHES = (1, 8, 64, 127, 200, 1024)
#: Controllers of the A/B evaluation (default grid, passive reference sweep 0 and 200).
AB_EVAL_CONTROLLERS = "passive:100,scheduled,onoff,clipped"


def env_step_seconds(B: int, n_steps: int) -> float:
    """Median wall time [s] of one vector-env step over ``n_steps`` steps (after a warm-up)
    at B envs, actions chattering between the bounds (on-off-like)."""
    from shimmy_env.envs.vector import NLGShimmyVectorEnv

    env = NLGShimmyVectorEnv(num_envs=B, max_episode_steps=100_000)
    env.reset(seed=0)
    pattern = np.where(np.arange(B) % 3 == 0, 1.0, -1.0).astype(np.float32)
    for k in range(20):  # warm-up: kernels, the adaptive thread policy
        env.step(pattern if k % 2 else -pattern)
    times = []
    for k in range(n_steps):
        a = pattern if (k // 3) % 2 else -pattern
        t0 = time.perf_counter()
        env.step(a)
        times.append(time.perf_counter() - t0)
    env.close()
    return float(np.median(times))


#: Recorded-run workloads of ``--ab-recorded``: one long ``simulate`` (every substep recorded),
#: ``simulate_batch`` over B runs (1 s tail recorded), the Fig. 7 ``sweep`` (345 runs).
AB_RECORDED = ("simulate", "batch:8", "batch:64", "batch:200", "sweep")


def recorded_seconds(kind: str, arg: str, repeats: int = 5) -> float:
    """Median wall time [s] of a recorded workload (after a warm-up): ``simulate`` (paper
    case, 20 s, every substep), ``batch`` with ``arg`` = B (``simulate_batch``, speeds
    60-320 km/h and five free plays, 5 s each, default 1 s tail every 4th substep) or
    ``sweep`` (:func:`bench_fig7`'s grid, 20 s)."""
    from shimmy_env.physics import KMH, NLGParams, simulate, simulate_batch, sweep

    p = NLGParams(theta_fp=5e-4)
    if kind == "simulate":
        def once() -> object:
            return simulate(p, 150 * KMH, 20.0, C_Sh=50.0)
    elif kind == "batch":
        B = int(arg)
        V = np.linspace(60.0, 320.0, B) * KMH
        fp = np.resize([5e-4, 1e-3, 2e-3, 5e-3, 1e-2], B)

        def once() -> object:
            return simulate_batch(p, V, 5.0, C_Sh=50.0, theta_fp=fp)
    else:
        Vs = np.arange(10.0, 350.0 + 1e-9, 5.0) * KMH

        def once() -> object:
            return sweep(NLGParams(), Vs, [5e-4, 1e-3, 2e-3, 5e-3, 1e-2], [50.0], t_end=20.0)
    once()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        once()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _ab_worker(kind: str, arg: str) -> None:
    """One A/B measurement in this process; prints {"seconds": ...} as JSON."""
    if kind == "step":
        B = int(arg)
        sec = env_step_seconds(B, max(200, 200_000 // max(B, 1) // 10))
    elif kind in ("simulate", "batch", "sweep"):
        sec = recorded_seconds(kind, arg)
    else:  # "evaluate": wall time of a default-grid evaluation into the folder ``arg``
        from shimmy_env.cli.main import main as cli_main

        t0 = time.perf_counter()
        rc = cli_main(["evaluate", "--controllers", AB_EVAL_CONTROLLERS, "--passive-sweep", "0,200",
                       "--no-progress", "--no-plots", "--no-traces", "--no-resume", "--out", arg])
        sec = time.perf_counter() - t0
        if rc not in (0, None):
            raise SystemExit(rc)
    print(json.dumps({"seconds": sec}))


def _ab_run(tree: str, kind: str, arg: str) -> float:
    import subprocess

    env = dict(os.environ, PYTHONPATH=tree, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--ab-worker", kind, arg], cwd=tree, env=env,
                         check=True, capture_output=True, text=True).stdout
    return float(json.loads(out.strip().splitlines()[-1])["seconds"])


def run_ab(baseline: str, repeats: int, workloads: list[str], other: str | None = None
           ) -> dict[str, dict[str, float]]:
    """Interleaved A/B of the workloads (``step:B`` or ``evaluate``) of checkout ``baseline``
    (A) against ``other`` (B; default this checkout); medians of B / A."""
    import tempfile

    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    trees = {"A": os.path.abspath(baseline), "B": os.path.abspath(other or here)}
    for t in trees.values():  # load or compile each side's kernels once, untimed
        _ab_run(t, "step", "8")
        _ab_run(t, "step", "200")
    res: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        ratios: dict[str, list[float]] = {w: [] for w in workloads}
        secs: dict[str, dict[str, list[float]]] = {w: {"A": [], "B": []} for w in workloads}
        for r in range(repeats):
            for w in workloads:
                got = {}
                for side in ("AB" if r % 2 == 0 else "BA"):
                    kind, _, arg = w.partition(":")
                    if kind == "evaluate":
                        arg = os.path.join(tmp, f"{side}{r}")
                    got[side] = _ab_run(trees[side], kind, arg)
                    secs[w][side].append(got[side])
                ratios[w].append(got["B"] / got["A"])
                print(f"    repeat {r + 1}/{repeats} {w:<10} A {got['A'] * 1e3:10.3f} ms  B {got['B'] * 1e3:10.3f} ms  "
                      f"B/A {ratios[w][-1]:.3f}", flush=True)
        for w in workloads:
            res[w] = {"median_ratio": float(np.median(ratios[w])), "min_ratio": float(np.min(ratios[w])),
                      "max_ratio": float(np.max(ratios[w])), "median_A_s": float(np.median(secs[w]["A"])),
                      "median_B_s": float(np.median(secs[w]["B"]))}
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a target is missed")
    ap.add_argument("--repeats", type=int, default=7, help="repeats of the single-run timing (best is kept)")
    ap.add_argument("--t-sim", type=float, default=20.0, help="simulated time of the single run [s]")
    ap.add_argument("--rtol", type=float, default=1e-8, help="LSODA relative tolerance")
    ap.add_argument("--atol", type=float, default=1e-12, help="LSODA absolute tolerance")
    ap.add_argument("--lsoda-repeats", type=int, default=2, help="repeats of the LSODA timing (best is kept)")
    ap.add_argument("--json", action="store_true", help="also print the raw numbers as JSON")
    ap.add_argument("--threads", type=int, default=None,
                    help="physics thread count (shimmy_env.physics.set_num_threads; default: the thread policy)")
    ap.add_argument("--ab", metavar="CHECKOUT", default=None,
                    help="instead: A/B of the env step and an evaluation against another checkout (A) vs this one (B)")
    ap.add_argument("--ab-b", metavar="CHECKOUT", default=None, help="B side of --ab (default this checkout)")
    ap.add_argument("--ab-repeats", type=int, default=5, help="repeats of each A/B pair (median of the ratios)")
    ap.add_argument("--ab-workloads", default=",".join([f"step:{b}" for b in AB_BATCHES] + ["evaluate"]),
                    help="comma-separated A/B workloads: step:B (env step at B envs) and evaluate")
    ap.add_argument("--ab-recorded", action="store_true",
                    help="with --ab: the recorded-run workloads (simulate, simulate_batch, sweep) instead")
    ap.add_argument("--ab-worker", nargs=2, metavar=("KIND", "ARG"), default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.ab_worker is not None:
        _ab_worker(*a.ab_worker)
        return 0
    if a.ab is not None:
        print(f"A/B: A = {os.path.abspath(a.ab)}, B = {os.path.abspath(a.ab_b) if a.ab_b else 'this checkout'}; "
              f"{a.ab_repeats} interleaved repeats", flush=True)
        workloads = list(AB_RECORDED) if a.ab_recorded else a.ab_workloads.split(",")
        res = run_ab(a.ab, a.ab_repeats, workloads, a.ab_b)
        print()
        print(f"{'workload':<12} {'median A':>12} {'median B':>12} {'median B/A':>11} {'min..max B/A':>14}")
        for w, r in res.items():
            print(f"{w:<12} {r['median_A_s'] * 1e3:10.3f}ms {r['median_B_s'] * 1e3:10.3f}ms {r['median_ratio']:11.3f} "
                  f"{r['min_ratio']:6.3f}..{r['max_ratio']:.3f}")
        if a.json:
            print(json.dumps(res, indent=2))
        return 0
    if a.threads is not None:
        from shimmy_env.physics import set_num_threads

        set_num_threads(a.threads)

    print(f"python {platform.python_version()}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    print(f"(a) single run: theta_fp = 5e-4 rad, V = 150 km/h, C_Sh = 50, paper IC, dtau = 0.01, "
          f"{a.t_sim:g} s simulated, one core ...", flush=True)
    nm = bench_newmark(a.t_sim, a.repeats)
    print(f"    Newmark: {nm['substeps']} substeps in {nm['best_s'] * 1e3:.2f} ms (best of {a.repeats}) "
          f"= {nm['msteps_per_s']:.1f} M substeps/s", flush=True)
    ls = bench_lsoda(nm["t_sim_s"], a.rtol, a.atol, a.lsoda_repeats)
    ratio = ls["wall_s"] / nm["best_s"]
    lsn = bench_lsoda(nm["t_sim_s"], a.rtol, a.atol, 1, rhs_kind="numpy")
    ratio_np = lsn["wall_s"] / nm["best_s"]
    d_theta = abs(nm["theta_amp_last_1s"] / ls["theta_amp_last_1s"] - 1.0)
    d_y = abs(nm["y_amp_last_1s"] / ls["y_amp_last_1s"] - 1.0)
    print(f"    LSODA (rtol {a.rtol:g}, atol {a.atol:g}, scalar Python RHS): {ls['wall_s']:.3f} s "
          f"(best of {a.lsoda_repeats}), "
          f"{ls['nfev']} RHS calls -> ratio {ratio:.0f}x", flush=True)
    print(f"    LSODA (same tolerances, the library's numpy RHS physics.derivative): {lsn['wall_s']:.3f} s, "
          f"{lsn['nfev']} RHS calls -> ratio {ratio_np:.0f}x", flush=True)
    print(f"    agreement of the last-1-s amplitudes: theta {d_theta:.1e}, y {d_y:.1e} (relative)")
    print("(b) Fig. 7 sweep: 69 speeds x 5 free plays x C_Sh 50, 20 s each, with analysis ...", flush=True)
    f7 = bench_fig7()
    print(f"    cold first call {f7['cold_s']:.2f} s; warm best {f7['best_s']:.2f} s, median {f7['median_s']:.2f} s "
          f"({f7['runs']} runs, {f7['threads']} numba threads); hub at 150 km/h: "
          f"{f7['hub_150_fp5e-4_g']:.4f} g (5e-4), {f7['hub_150_fp5e-3_g']:.4f} g (5e-3)")

    rows = [
        ("Newmark substeps/s, 1 core", f"{nm['msteps_per_s']:.1f} M/s", f">= {TARGET_MSTEPS:g} M/s",
         nm["msteps_per_s"] >= TARGET_MSTEPS),
        ("speed-up vs LSODA, scalar-float RHS", f"{ratio:.0f}x", f">= {TARGET_RATIO:g}x", ratio >= TARGET_RATIO),
        ("speed-up vs LSODA, numpy RHS", f"{ratio_np:.0f}x", f">= {TARGET_RATIO:g}x", ratio_np >= TARGET_RATIO),
        ("Fig. 7 sweep wall time (warm)", f"{f7['best_s']:.2f} s", f"< {TARGET_SWEEP_S:g} s",
         f7["best_s"] < TARGET_SWEEP_S),
    ]
    w = max(len(r[0]) for r in rows)
    print()
    print(f"{'benchmark':<{w}}  {'measured':>12}  {'target':>12}  verdict")
    print(f"{'-' * w}  {'-' * 12}  {'-' * 12}  -------")
    for name, val, tgt, ok in rows:
        print(f"{name:<{w}}  {val:>12}  {tgt:>12}  {'PASS' if ok else 'FAIL'}")
    if a.json:
        print(json.dumps({"newmark": nm, "lsoda": ls, "ratio": ratio, "lsoda_numpy": lsn, "ratio_numpy": ratio_np,
                          "fig7": f7, "passed": all(r[3] for r in rows)}, indent=2))
    missed = [r[0] for r in rows if not r[3]]
    if a.check and missed:
        print(f"missed: {', '.join(missed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
