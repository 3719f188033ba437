"""``shimmy-env sweep``: a (speed x free play x C_Sh) grid in one batched call; tidy CSV and
figures."""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path
from typing import Any

from ..outlock import output_lock
from .args import (
    MAX_SPEED_KMH,
    PROG,
    RANGE_HELP,
    ProgressBar,
    UsageError,
    add_no_limits,
    check_cost,
    dump_json,
    float_list,
    integration_options,
    model_options,
    params_from_args,
    writable_dir,
)
from .executor import add_executor_options, check_executor

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``sweep`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser("sweep", parents=[model_options(), integration_options()],
                              help="sweep speed x free play x C_Sh",
                              description="Run a speed x free play x C_Sh grid in one batched call; write a tidy "
                                          "CSV and figures to --out.")
    p.add_argument("--speeds", type=float_list("speeds", "km/h", 0.0, MAX_SPEED_KMH), required=True, metavar="LIST",
                   help=f"speeds [km/h]: a:b:step ranges and/or comma lists, e.g. 10:350:5 ({RANGE_HELP})")
    p.add_argument("--free-play", type=float_list("free-play", "rad", 0.0), default=None, metavar="LIST",
                   help=f"free plays [rad], e.g. 5e-4,1e-3 or a:b:step ({RANGE_HELP}; default: the parameter set's)")
    p.add_argument("--c-sh", type=float_list("c-sh", "N m s/rad", 0.0), default=None, metavar="LIST",
                   help=f"damper values [N m s/rad], e.g. 50,100 or a:b:step ({RANGE_HELP}; default 50)")
    p.add_argument("--ic-scales-with-free-play", action="store_true",
                   help="scale the paper IC by theta_fp / 5e-4 (the response then scales with theta_fp)")
    p.add_argument("--out", default="sweep_out", metavar="DIR", help="output directory (default sweep_out)")
    p.add_argument("--no-plots", action="store_true", help="write the CSV only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    add_executor_options(p)
    add_no_limits(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the sweep, write ``sweep.csv``, ``sweep.json`` and figures; returns 0."""
    import numpy as np

    from ..physics import CLASSES, KMH, substep, sweep

    p = params_from_args(args)
    substep(p, dtau=args.dtau)  # the integrator's range of dtau, (0, 1], before any output (ValueError)
    fps = args.free_play if args.free_play is not None else [p.theta_fp]
    cs = args.c_sh if args.c_sh is not None else [p.C_Sh]
    for c in cs:  # each damper value inside NLGParams' range (ValueError naming it)
        p.replace(C_Sh=c)
    for f in fps:  # each free play inside NLGParams' range [0, 1] rad, as simulate's (ValueError naming it)
        p.replace(theta_fp=f)
    if args.ic_scales_with_free_play and any(f <= 0 for f in fps):
        raise UsageError(f"{PROG} sweep: error: argument --ic-scales-with-free-play: needs every --free-play > 0")
    if args.ic_scales_with_free_play:  # the scaled initial conditions inside simulate's ranges
        from ..physics import paper_initial_state
        from .simulate import check_initial_state

        x0 = paper_initial_state(p)
        for f in fps:
            check_initial_state(args, [float(v) * (f / 5e-4) for v in x0], p, "--ic-scales-with-free-play")
    out = Path(args.out)
    n_runs = len(args.speeds) * len(fps) * len(cs)
    from ..limits import sweep_cost

    check_cost(args, sweep_cost(n_runs, args.t_end, p.dt_from_dtau(args.dtau),
                                what=f"sweep of {n_runs} runs x {args.t_end:g} s at --dtau {args.dtau:g}"))
    writable_dir(args, "--out", args.out)
    with output_lock(out, "shimmy-env sweep"):  # one writer per folder (exit 2 otherwise)
        print(f"sweep: {len(args.speeds)} speeds x {len(fps)} free plays x {len(cs)} C_Sh = {n_runs} runs "
              f"of {args.t_end:g} s", file=sys.stderr)
        check_executor(args, "sweep")
        t0 = time.perf_counter()
        kw: dict[str, Any] = {"t_end": args.t_end, "dtau": args.dtau,
                              "ic_scales_with_free_play": args.ic_scales_with_free_play}
        if args.executor == "ray":  # shards of speeds as Ray tasks (resume per shard in DIR/shards)
            from ..scale import ray_session
            from ..scale.sweep import sharded_sweep

            with ray_session(args.address):
                res = sharded_sweep(p, np.asarray(args.speeds) * KMH, fps, cs, n_shards=args.shards, out_dir=out, **kw)
        else:
            bar = None if args.no_progress else ProgressBar(f"sweep ({n_runs} runs)")
            try:
                res = sweep(p, np.asarray(args.speeds) * KMH, fps, cs, progress=bar, **kw)
            finally:
                if bar is not None:
                    bar.close()
        wall = time.perf_counter() - t0
        out.mkdir(parents=True, exist_ok=True)
        rows = res.rows()
        for row in rows:
            row["speed_kmh"] = float(f"{row['speed_kmh']:.10g}")
        csv_path = out / "sweep.csv"
        with csv_path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        files = [str(csv_path)]
        if not args.no_plots:
            from .. import plotting

            for fname, fn in (
                ("hub_accel_by_free_play.png", lambda f: plotting.plot_sweep_hub_accel(res, f, by="free_play")),
                ("hub_accel_by_c_sh.png", lambda f: plotting.plot_sweep_hub_accel(res, f, by="c_sh")),
                ("classification_map.png", lambda f: plotting.plot_classification_map(res, f)),
            ):
                fn(out / fname)
                files.append(str(out / fname))
        counts = {c: int(np.sum(res.classification == c)) for c in CLASSES}
        summary = {
            "n_runs": n_runs, "t_end_s": float(res.t_end), "wall_time_s": round(wall, 3),
            "speeds_kmh": args.speeds, "free_plays_rad": fps, "c_sh": cs, "dtau": args.dtau,
            "damping": p.damping, "ic_scales_with_free_play": bool(args.ic_scales_with_free_play),
            "classification_counts": counts, "files": files, "params": p.to_dict(),
        }
        (out / "sweep.json").write_text(dump_json(summary) + "\n", encoding="utf-8")
        files.append(str(out / "sweep.json"))
        if args.json:
            print(dump_json(summary))
        else:
            cnt = ", ".join(f"{k} {v}" for k, v in counts.items() if v)
            print(f"sweep: {n_runs} runs x {res.t_end:.4g} s in {wall:.2f} s ({cnt})")
            for f in files:
                print(f"  wrote {f}")
    return 0
