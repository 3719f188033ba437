"""``shimmy-env simulate``: one run with the Newmark-beta integrator; steady metrics over the
last second, optional time-history figure."""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

from .args import (
    MAX_SPEED_KMH,
    PROG,
    UsageError,
    add_no_limits,
    check_cost,
    dump_json,
    figure_path,
    fmt,
    integration_options,
    model_options,
    params_from_args,
    real,
    state_vector,
)

__all__ = ["register", "run"]

#: Largest initial rates, as a multiple of the paper's initial condition: the bound of
#: EnvConfig.ic_scale_range (0, 1e3], the largest initial condition an env accepts [-].
MAX_IC_SCALE = 1e3


def check_initial_state(args: argparse.Namespace, x0: Any, params: Any, option: str = "--initial-state") -> None:
    """The initial state ``x0`` = (y, theta, y_dot, theta_dot, Delta) [SI] of ``simulate``
    inside its physical ranges; UsageError naming the entry otherwise.

    * y and Delta within the simulation's lateral bound ``y_limit`` [m], theta within its
      ``theta_limit`` [rad] (the defaults of :func:`shimmy_env.physics.simulate`: a state
      outside them is a failed run before its first step);
    * y_dot and theta_dot within :data:`MAX_IC_SCALE` times the paper's initial rates
      (:func:`shimmy_env.physics.paper_initial_state`), the largest initial condition
      ``EnvConfig.ic_scale_range`` allows.

    The checks are :func:`shimmy_env.common.check_real`'s.
    """
    import inspect

    from ..common import check_real
    from ..physics import STATE_INDEX, STATE_NAMES, paper_initial_state, simulate

    sig = inspect.signature(simulate).parameters
    y_lim, th_lim = float(sig["y_limit"].default), float(sig["theta_limit"].default)
    ref = paper_initial_state(params, MAX_IC_SCALE)
    bounds = {"y": (y_lim, "m"), "theta": (th_lim, "rad"),
              "y_dot": (abs(float(ref[STATE_INDEX["y_dot"]])), "m/s"),
              "theta_dot": (abs(float(ref[STATE_INDEX["theta_dot"]])), "rad/s"), "Delta": (y_lim, "m")}
    for name in STATE_NAMES:
        lim, unit = bounds[name]
        try:
            check_real(name, float(x0[STATE_INDEX[name]]), -lim, lim, unit)
        except ValueError as e:
            raise UsageError(f"{PROG} {args.command}: error: argument {option}: {e}") from None


def register(subparsers: Any) -> None:
    """Add the ``simulate`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser("simulate", parents=[model_options(), integration_options()], help="simulate one run",
                              description="Simulate one constant-speed run (Newmark-beta); metrics over the last "
                                          "--window seconds, from the paper's initial condition unless "
                                          "--initial-state is given.")
    p.add_argument("--speed", type=real("speed", "km/h", 0.0, high=MAX_SPEED_KMH), required=True,
                   help=f"forward speed [km/h], in [0, {MAX_SPEED_KMH:g}]")
    p.add_argument("--free-play", type=real("free-play", "rad", 0.0), default=None,
                   help="torsional free play theta_fp [rad] (default: the parameter set's; baseline 0 = linear)")
    p.add_argument("--c-sh", type=real("c-sh", "N m s/rad", 0.0), default=None,
                   help="shimmy damper [N m s/rad] (default 50)")
    p.add_argument("--initial-state", type=state_vector, default=None, metavar="Y,THETA,YDOT,THETADOT,DELTA",
                   help="initial state in SI units [m, rad, m/s, rad/s, m] (default: the paper's IC); y and Delta "
                        "within 1 m, theta within 0.5 rad (the run's bounds), the rates within 1000 x the paper IC's")
    p.add_argument("--ic-scale", type=real("ic-scale"), default=1.0,
                   help="multiply the initial state by this factor (default 1)")
    p.add_argument("--window", type=real("window", "s", 0.0, strict=True), default=1.0,
                   help="steady-state window at the end of the run [s] (default 1)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--plot", metavar="FILE.png", default=None, help="write the time histories to this figure")
    add_no_limits(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Simulate and print the steady metrics; returns 0."""
    import numpy as np

    from ..physics import KMH, paper_initial_state, simulate

    p = params_from_args(args, theta_fp=args.free_play, C_Sh=args.c_sh)
    if args.window > args.t_end:
        raise UsageError(f"{PROG} simulate: error: argument --window: invalid value {args.window:g}: "
                         f"must be <= --t-end ({args.t_end:g} s)")
    x0 = np.asarray(args.initial_state, dtype=float) if args.initial_state is not None else paper_initial_state(p)
    check_initial_state(args, [float(v) * args.ic_scale for v in x0], p,
                        "--initial-state" if args.initial_state is not None else "--ic-scale")
    x0 = x0 * args.ic_scale
    dt = p.dt_from_dtau(args.dtau)
    n_steps = int(math.ceil(args.t_end / dt))
    record_every = max(1, int(math.ceil(n_steps / 2_000_000)))  # bound the memory of long runs
    from ..limits import simulate_cost

    check_cost(args, simulate_cost(args.t_end, dt, record_every=record_every,
                                   what=f"simulate --t-end {args.t_end:g} --dtau {args.dtau:g}"))
    plot = figure_path(args, "--plot", args.plot)
    t0 = time.perf_counter()
    r = simulate(p, args.speed * KMH, args.t_end, initial_state=x0, dtau=args.dtau, record_every=record_every)
    wall = time.perf_counter() - t0
    m = r.steady_state(window_s=args.window)
    out: dict[str, Any] = {
        "classification": m.classification,
        "theta_amplitude_rad": m.theta_amplitude_rad,
        "y_amplitude_m": m.y_amplitude_m,
        "delta_amplitude_m": m.delta_amplitude_m,
        "hub_accel_peak_g": m.hub_accel_peak_g,
        "frequency_hz": m.frequency_hz,
        "growth_rate_per_s": m.growth_rate_per_s,
        "theta_over_free_play": m.theta_amplitude_rad / p.theta_fp if p.theta_fp > 0 else None,
        "failed": bool(r.failed),
        "speed_kmh": args.speed,
        "free_play_rad": p.theta_fp,
        "c_sh": p.C_Sh,
        "damping": p.damping,
        "t_end_s": float(r.t_end),
        "window_s": args.window,
        "dtau": args.dtau,
        "dt_s": r.dt,
        "initial_state": [float(v) for v in x0],
    }
    if plot is not None:
        from ..plotting import plot_time_history

        plot_time_history(r, plot)
        out["plot"] = str(plot)
    if args.json:
        print(dump_json(out))
        return 0
    fp = f"θ_fp = {p.theta_fp:g} rad" if p.theta_fp > 0 else "θ_fp = 0 (linear)"
    ratio = f" ({out['theta_over_free_play']:.3f} θ_fp)" if p.theta_fp > 0 and math.isfinite(
        m.theta_amplitude_rad) else ""
    lines = [
        f"simulate: V = {args.speed:g} km/h, {fp}, C_Sh = {p.C_Sh:g} N m s/rad, damping = {p.damping}, "
        f"{r.t_end:.4g} s (dt = {r.dt:.3e} s, {wall:.2f} s wall)",
        f"  classification     {m.classification}{'  (left the state bounds)' if r.failed else ''}",
        f"  theta amplitude    {fmt(m.theta_amplitude_rad)} rad{ratio}",
        f"  y amplitude        {fmt(m.y_amplitude_m)} m",
        f"  Delta amplitude    {fmt(m.delta_amplitude_m)} m",
        f"  peak hub accel     {fmt(m.hub_accel_peak_g)} g",
        f"  frequency          {fmt(m.frequency_hz)} Hz",
        f"  envelope growth    {fmt(m.growth_rate_per_s)} 1/s",
        f"  (metrics over the last {args.window:g} s)",
    ]
    if plot is not None:
        lines.append(f"  wrote {plot}")
    print("\n".join(lines))
    return 0
