"""Command-line interface ``shimmy-env`` (console script ``shimmy_env.cli:main``).

:mod:`~shimmy_env.cli.main` builds the parser from the subcommand modules
(:mod:`~shimmy_env.cli.critical_speed`, :mod:`~shimmy_env.cli.simulate`,
:mod:`~shimmy_env.cli.sweep`, :mod:`~shimmy_env.cli.validate`, :mod:`~shimmy_env.cli.params`,
:mod:`~shimmy_env.cli.evaluate`, :mod:`~shimmy_env.cli.train`, :mod:`~shimmy_env.cli.lco_branches`,
:mod:`~shimmy_env.cli.coexistence_map`); shared argument types are in :mod:`~shimmy_env.cli.args`.
"""

from __future__ import annotations

from .args import UsageError, parse_float_list
from .main import build_parser, main

__all__ = ["main", "build_parser", "parse_float_list", "UsageError"]
