"""``shimmy-env coexistence-map``: the (V, C_Sh) zone where a large limit cycle coexists with
another attractor (fold curves of the continuation over a list of C_Sh);
``DIR/coexistence.json`` and ``DIR/coexistence.png``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .args import RANGE_HELP, dump_json, float_list, writable_dir

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``coexistence-map`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser(
        "coexistence-map", help="(V, C_Sh) region where a large LCO coexists with another attractor",
        description="Fold curves of the limit-cycle branches over a list of C_Sh: the coexistence zone "
                    "[lower fold, upper fold or linear V_cr] with the steering-free and linear critical speeds. "
                    "Writes DIR/coexistence.json and DIR/coexistence.png.")
    p.add_argument("--c-sh", required=True, type=float_list("c-sh", "N m s/rad", 0.0, 1e4), metavar="LIST",
                   help=f"damper values, list or start:stop:step [N m s/rad], e.g. 20:200:10 ({RANGE_HELP})")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute, write and print the coexistence zone over the C_Sh list; returns 0."""
    import numpy as np

    from ..physics import NLGParams, fold_curves
    from ..plotting import plot_coexistence_map

    cs = sorted(set(float(c) for c in args.c_sh))
    writable_dir(args, "--out", args.out)  # before the continuation over every C_Sh
    fc = fold_curves(NLGParams(), cs)
    payload = {
        "c_sh": fc.c_sh, "lower_fold_kmh": fc.lower_fold_kmh, "upper_fold_kmh": fc.upper_fold_kmh,
        "coexistence_kmh": [list(z) if np.all(np.isfinite(z)) else None for z in fc.coexistence_kmh],
        "steering_free_kmh": fc.steering_free_kmh, "linear_kmh": fc.linear_kmh,
        "folds_kmh": [list(d.folds_kmh) for d in fc.diagrams],
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "coexistence.json").write_text(dump_json(payload) + "\n", encoding="utf-8")
    plot_coexistence_map(fc.c_sh, fc.coexistence_kmh[:, 0], fc.coexistence_kmh[:, 1], fc.steering_free_kmh,
                         fc.linear_kmh, out / "coexistence.png", small_fold_kmh=fc.upper_fold_kmh)
    if args.json:
        print(dump_json(payload))
    else:
        for c, z, vs, vl in zip(fc.c_sh, fc.coexistence_kmh, fc.steering_free_kmh, fc.linear_kmh):
            zs = f"{z[0]:.2f} .. {z[1]:.2f}" if np.all(np.isfinite(z)) else "none"
            print(f"C_Sh {c:7.2f}: coexistence {zs} km/h (steering-free {vs:.2f}, linear {vl:.2f})")
        print(f"wrote {out / 'coexistence.json'} and {out / 'coexistence.png'}")
    return 0
