"""``shimmy-env critical-speed``: linear critical shimmy speed from eigenvalues (steering
locked and free)."""

from __future__ import annotations

import argparse
import math
from typing import Any

from .args import MAX_SPEED_KMH, dump_json, model_options, params_from_args, real

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``critical-speed`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser("critical-speed", parents=[model_options()],
                              help="linear critical shimmy speed (eigenvalues)",
                              description="Linear critical shimmy speed: the lowest speed with a growing eigenvalue.")
    p.add_argument("--c-sh", type=real("c-sh", "N m s/rad", 0.0), default=None,
                   help="shimmy damper [N m s/rad] (default: the parameter set's, 50)")
    p.add_argument("--steering-free", action="store_true",
                   help="report the steering-free (K_theta = 0) value as the main result")
    p.add_argument("--v-max", type=real("v-max", "km/h", 0.0, strict=True, high=MAX_SPEED_KMH), default=MAX_SPEED_KMH,
                   help="search limit [km/h], in (0, 2000] (default 2000)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the critical speeds; returns 0."""
    from ..physics import critical_speed

    p = params_from_args(args, C_Sh=args.c_sh)  # validates --c-sh against NLGParams' range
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
        print(dump_json(out))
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

