"""``shimmy-env params``: the parameter set (paper Table 1) with units and derived quantities."""

from __future__ import annotations

import argparse
from typing import Any

from .args import dump_json, model_options, params_from_args

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``params`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser("params", parents=[model_options()], help="show the parameter set",
                              description="The parameters (paper Table 1) with units and the derived quantities.")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the parameters; returns 0."""
    from ..physics import NLGParams

    p = params_from_args(args)
    if args.json:
        print(dump_json({"params": p.to_dict(), "derived": p.derived(),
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
