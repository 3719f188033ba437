"""One range convention on the whole command line: ``start:stop:step`` (and integer ``A:B``)
includes both ends, and every option that takes ranges says so in its ``--help``."""

from __future__ import annotations

import argparse
from typing import Any

import pytest

from shimmy_env.cli.args import RANGE_HELP, parse_float_list, parse_seed_list
from shimmy_env.cli.main import build_parser

#: Every (subcommand, option) that takes ranges; a new one must be added here (and say
#: RANGE_HELP in its help).
RANGE_OPTIONS = {
    ("sweep", "--speeds"), ("sweep", "--free-play"), ("sweep", "--c-sh"),
    ("evaluate", "--speeds"), ("evaluate", "--free-play"), ("evaluate", "--passive-sweep"),
    ("lco-branches", "--speeds"), ("coexistence-map", "--c-sh"),
    ("study", "--seeds"),
}


def _range_actions() -> dict[tuple[str, str], tuple[argparse.ArgumentParser, Any]]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = {}
    for name, p in sub.choices.items():
        for action in p._actions:
            if getattr(action.type, "takes_ranges", False):
                out[(name, action.option_strings[-1])] = (p, action)
    return out


def test_every_range_option_is_known() -> None:
    assert set(_range_actions()) == RANGE_OPTIONS


#: An inclusive range per option, inside the option's bounds, and the values it must give.
EXAMPLES = {
    "--speeds": ("100:120:10", [100.0, 110.0, 120.0]),
    "--free-play": ("1e-3:3e-3:1e-3", [1e-3, 2e-3, 3e-3]),
    "--c-sh": ("50:70:10", [50.0, 60.0, 70.0]),
    "--passive-sweep": ("50:70:10", [50.0, 60.0, 70.0]),
    "--seeds": ("3:5", [3, 4, 5]),
}


@pytest.mark.parametrize("command,option", sorted(RANGE_OPTIONS))
def test_range_includes_both_ends_and_help_says_so(command: str, option: str) -> None:
    parser, action = _range_actions()[(command, option)]
    assert RANGE_HELP in (action.help or ""), action.help
    assert RANGE_HELP in " ".join(parser.format_help().split())  # what --help prints
    text, values = EXAMPLES[option]
    assert action.type(text) == values


def test_float_and_integer_ranges_agree() -> None:
    assert parse_float_list("0:3:1") == [0.0, 1.0, 2.0, 3.0]
    assert parse_seed_list("0:3") == [0, 1, 2, 3]
    assert parse_seed_list("0:6:3") == [0, 3, 6]
    assert parse_seed_list("0:7") == list(range(8))  # study --help's example: 8 seeds
    assert parse_seed_list("0,3,7") == [0, 3, 7]
    assert parse_float_list("10:30:10,50") == [10.0, 20.0, 30.0, 50.0]


def test_documented_ranges_keep_their_meaning() -> None:
    assert len(parse_float_list("10:300:10")) == 30  # evaluate's default speeds
    assert len(parse_float_list("10:350:5")) == 69  # README's sweep
    assert parse_float_list("20:200:5")[-1] == 200.0  # README's coexistence map
    assert len(parse_float_list("60:280:1")) == 221  # lco-branches' default dots


@pytest.mark.parametrize("text", ["0:100001:1", "0:1:1e-6", "10:1e308:1e-300", "-1e308:1e308:1"])
def test_a_range_is_counted_before_it_is_built(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="too many"):
        parse_float_list(text)


def test_a_seed_range_is_counted_before_it_is_built() -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="1000000001 values is too many"):
        parse_seed_list("0:1000000000")
