"""The subcommand protocol of ``shimmy_env.cli``: every subcommand module is listed and has
``register(subparsers)`` (which sets ``func = run``) and ``run(args) -> int``."""

from __future__ import annotations

import argparse
from pathlib import Path

from shimmy_env.cli import build_parser
from shimmy_env.cli.main import SUBCOMMANDS, subcommand_modules

CLI_DIR = Path(__file__).resolve().parents[2] / "shimmy_env" / "cli"


def test_every_subcommand_module_is_listed() -> None:
    # args and executor hold the options the subcommands share; main is the entry point
    files = {p.stem for p in CLI_DIR.glob("*.py")} - {"__init__", "args", "executor", "main"}
    assert files == set(SUBCOMMANDS)


def test_register_sets_run_as_func() -> None:
    for module in subcommand_modules():
        parser = argparse.ArgumentParser()
        sub = parser.add_subparsers(dest="command")
        before = set(sub.choices)
        assert module.register(sub) is None
        (name,) = set(sub.choices) - before
        assert sub.choices[name].get_default("func") is module.run, module.__name__
    sp = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert list(sp._name_parser_map) == ["critical-speed", "simulate", "sweep", "validate", "params",
                                         "evaluate", "train", "lco-branches", "coexistence-map", "study", "tune",
                                         "warmup"]


def test_train_subcommand_uses_the_training_parser(capsys) -> None:
    from shimmy_env.cli import main

    assert main(["train", "--config", "no_such_config"]) == 2
    assert "no_such_config" in capsys.readouterr().err
    assert main(["train"]) == 2  # neither --config nor --resume


def test_warmup_subcommand_runs(capsys) -> None:
    from shimmy_env.cli import main

    assert main(["warmup"]) == 0
    cap = capsys.readouterr()
    assert "shimmy_env" in cap.out + cap.err
