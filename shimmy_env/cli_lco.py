"""``shimmy-env lco-branches`` and ``shimmy-env coexistence-map``: limit-cycle continuation.

Subcommand protocol (``CONTRACT.md``): ``register_lco_branches(subparsers)`` /
``register_coexistence_map(subparsers)`` add the subparser with ``set_defaults(func=...)``;
``run_lco_branches(args)`` / ``run_coexistence_map(args)`` return the exit status (0 ok,
1 runtime failure, 2 bad argument: one line on stderr naming the value and its range).
:func:`main` builds a parser with just these two subcommands (for tests and direct use).

Examples
--------
::

    shimmy-env lco-branches --c-sh 50 --out runs/lco --json
    shimmy-env coexistence-map --c-sh 20:200:10 --out runs/lco
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

__all__ = ["register_lco_branches", "register_coexistence_map", "run_lco_branches", "run_coexistence_map",
           "main", "branches_payload"]

PROG = "shimmy-env"


class _UsageError(Exception):
    """A bad command line (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # noqa: D102
        raise _UsageError(f"{self.prog}: error: {message}")


# ---------------------------------------------------------------------- argument types
def _num(text: str, what: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be a number") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be finite")
    return x


def _bounded(what: str, unit: str, low: float, strict: bool, high: float = math.inf) -> Any:
    def conv(text: str) -> float:
        x = _num(text, what)
        if (x <= low if strict else x < low) or x > high:
            lo = f"> {low:g}" if strict else f">= {low:g}"
            rng = lo if not math.isfinite(high) else f"in {'(' if strict else '['}{low:g}, {high:g}]"
            raise argparse.ArgumentTypeError(f"invalid value {text!r}: {what} must be {rng} [{unit}]")
        return x

    conv.__name__ = what
    return conv


def _float_list(what: str, unit: str, low: float, high: float) -> Any:
    """``a:b:step`` ranges (inclusive) and comma lists, every value in [low, high]."""

    def conv(text: str) -> list[float]:
        out: list[float] = []
        items = [s.strip() for s in text.split(",")]
        if not text.strip() or any(not s for s in items):
            raise argparse.ArgumentTypeError(f"invalid list {text!r}: {what} needs numbers or start:stop:step")
        for item in items:
            if ":" in item:
                parts = item.split(":")
                if len(parts) != 3:
                    raise argparse.ArgumentTypeError(f"invalid range {item!r}: {what} uses start:stop:step")
                a, b, st = (_num(p, what) for p in parts)
                if st <= 0 or b < a:
                    raise argparse.ArgumentTypeError(
                        f"invalid range {item!r}: {what} needs step > 0 and stop >= start")
                n = int(math.floor((b - a) / st + 1e-9)) + 1
                if n > 5000:
                    raise argparse.ArgumentTypeError(f"invalid range {item!r}: {n} values is too many (max 5000)")
                out.extend(float(f"{a + i * st:.12g}") for i in range(n))
            else:
                out.append(_num(item, what))
        for x in out:
            if not low <= x <= high:
                raise argparse.ArgumentTypeError(
                    f"invalid value {x:g} in {text!r}: {what} must be in [{low:g}, {high:g}] [{unit}]")
        return out

    conv.__name__ = what
    return conv


# ---------------------------------------------------------------------- registration
def register_lco_branches(subparsers: Any) -> None:
    """Add ``lco-branches`` to an argparse subparsers object."""
    p = subparsers.add_parser(
        "lco-branches", help="limit-cycle branches vs speed (exact shooting + continuation)",
        description="Limit-cycle branches of the free-play model against speed at one C_Sh: stable/unstable "
                    "pieces, folds, Floquet stability, describing-function estimate and simulator dots. Writes "
                    "DIR/lco_branches.json and DIR/lco_branches.png.")
    p.add_argument("--c-sh", type=_bounded("c-sh", "N m s/rad", 0.0, False, 1e4), default=50.0,
                   help="shimmy damper [N m s/rad] (default 50)")
    p.add_argument("--free-play", type=_bounded("free-play", "rad", 0.0, True, 0.1), default=5e-4,
                   help="free play of the simulator dots [rad] (default 5e-4; the branches are in theta/theta_fp)")
    p.add_argument("--speeds", type=_float_list("speeds", "km/h", 1.0, 2000.0), default=None,
                   help="simulation-dot speeds start:stop:step or list [km/h] (default 60:280:1); the "
                        "continuation itself is adaptive")
    p.add_argument("--no-sim", action="store_true", help="skip the simulator dots")
    p.add_argument("--t-end", type=_bounded("t-end", "s", 0.0, True, 600.0), default=40.0,
                   help="length of every simulator run [s] (default 40: slow transients near the folds)")
    p.add_argument("--amp-cap", type=_bounded("amp-cap", "-", 1.0, True, 1e6), default=1e3,
                   help="stop the large branch at this theta_max/theta_fp (default 1000)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run_lco_branches)


def register_coexistence_map(subparsers: Any) -> None:
    """Add ``coexistence-map`` to an argparse subparsers object."""
    p = subparsers.add_parser(
        "coexistence-map", help="(V, C_Sh) region where a large LCO coexists with another attractor",
        description="Fold curves of the limit-cycle branches over a list of C_Sh: the coexistence zone "
                    "[lower fold, upper fold or linear V_cr] with the steering-free and linear critical speeds. "
                    "Writes DIR/coexistence.json and DIR/coexistence.png.")
    p.add_argument("--c-sh", required=True, type=_float_list("c-sh", "N m s/rad", 0.0, 1e4),
                   help="damper values, list or start:stop:step [N m s/rad], e.g. 20:200:10")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run_coexistence_map)


# ---------------------------------------------------------------------- commands
def _clean(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def branches_payload(diagram: Any, df: Any = None, sim: dict[str, Any] | None = None) -> dict[str, Any]:
    """The JSON document of ``lco-branches`` (plain types; nan -> null)."""
    out: dict[str, Any] = {
        "C_Sh": diagram.C_Sh,
        "folds_kmh": list(diagram.folds_kmh),
        "lower_folds_kmh": list(diagram.lower_folds_kmh),
        "upper_folds_kmh": list(diagram.upper_folds_kmh),
        "small_fold_kmh": diagram.small_fold_kmh,
        "large_fold_kmh": diagram.large_fold_kmh,
        "coexistence_kmh": list(diagram.coexistence_kmh) if diagram.coexistence_kmh else None,
        "stability_changes_kmh": list(diagram.pitchfork_kmh),
        "start_kmh": diagram.start_kmh,
        "end_kmh": diagram.end_kmh,
        "stop_reason": diagram.stop_reason,
        "asymmetric": diagram.extra,
        "branches": [b.to_dict() for b in diagram.branches],
    }
    if df is not None:
        out["describing_function"] = {"theta_amplitude_rel": df.theta_amplitude_rel, "speeds_kmh": df.speeds_kmh,
                                      "frequency_hz": df.frequency_hz, "stable": df.stable,
                                      "folds_kmh": list(df.folds_kmh)}
    if sim is not None:
        out["simulation"] = sim
    return _clean(out)


def run_lco_branches(args: argparse.Namespace) -> int:
    """Compute, write and print the branches at one C_Sh; return the exit status."""
    from .lco_plots import plot_lco_branches
    from .physics import NLGParams
    from .physics.periodic_branch import lco_diagram
    from .physics.periodic_brute import LARGE_IC, SMALL_IC, steady_amplitudes
    from .physics.periodic_df import df_branch

    p = NLGParams(theta_fp=float(args.free_play), C_Sh=float(args.c_sh))
    diagram = lco_diagram(p, float(args.c_sh), amp_cap=float(args.amp_cap))
    df = df_branch(p, float(args.c_sh), amp_max=float(args.amp_cap))
    sim = None
    if not args.no_sim:
        speeds = np.asarray(args.speeds if args.speeds is not None else np.arange(60.0, 280.0 + 1e-9, 1.0))
        amp = steady_amplitudes(p, speeds, [SMALL_IC, LARGE_IC], C_Sh=float(args.c_sh), t_end=float(args.t_end))
        sim = {"speeds_kmh": speeds, "ic_scales": [SMALL_IC, LARGE_IC], "amplitude_rel": amp,
               "theta_fp": float(args.free_play), "t_end_s": float(args.t_end)}
    payload = branches_payload(diagram, df, sim)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "lco_branches.json").write_text(json.dumps(payload, indent=1) + "\n")
    plot_lco_branches(diagram, out / "lco_branches.png", df=df, sim=sim)
    if args.json:
        print(json.dumps(payload))
    else:
        zone = diagram.coexistence_kmh
        print(f"C_Sh = {diagram.C_Sh:g} N m s/rad: branch start (steering-free V_cr) {diagram.start_kmh:.2f} km/h, "
              f"end (linear V_cr) {diagram.end_kmh:.2f} km/h")
        print("folds [km/h]: " + (", ".join(f"{f:.3f}" for f in diagram.folds_kmh) or "none"))
        print("coexistence [km/h]: " + (f"{zone[0]:.3f} .. {zone[1]:.3f}" if zone else "none"))
        print(f"wrote {out / 'lco_branches.json'} and {out / 'lco_branches.png'}")
    return 0


def run_coexistence_map(args: argparse.Namespace) -> int:
    """Compute, write and print the coexistence zone over the C_Sh list; return the exit status."""
    from .lco_plots import plot_coexistence_map
    from .physics import NLGParams
    from .physics.periodic_folds import fold_curves

    cs = sorted(set(float(c) for c in args.c_sh))
    fc = fold_curves(NLGParams(), cs)
    payload = _clean({
        "c_sh": fc.c_sh, "lower_fold_kmh": fc.lower_fold_kmh, "upper_fold_kmh": fc.upper_fold_kmh,
        "coexistence_kmh": [list(z) if np.all(np.isfinite(z)) else None for z in fc.coexistence_kmh],
        "steering_free_kmh": fc.steering_free_kmh, "linear_kmh": fc.linear_kmh,
        "folds_kmh": [list(d.folds_kmh) for d in fc.diagrams],
    })
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "coexistence.json").write_text(json.dumps(payload, indent=1) + "\n")
    plot_coexistence_map(fc.c_sh, fc.coexistence_kmh[:, 0], fc.coexistence_kmh[:, 1], fc.steering_free_kmh,
                         fc.linear_kmh, out / "coexistence.png", small_fold_kmh=fc.upper_fold_kmh)
    if args.json:
        print(json.dumps(payload))
    else:
        for c, z, vs, vl in zip(fc.c_sh, fc.coexistence_kmh, fc.steering_free_kmh, fc.linear_kmh):
            zs = f"{z[0]:.2f} .. {z[1]:.2f}" if np.all(np.isfinite(z)) else "none"
            print(f"C_Sh {c:7.2f}: coexistence {zs} km/h (steering-free {vs:.2f}, linear {vl:.2f})")
        print(f"wrote {out / 'coexistence.json'} and {out / 'coexistence.png'}")
    return 0


# ---------------------------------------------------------------------- standalone entry
def build_parser() -> argparse.ArgumentParser:
    """A parser with just ``lco-branches`` and ``coexistence-map``."""
    parser = _Parser(prog=PROG, description="Limit-cycle continuation of the NLG free-play model.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    register_lco_branches(sub)
    register_coexistence_map(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one of the two subcommands with ``argv``; return the exit status (0, 1, 2 or 130)."""
    try:
        args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    except _UsageError as e:
        print(" ".join(str(e).split()), file=sys.stderr)
        return 2
    except SystemExit as e:  # --help
        return int(e.code) if isinstance(e.code, int) else 0
    try:
        return int(args.func(args))
    except ValueError as e:
        print(f"{PROG} {args.command}: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"{PROG} {args.command}: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
