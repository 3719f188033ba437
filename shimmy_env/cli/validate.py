"""``shimmy-env validate``: the paper's checks as a markdown table (PASS/FAIL) plus the
paper-style figures."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .args import dump_json, writable_dir

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``validate`` subcommand (``func`` = :func:`run`)."""
    p = subparsers.add_parser("validate", help="reproduce the paper's checks and figures",
                              description="Run the paper's checks (markdown table with PASS/FAIL in "
                                          "DIR/validation.md and DIR/validation.json) and draw the figures; "
                                          "exit status 1 if any check fails.")
    p.add_argument("--out", default="validation", metavar="DIR", help="output directory (default validation)")
    p.add_argument("--no-figures", action="store_true", help="checks only")
    p.add_argument("--json", action="store_true", help="print the JSON report instead of the table")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the checks and write the report; returns 0 if every check passes, else 1."""
    from ..validation import markdown_table, run_validation, write_report

    def log(s: str) -> None:
        if not args.quiet:
            print(s, file=sys.stderr, flush=True)

    writable_dir(args, "--out", args.out)  # before the checks run
    rep = run_validation(args.out, figures=not args.no_figures, log=log)
    md, js = write_report(rep, args.out)
    n = len(rep.checks)
    if args.json:
        print(dump_json(rep.to_dict()))
    else:
        print(markdown_table(rep.checks))
        verdict = "all PASS" if rep.passed else f"{rep.n_failed} FAIL"
        print(f"validation: {n - rep.n_failed}/{n} checks pass ({verdict}) in {rep.runtime_s:.1f} s; "
              f"wrote {md}, {js} and {len(rep.figures)} figures")
    return 0 if rep.passed else 1
