"""``shimmy-env lco-branches``: limit-cycle branches against speed at one C_Sh (exact
shooting + pseudo-arclength continuation), folds, describing function and simulator dots;
``DIR/lco_branches.json`` and ``DIR/lco_branches.png``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .args import RANGE_HELP, dump_json, float_list, real, writable_dir

__all__ = ["register", "run", "branches_payload"]


def register(subparsers: Any) -> None:
    """Add the ``lco-branches`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser(
        "lco-branches", help="limit-cycle branches vs speed (exact shooting + continuation)",
        description="Limit-cycle branches of the free-play model against speed at one C_Sh: stable/unstable "
                    "pieces, folds, Floquet stability, describing-function estimate and simulator dots. Writes "
                    "DIR/lco_branches.json and DIR/lco_branches.png.")
    p.add_argument("--c-sh", type=real("c-sh", "N m s/rad", 0.0, high=1e4), default=50.0,
                   help="shimmy damper [N m s/rad] (default 50)")
    p.add_argument("--free-play", type=real("free-play", "rad", 0.0, strict=True, high=0.1), default=5e-4,
                   help="free play of the simulator dots [rad] (default 5e-4; the branches are in theta/theta_fp)")
    p.add_argument("--speeds", type=float_list("speeds", "km/h", 1.0, 2000.0), default=None, metavar="LIST",
                   help=f"simulation-dot speeds start:stop:step or list [km/h] ({RANGE_HELP}; default 60:280:1); "
                        "the continuation itself is adaptive")
    p.add_argument("--no-sim", action="store_true", help="skip the simulator dots")
    p.add_argument("--t-end", type=real("t-end", "s", 0.0, strict=True, high=600.0), default=40.0,
                   help="length of every simulator run [s] (default 40: slow transients near the folds)")
    p.add_argument("--amp-cap", type=real("amp-cap", "-", 1.0, strict=True, high=1e6), default=1e3,
                   help="stop the large branch at this theta_max/theta_fp (default 1000)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def branches_payload(diagram: Any, df: Any = None, sim: dict[str, Any] | None = None) -> dict[str, Any]:
    """The JSON document of ``lco-branches`` (plain types: :func:`shimmy_env.common.to_jsonable`,
    nan -> null)."""
    from ..common import to_jsonable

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
    result: dict[str, Any] = to_jsonable(out)
    return result


def run(args: argparse.Namespace) -> int:
    """Compute, write and print the branches at one C_Sh; returns 0."""
    import numpy as np

    from ..physics import NLGParams, df_branch, lco_diagram
    from ..plotting import plot_lco_branches
    from ..validation.brute import LARGE_IC, SMALL_IC, steady_amplitudes

    c_sh = float(args.c_sh)
    writable_dir(args, "--out", args.out)  # before the minutes of continuation
    p = NLGParams(theta_fp=float(args.free_play), C_Sh=c_sh)
    diagram = lco_diagram(p, c_sh, amp_cap=float(args.amp_cap))
    df = df_branch(p, c_sh, amp_max=float(args.amp_cap))
    sim = None
    if not args.no_sim:
        speeds = np.asarray(args.speeds if args.speeds is not None else np.arange(60.0, 280.0 + 1e-9, 1.0))
        amp = steady_amplitudes(p, speeds, [SMALL_IC, LARGE_IC], C_Sh=c_sh, t_end=float(args.t_end))
        sim = {"speeds_kmh": speeds, "ic_scales": [SMALL_IC, LARGE_IC], "amplitude_rel": amp,
               "theta_fp": float(args.free_play), "t_end_s": float(args.t_end)}
    payload = branches_payload(diagram, df, sim)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "lco_branches.json").write_text(dump_json(payload) + "\n", encoding="utf-8")
    plot_lco_branches(diagram, out / "lco_branches.png", df=df, sim=sim)
    if args.json:
        print(dump_json(payload))
    else:
        zone = diagram.coexistence_kmh
        print(f"C_Sh = {diagram.C_Sh:g} N m s/rad: branch start (steering-free V_cr) {diagram.start_kmh:.2f} km/h, "
              f"end (linear V_cr) {diagram.end_kmh:.2f} km/h")
        print("folds [km/h]: " + (", ".join(f"{f:.3f}" for f in diagram.folds_kmh) or "none"))
        print("coexistence [km/h]: " + (f"{zone[0]:.3f} .. {zone[1]:.3f}" if zone else "none"))
        print(f"wrote {out / 'lco_branches.json'} and {out / 'lco_branches.png'}")
    return 0
