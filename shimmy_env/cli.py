"""Command-line interface: ``shimmy-env`` (or ``python -m shimmy_env``).

Subcommands
-----------
``critical-speed``
    Linear critical shimmy speed from eigenvalues (steering locked and free).
``simulate``
    One run with the Newmark-beta integrator; steady metrics over the last second,
    optional time-history figure.
``sweep``
    A (speed x free play x C_Sh) grid in one batched call; tidy CSV and figures.
``validate``
    The paper's checks as a markdown table (PASS/FAIL) plus the paper-style figures.
``params``
    The parameter set (paper Table 1) with units and derived quantities.
``evaluate``
    Damping controllers (passive, speed-scheduled, on-off, clipped-optimal, saved SB3
    models) over a grid of speeds x free plays x initial conditions in the batched
    environment; tidy CSV, summary JSON, markdown report and plots.

Units on the command line: speeds in km/h, free play in rad, C_Sh in N m s/rad, times in
s; ``--initial-state`` and ``--param`` values are SI.

Examples
--------
::

    shimmy-env critical-speed --c-sh 75 --json
    shimmy-env simulate --speed 120 --free-play 2e-3 --c-sh 50 --t-end 20 --json --plot run.png
    shimmy-env sweep --speeds 10:350:5 --free-play 5e-4,1e-3 --c-sh 50,100 --out sweep_out
    shimmy-env validate --out validation
    shimmy-env evaluate --controllers passive:50,passive:150,scheduled,onoff,clipped --speeds 60,140,220 --json

Bad arguments exit with status 2 and one line on stderr naming the bad value.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

__all__ = ["main", "build_parser", "parse_float_list"]

PROG = "shimmy-env"


class UsageError(Exception):
    """A bad command line (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line, raised instead of printed with the usage."""

    def error(self, message: str) -> NoReturn:  # noqa: D102
        raise UsageError(f"{self.prog}: error: {message}")


# ---------------------------------------------------------------------- argument types
def _number(text: str, what: str, unit: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be a number{unit}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be finite")
    return x


def _real(what: str, unit: str = "", low: float | None = None, strict: bool = False) -> Any:
    """Argument type: a finite float, optionally bounded below."""
    u = f" [{unit}]" if unit else ""

    def conv(text: str) -> float:
        x = _number(text, what, u)
        if low is not None and (x <= low if strict else x < low):
            rel = ">" if strict else ">="
            raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be {rel} {low:g}{u}")
        return x

    conv.__name__ = what  # argparse names the type in some messages
    return conv


def parse_float_list(text: str, what: str = "value", unit: str = "", low: float | None = None) -> list[float]:
    """Parse ``"a:b:step"`` ranges (inclusive of ``b``) and comma lists, e.g. ``"10:100:10,150,200"``.

    Parameters
    ----------
    text : str
        Comma-separated items, each a number or an ``a:b:step`` range (step > 0, b >= a).
    what, unit : str
        Name and unit for error messages.
    low : float, optional
        Smallest allowed value (inclusive).

    Returns
    -------
    list of float
        In the given order, duplicates kept.

    Raises
    ------
    argparse.ArgumentTypeError
        Naming the bad item.
    """
    u = f" [{unit}]" if unit else ""
    out: list[float] = []
    items = [s.strip() for s in text.split(",")]
    if not text.strip() or any(not s for s in items):
        raise argparse.ArgumentTypeError(f"invalid list {text!r}: {what} needs comma-separated numbers or a:b:step")
    for item in items:
        if ":" in item:
            parts = item.split(":")
            if len(parts) != 3:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: use start:stop:step")
            a, b, step = (_number(p, what, u) for p in parts)
            if step <= 0:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: step must be > 0")
            if b < a:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: stop must be >= start")
            n = int(math.floor((b - a) / step + 1e-9)) + 1
            if n > 100_000:
                raise argparse.ArgumentTypeError(f"invalid range {item!r}: {n} values is too many (max 100000)")
            out.extend(float(f"{a + i * step:.12g}") for i in range(n))
        else:
            out.append(_number(item, what, u))
    if low is not None:
        for x in out:
            if x < low:
                raise argparse.ArgumentTypeError(f"invalid value {x:g} in {text!r}: {what} must be >= {low:g}{u}")
    return out


def _list_type(what: str, unit: str, low: float | None) -> Any:
    def conv(text: str) -> list[float]:
        return parse_float_list(text, what, unit, low)

    conv.__name__ = what
    return conv


def _state(text: str) -> list[float]:
    parts = [s.strip() for s in text.split(",")]
    if len(parts) != 5:
        raise argparse.ArgumentTypeError(
            f"invalid value {text!r}: give 5 comma-separated numbers y,theta,ydot,thetadot,Delta (SI)")
    return [_number(p, "initial-state entry", "") for p in parts]


def _assignment(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: use NAME=VALUE, e.g. K_S=5e5")
    return name.strip(), value.strip()


# ---------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``shimmy-env`` (all subcommands)."""
    from . import __version__
    from .physics import PRESETS

    common = _Parser(add_help=False)
    g = common.add_argument_group("model")
    g.add_argument("--preset", choices=sorted(PRESETS), default="baseline",
                   help="starting parameter set (default: baseline = paper Table 1)")
    g.add_argument("--damping", choices=("ratio", "literal"), default=None,
                   help="reading of the nondimensional strut dampings: 'ratio' (default, reproduces the "
                        "paper) or 'literal' (eq. 6 as printed)")
    g.add_argument("--param", action="append", type=_assignment, default=[], metavar="NAME=VALUE",
                   help="override any NLGParams field in SI units (repeatable), e.g. --param K_S=5e5")
    sim_common = _Parser(add_help=False)
    g2 = sim_common.add_argument_group("integration")
    g2.add_argument("--dtau", type=_real("dtau", "-", 0.0, strict=True), default=0.01,
                    help="nondimensional time step, tau = omega_s t (default 0.01, the paper's)")
    g2.add_argument("--t-end", type=_real("t-end", "s", 0.0, strict=True), default=20.0,
                    help="simulated time per run [s] (default 20)")

    parser = _Parser(prog=PROG, description="Nose-wheel landing-gear shimmy with torsional free play: "
                     "stability analysis, simulation, sweeps and the paper's validation.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("critical-speed", parents=[common], help="linear critical shimmy speed (eigenvalues)",
                       description="Linear critical shimmy speed: the lowest speed with a growing eigenvalue.")
    p.add_argument("--c-sh", type=_real("c-sh", "N m s/rad", 0.0), default=None,
                   help="shimmy damper [N m s/rad] (default: the parameter set's, 50)")
    p.add_argument("--steering-free", action="store_true",
                   help="report the steering-free (K_theta = 0) value as the main result")
    p.add_argument("--v-max", type=_real("v-max", "km/h", 0.0, strict=True), default=2000.0,
                   help="search limit [km/h] (default 2000)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_critical_speed)

    p = sub.add_parser("simulate", parents=[common, sim_common], help="simulate one run",
                       description="Simulate one constant-speed run (Newmark-beta); metrics over the last "
                                   "--window seconds, from the paper's initial condition unless "
                                   "--initial-state is given.")
    p.add_argument("--speed", type=_real("speed", "km/h", 0.0), required=True, help="forward speed [km/h]")
    p.add_argument("--free-play", type=_real("free-play", "rad", 0.0), default=None,
                   help="torsional free play theta_fp [rad] (default: the parameter set's; baseline 0 = linear)")
    p.add_argument("--c-sh", type=_real("c-sh", "N m s/rad", 0.0), default=None,
                   help="shimmy damper [N m s/rad] (default 50)")
    p.add_argument("--initial-state", type=_state, default=None, metavar="Y,THETA,YDOT,THETADOT,DELTA",
                   help="initial state in SI units [m, rad, m/s, rad/s, m] (default: the paper's IC)")
    p.add_argument("--ic-scale", type=_real("ic-scale"), default=1.0,
                   help="multiply the initial state by this factor (default 1)")
    p.add_argument("--window", type=_real("window", "s", 0.0, strict=True), default=1.0,
                   help="steady-state window at the end of the run [s] (default 1)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--plot", metavar="FILE.png", default=None, help="write the time histories to this figure")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("sweep", parents=[common, sim_common], help="sweep speed x free play x C_Sh",
                       description="Run a speed x free play x C_Sh grid in one batched call; write a tidy "
                                   "CSV and figures to --out.")
    p.add_argument("--speeds", type=_list_type("speeds", "km/h", 0.0), required=True, metavar="LIST",
                   help="speeds [km/h]: a:b:step ranges (inclusive) and/or comma lists, e.g. 10:350:5")
    p.add_argument("--free-play", type=_list_type("free-play", "rad", 0.0), default=None, metavar="LIST",
                   help="free plays [rad], e.g. 5e-4,1e-3 (default: the parameter set's)")
    p.add_argument("--c-sh", type=_list_type("c-sh", "N m s/rad", 0.0), default=None, metavar="LIST",
                   help="damper values [N m s/rad], e.g. 50,100 (default 50)")
    p.add_argument("--ic-scales-with-free-play", action="store_true",
                   help="scale the paper IC by theta_fp / 5e-4 (the response then scales with theta_fp)")
    p.add_argument("--out", default="sweep_out", metavar="DIR", help="output directory (default sweep_out)")
    p.add_argument("--no-plots", action="store_true", help="write the CSV only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("validate", help="reproduce the paper's checks and figures",
                       description="Run the paper's checks (markdown table with PASS/FAIL in "
                                   "DIR/validation.md and DIR/validation.json) and draw the figures; "
                                   "exit status 1 if any check fails.")
    p.add_argument("--out", default="validation", metavar="DIR", help="output directory (default validation)")
    p.add_argument("--no-figures", action="store_true", help="checks only")
    p.add_argument("--json", action="store_true", help="print the JSON report instead of the table")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("params", parents=[common], help="show the parameter set",
                       description="The parameters (paper Table 1) with units and the derived quantities.")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_params)

    from .evaluation import add_cli as _add_evaluate

    _add_evaluate(sub)
    return parser


# ---------------------------------------------------------------------- helpers
def _params(args: argparse.Namespace, **fixed: Any) -> Any:
    """NLGParams from --preset, --damping, --param and the command's own options."""
    from .physics import NLGParams, preset

    p = preset(args.preset)
    changes: dict[str, Any] = {}
    if getattr(args, "damping", None) is not None:
        changes["damping"] = args.damping
    names = {f.name for f in dataclasses.fields(NLGParams)}
    prog = f"{PROG} {args.command}"
    for name, value in getattr(args, "param", []):
        if name not in names:
            raise UsageError(f"{prog}: error: argument --param: unknown parameter {name!r} "
                             f"(choose from {', '.join(sorted(names))})")
        if name == "damping":
            changes[name] = value
            continue
        try:
            changes[name] = _number(value, f"--param {name}", "")
        except argparse.ArgumentTypeError as e:
            raise UsageError(f"{prog}: error: argument --param: {e}") from None
    changes.update({k: v for k, v in fixed.items() if v is not None})
    return p.replace(**changes) if changes else p


class _ProgressBar:
    """tqdm bar (on stderr) over simulated seconds, as a ``progress(done_s, total_s)`` callback."""

    def __init__(self, desc: str) -> None:
        self.desc = desc
        self.bar: Any = None

    def __call__(self, done_s: float, total_s: float) -> None:
        if self.bar is None:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=float(total_s), desc=self.desc, file=sys.stderr, leave=False,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated "
                                       "[{elapsed}<{remaining}]")
        self.bar.update(float(done_s) - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _clean(x: Any) -> Any:
    """JSON-friendly copy: non-finite floats -> None, numpy scalars -> Python."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _dump(obj: Any) -> str:
    return json.dumps(_clean(obj), indent=2, allow_nan=False)


def _fmt(x: float, spec: str = ".4g") -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


# ---------------------------------------------------------------------- commands
def _cmd_critical_speed(args: argparse.Namespace) -> int:
    from .physics import critical_speed

    p = _params(args)
    c = p.C_Sh if args.c_sh is None else args.c_sh
    locked = critical_speed(p, C_Sh=c, v_max_kmh=args.v_max)
    free = critical_speed(p, C_Sh=c, steering_free=True, v_max_kmh=args.v_max)
    main_r = free if args.steering_free else locked

    def part(r: Any) -> dict[str, Any]:
        return {"critical_speed_kmh": r.speed_kmh, "critical_speed_mps": r.speed_mps,
                "frequency_hz": r.frequency_hz}

    if args.json:
        out = {**part(main_r), "steering_free": bool(args.steering_free), "c_sh": float(c),
               "damping": p.damping, "v_max_kmh": args.v_max, "locked": part(locked), "free": part(free)}
        print(_dump(out))
        return 0

    def speed(r: Any) -> str:
        if not math.isfinite(r.speed_kmh):
            return f"none below {args.v_max:g} km/h"
        return f"{r.speed_kmh:.2f} km/h ({r.speed_mps:.2f} m/s, mode {r.frequency_hz:.2f} Hz)"

    other, other_name = (locked, "steering locked") if args.steering_free else (free, "steering free")
    name = "steering free (K_theta = 0)" if args.steering_free else "steering locked"
    print(f"critical shimmy speed, {name}, C_Sh = {c:g} N m s/rad, damping = {p.damping}: {speed(main_r)}; "
          f"{other_name}: {speed(other)}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from .physics import KMH, paper_initial_state, simulate

    p = _params(args, theta_fp=args.free_play, C_Sh=args.c_sh)
    if args.window > args.t_end:
        raise UsageError(f"{PROG} simulate: error: argument --window: invalid value {args.window:g}: "
                         f"must be <= --t-end ({args.t_end:g} s)")
    x0 = np.asarray(args.initial_state, dtype=float) if args.initial_state is not None else paper_initial_state(p)
    x0 = x0 * args.ic_scale
    dt = p.dt_from_dtau(args.dtau)
    n_steps = int(math.ceil(args.t_end / dt))
    record_every = max(1, int(math.ceil(n_steps / 2_000_000)))  # bound the memory of long runs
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
    if args.plot:
        from .plotting import plot_time_history

        plot_time_history(r, args.plot)
        out["plot"] = str(args.plot)
    if args.json:
        print(_dump(out))
        return 0
    fp = f"θ_fp = {p.theta_fp:g} rad" if p.theta_fp > 0 else "θ_fp = 0 (linear)"
    ratio = f" ({out['theta_over_free_play']:.3f} θ_fp)" if p.theta_fp > 0 and math.isfinite(
        m.theta_amplitude_rad) else ""
    lines = [
        f"simulate: V = {args.speed:g} km/h, {fp}, C_Sh = {p.C_Sh:g} N m s/rad, damping = {p.damping}, "
        f"{r.t_end:.4g} s (dt = {r.dt:.3e} s, {wall:.2f} s wall)",
        f"  classification     {m.classification}{'  (left the state bounds)' if r.failed else ''}",
        f"  theta amplitude    {_fmt(m.theta_amplitude_rad)} rad{ratio}",
        f"  y amplitude        {_fmt(m.y_amplitude_m)} m",
        f"  Delta amplitude    {_fmt(m.delta_amplitude_m)} m",
        f"  peak hub accel     {_fmt(m.hub_accel_peak_g)} g",
        f"  frequency          {_fmt(m.frequency_hz)} Hz",
        f"  envelope growth    {_fmt(m.growth_rate_per_s)} 1/s",
        f"  (metrics over the last {args.window:g} s)",
    ]
    if args.plot:
        lines.append(f"  wrote {args.plot}")
    print("\n".join(lines))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from .physics import CLASSES, KMH, sweep

    p = _params(args)
    fps = args.free_play if args.free_play is not None else [p.theta_fp]
    cs = args.c_sh if args.c_sh is not None else [p.C_Sh]
    if args.ic_scales_with_free_play and any(f <= 0 for f in fps):
        raise UsageError(f"{PROG} sweep: error: argument --ic-scales-with-free-play: needs every --free-play > 0")
    out = Path(args.out)
    n_runs = len(args.speeds) * len(fps) * len(cs)
    print(f"sweep: {len(args.speeds)} speeds x {len(fps)} free plays x {len(cs)} C_Sh = {n_runs} runs "
          f"of {args.t_end:g} s", file=sys.stderr)
    t0 = time.perf_counter()
    bar = None if args.no_progress else _ProgressBar(f"sweep ({n_runs} runs)")
    try:
        res = sweep(p, np.asarray(args.speeds) * KMH, fps, cs, t_end=args.t_end, dtau=args.dtau,
                    ic_scales_with_free_play=args.ic_scales_with_free_play, progress=bar)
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
        from . import plotting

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
    (out / "sweep.json").write_text(_dump(summary) + "\n", encoding="utf-8")
    files.append(str(out / "sweep.json"))
    if args.json:
        print(_dump(summary))
    else:
        cnt = ", ".join(f"{k} {v}" for k, v in counts.items() if v)
        print(f"sweep: {n_runs} runs x {res.t_end:.4g} s in {wall:.2f} s ({cnt})")
        for f in files:
            print(f"  wrote {f}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from .validation import markdown_table, run_validation, write_report

    def log(s: str) -> None:
        if not args.quiet:
            print(s, file=sys.stderr, flush=True)

    rep = run_validation(args.out, figures=not args.no_figures, log=log)
    md, js = write_report(rep, args.out)
    n = len(rep.checks)
    if args.json:
        print(_dump(rep.to_dict()))
    else:
        print(markdown_table(rep.checks))
        verdict = "all PASS" if rep.passed else f"{rep.n_failed} FAIL"
        print(f"validation: {n - rep.n_failed}/{n} checks pass ({verdict}) in {rep.runtime_s:.1f} s; "
              f"wrote {md}, {js} and {len(rep.figures)} figures")
    return 0 if rep.passed else 1


def _cmd_params(args: argparse.Namespace) -> int:
    from .physics import NLGParams

    p = _params(args)
    if args.json:
        print(_dump({"params": p.to_dict(), "derived": p.derived(),
                     "units": {n: NLGParams.unit(n) for n in p.to_dict()}}))
        return 0
    print(f"{'name':<11} {'symbol':<7} {'value':>12}  {'unit':<10} description")
    for name, sym, unit, doc, _ in NLGParams.field_table():
        v = getattr(p, name)
        vs = f"{v:12.6g}" if isinstance(v, float) else f"{v!s:>12}"
        print(f"{name:<11} {sym:<7} {vs}  {unit:<10} {doc}")
    units = {"I": "kg m^2", "omega_s": "rad/s", "omega_theta": "rad/s", "K_theta": "N m/rad",
             "C_S": "N s/m", "C_theta": "N m s/rad"}
    print("derived:")
    for k, v in p.derived().items():
        print(f"  {k:<11} {v:12.6g}  {units.get(k, '')}")
    return 0


# ---------------------------------------------------------------------- entry point
def main(argv: Sequence[str] | None = None) -> int:
    """Run ``shimmy-env`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status.

    Returns
    -------
    int
        0 on success, 1 if ``validate`` found a failing check (or an output file could
        not be written), 2 for a bad command line (one line on stderr, no traceback),
        130 on Ctrl-C.
    """
    try:
        parser = build_parser()
        args = parser.parse_args(_join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    except UsageError as e:
        print(_one_line(str(e)), file=sys.stderr)
        return 2
    except SystemExit as e:  # --help, --version
        return int(e.code) if isinstance(e.code, int) else (0 if e.code is None else 2)
    try:
        return int(args.func(args))
    except UsageError as e:
        print(_one_line(str(e)), file=sys.stderr)
        return 2
    except ValueError as e:  # invalid physics input (parameter out of range, ...)
        print(_one_line(f"{PROG} {args.command}: error: {e}"), file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (``shimmy-env ... | head``): not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:
        print(_one_line(f"{PROG} {args.command}: error: {e}"), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


def _looks_numeric(tok: str) -> bool:
    """True for ``-5``, ``-1e-3``, ``-inf``, ``-1,2`` or ``-10:0:5`` (a value, not an option)."""
    if not tok.startswith("-") or tok.startswith("--"):
        return False
    for part in tok.replace(":", ",").split(","):
        try:
            float(part)
        except ValueError:
            return False
    return True


def _join_negative_values(argv: list[str]) -> list[str]:
    """Rewrite ``--opt -1e-3`` as ``--opt=-1e-3``.

    argparse takes a token that starts with ``-`` and is not a plain negative number
    (``-1e-3``, ``-inf``, ``-1,2``) for an option, and then reports "expected one
    argument" without naming the value; joined, the value reaches its validator, whose
    message names it.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if (tok.startswith("--") and "=" not in tok and i + 1 < len(argv) and _looks_numeric(argv[i + 1])):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def _one_line(s: str) -> str:
    return " ".join(s.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
