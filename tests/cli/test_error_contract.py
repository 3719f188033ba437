"""The command line's error contract over a corpus of bad inputs (issue #26, item 6).

Every case runs ``shimmy_env.cli.main.main(argv)`` in-process and must

* exit with status 2 (a bad argument),
* write exactly one line to stderr, with no traceback,
* raise no warning (outside pytest a warning is one more line on stderr),
* name the bad option or value (``needle``),

and fail during argument validation, before any work: the whole corpus runs in seconds.
:data:`CATEGORIES` counts the cases per category.
"""

from __future__ import annotations

import warnings
from collections import Counter
from pathlib import Path

import pytest

from shimmy_env.cli.main import main
from shimmy_env.physics import STATE_NAMES

#: Base command lines that pass validation, with {tmp} for the test's folder; a case puts its
#: bad option after them (argparse keeps the last value of a repeated option).
BASE: dict[str, list[str]] = {
    "critical-speed": ["critical-speed"],
    "simulate": ["simulate", "--speed", "100", "--t-end", "2"],
    "sweep": ["sweep", "--speeds", "100", "--t-end", "1", "--out", "{tmp}/sw"],
    "params": ["params"],
    "evaluate": ["evaluate", "--controllers", "passive:50", "--speeds", "100", "--free-play", "1e-3",
                 "--initial-conditions", "1", "--passive-sweep", "50", "--out", "{tmp}/ev"],
    "lco-branches": ["lco-branches", "--out", "{tmp}/lco"],
    "coexistence-map": ["coexistence-map", "--c-sh", "50", "--out", "{tmp}/cm"],
    "validate": ["validate", "--out", "{tmp}/val"],
    "study": ["study", "--config", "ppo", "--seeds", "0", "--out", "{tmp}/st"],
    "tune": ["tune", "--config", "ppo", "--n-trials", "1", "--storage", "{tmp}/tune.log", "--out", "{tmp}/tu"],
    "train": ["train", "--config", "ppo", "--run-dir", "{tmp}/run"],
}

Case = tuple[str, str, list[str], str]  # (category, id, argv, needle)
CASES: list[Case] = []


def add(category: str, name: str, command: str, extra: list[str], needle: str) -> None:
    """A case: ``BASE[command] + extra``."""
    CASES.append((category, f"{category}:{name}", [*BASE[command], *extra], needle))


# ----------------------------------------------------------------------------- plain numbers
#: (command, option) of every option that takes one number.
NUMBER_OPTIONS: list[tuple[str, str]] = [
    ("critical-speed", "--c-sh"), ("critical-speed", "--v-max"),
    ("simulate", "--speed"), ("simulate", "--free-play"), ("simulate", "--c-sh"), ("simulate", "--ic-scale"),
    ("simulate", "--window"), ("simulate", "--dtau"), ("simulate", "--t-end"),
    ("sweep", "--dtau"), ("sweep", "--t-end"),
    ("evaluate", "--t-end"), ("evaluate", "--seed"), ("evaluate", "--control-period"),
    ("evaluate", "--initial-conditions"), ("evaluate", "--max-envs"),
    ("lco-branches", "--c-sh"), ("lco-branches", "--free-play"), ("lco-branches", "--t-end"),
    ("lco-branches", "--amp-cap"),
    ("study", "--n-timesteps"), ("study", "--t-end"),
    ("tune", "--n-trials"), ("tune", "--n-timesteps"), ("tune", "--stages"), ("tune", "--effort-weight"),
    ("tune", "--t-end"), ("tune", "--seed"), ("tune", "--workers"),
]
#: Text that is no plain number (Python's float() / int() take the first and the last).
NOT_NUMBERS = {"underscore": "1_00", "word": "abc", "nan": "nan", "inf": "inf", "fullwidth": "\uff11\uff10"}
for _cmd, _opt in NUMBER_OPTIONS:
    for _name, _text in NOT_NUMBERS.items():
        add("number", f"{_cmd}{_opt}={_name}", _cmd, [_opt, _text], _opt)
for _cmd in ("critical-speed", "simulate", "sweep", "params"):
    add("number", f"{_cmd}--param=underscore", _cmd, ["--param", "K_S=5_0"], "--param")

# ----------------------------------------------------------------------------- lists and ranges
#: (command, option) of every list option (floats: a:b:step; seeds: A:B).
LIST_OPTIONS: list[tuple[str, str]] = [
    ("sweep", "--speeds"), ("sweep", "--free-play"), ("sweep", "--c-sh"),
    ("evaluate", "--speeds"), ("evaluate", "--free-play"), ("evaluate", "--passive-sweep"),
    ("lco-branches", "--speeds"), ("coexistence-map", "--c-sh"),
]
BAD_RANGES = {
    "overflow": "10:1e308:1e-300",  # OverflowError before
    "span-overflow": "-1e308:1e308:1",
    "too-many": "0:1:1e-6",
    "backwards": "20:10:1",
    "step-0": "10:20:0",
    "step-negative": "10:20:-1",
    "no-step": "10:20",
    "four-parts": "10:20:1:2",
    "empty-item": "10,,20",
    "empty": "",
    "underscore": "1_0:20:1",
}
for _cmd, _opt in LIST_OPTIONS:
    for _name, _text in BAD_RANGES.items():
        add("range", f"{_cmd}{_opt}={_name}", _cmd, [f"{_opt}={_text}"], _opt)
BAD_SEEDS = {"too-many": "0:1000000000", "backwards": "5:2", "twice": "0,0", "negative": "-1", "fraction": "1.5",
             "step-0": "0:3:0", "words": "a:b", "underscore": "1_0", "too-big": "4294967296", "empty": ""}
for _name, _text in BAD_SEEDS.items():
    add("range", f"study--seeds={_name}", "study", [f"--seeds={_text}"], "--seeds")

# ----------------------------------------------------------------------------- physical ranges
add("physical", "simulate-speed-1e12", "simulate", ["--speed", "1e12"], "--speed")
add("physical", "simulate-speed-2001", "simulate", ["--speed", "2001"], "--speed")
add("physical", "critical-speed-v-max-1e12", "critical-speed", ["--v-max", "1e12"], "--v-max")
add("physical", "critical-speed-v-max-2001", "critical-speed", ["--v-max", "2001"], "--v-max")
add("physical", "simulate-speed-negative", "simulate", ["--speed=-1"], "--speed")
add("physical", "sweep-speed-1e12", "sweep", ["--speeds", "1e12"], "--speeds")
for _i, _name in enumerate(STATE_NAMES):  # the message names the entry as the physics' layout does
    _x = ["0"] * 5
    _x[_i] = "1e308"
    add("physical", f"simulate-initial-{_name}-1e308", "simulate", ["--initial-state", ",".join(_x)], _name)
    _x[_i] = "-1e4"
    add("physical", f"simulate-initial-{_name}-minus-1e4", "simulate", [f"--initial-state={','.join(_x)}"], _name)
add("physical", "simulate-ic-scale-1e308", "simulate", ["--ic-scale", "1e308"], "--ic-scale")
add("physical", "simulate-ic-scale-1e4", "simulate", ["--ic-scale", "1e4"], "--ic-scale")
add("physical", "evaluate-control-period-0.9", "evaluate", ["--control-period", "0.9"], "--control-period")
add("physical", "evaluate-control-period-0.051", "evaluate", ["--control-period", "0.051"], "--control-period")
add("physical", "evaluate-env-kwargs-control-period-0.9", "evaluate", ["--env-kwargs", '{"control_period_s": 0.9}'],
    "control_period_s")
add("physical", "critical-speed-param-m-huge", "critical-speed", ["--param", "m=1e300"], "NLGParams.m")
add("physical", "lco-branches-c-sh-huge", "lco-branches", ["--c-sh", "1e5"], "--c-sh")
add("physical", "coexistence-map-c-sh-huge", "coexistence-map", ["--c-sh", "1e5"], "--c-sh")
# free play: NLGParams' range [0, 1] rad for simulate and sweep alike (sweep took any value)
for _cmd, _opt in (("simulate", "--free-play"), ("sweep", "--free-play"), ("simulate", "--param"),
                   ("sweep", "--param")):
    for _name, _text in {"1e300": "1e300", "2": "2"}.items():
        _arg = f"theta_fp={_text}" if _opt == "--param" else _text
        add("physical", f"{_cmd}{_opt}-free-play-{_name}", _cmd, [_opt, _arg], "NLGParams.theta_fp")
add("physical", "sweep-free-play-list-one-out", "sweep", ["--free-play", "5e-4,1e-3,5"], "theta_fp = 5.0")
add("physical", "sweep-free-play-range-past-1", "sweep", ["--free-play", "0.5:1.5:0.5"], "theta_fp = 1.5")
# the initial conditions --ic-scales-with-free-play makes (paper IC x theta_fp / 5e-4) within simulate's
add("physical", "sweep-ic-scales-with-free-play-1", "sweep", ["--free-play", "1e-3,1", "--ic-scales-with-free-play"],
    "--ic-scales-with-free-play")
# damper and damping: NLGParams' ranges, through the option or --param
for _cmd in ("simulate", "sweep", "critical-speed"):
    add("physical", f"{_cmd}-c-sh-1e300", _cmd, ["--c-sh", "1e300"], "NLGParams.C_Sh")
    add("physical", f"{_cmd}-param-damping-word", _cmd, ["--param", "damping=stiff"], "damping")
    add("physical", f"{_cmd}-param-Cbar_S-huge", _cmd, ["--param", "Cbar_S=1e300"], "NLGParams.Cbar_S")
add("physical", "lco-branches-free-play-1", "lco-branches", ["--free-play", "1"], "--free-play")
add("physical", "lco-branches-speed-1e12", "lco-branches", ["--speeds", "1e12"], "--speeds")
add("physical", "simulate-dtau-1e300", "simulate", ["--dtau", "1e300"], "dtau")
add("physical", "sweep-dtau-1e300", "sweep", ["--dtau", "1e300"], "dtau")

# ----------------------------------------------------------------------------- work and memory budgets
add("budget", "evaluate-control-period-1e-9", "evaluate", ["--control-period", "1e-9"], "work budget")
add("budget", "simulate-dtau-tiny", "simulate", ["--dtau", "1e-12"], "work budget")
add("budget", "simulate-t-end-huge", "simulate", ["--t-end", "1e9", "--window", "1"], "memory")
add("budget", "study-trials-x-budget", "study", ["--seeds", "0:1999", "--n-timesteps", "6000000"], "env-steps in all")
add("budget", "tune-trials-x-budget", "tune", ["--n-trials", "2000", "--n-timesteps", "6000000"], "env-steps in all")
add("budget", "sweep-t-end-huge", "sweep", ["--t-end", "1e9"], "memory")

# ----------------------------------------------------------------------------- output paths
OUT_COMMANDS = ("sweep", "evaluate", "lco-branches", "coexistence-map", "validate", "study", "tune")
for _cmd in OUT_COMMANDS:
    add("path", f"{_cmd}-out-empty", _cmd, ["--out", ""], "--out")
    add("path", f"{_cmd}-out-blank", _cmd, ["--out", "  "], "--out")
    add("path", f"{_cmd}-out-is-a-file", _cmd, ["--out", "{tmp}/afile"], "--out")
    add("path", f"{_cmd}-out-under-a-file", _cmd, ["--out", "{tmp}/afile/sub"], "--out")
    add("path", f"{_cmd}-out-unwritable", _cmd, ["--out", "/proc/shimmy_env_out"], "--out")
add("path", "simulate-plot-empty", "simulate", ["--plot", ""], "--plot")
add("path", "simulate-plot-directory", "simulate", ["--plot", "{tmp}"], "--plot")
add("path", "tune-storage-directory", "tune", ["--storage", "{tmp}"], "--storage")
add("path", "tune-storage-empty", "tune", ["--storage", ""], "--storage")
add("path", "evaluate-missing-model", "evaluate", ["--controllers", "{tmp}/nope/model.zip"], "does not exist")

# ----------------------------------------------------------------------------- JSON and YAML inputs
DEEP_LIST = "[" * 20000 + "]" * 20000
DEEP_OBJECT = '{"a":' * 20000 + "1" + "}" * 20000
add("json", "env-kwargs-deep-list", "evaluate", ["--env-kwargs", DEEP_LIST], "--env-kwargs")
add("json", "env-kwargs-deep-object", "evaluate", ["--env-kwargs", DEEP_OBJECT], "--env-kwargs")
add("json", "env-kwargs-101-deep", "evaluate", ["--env-kwargs", '{"a":' * 101 + "1" + "}" * 101], "100 deep")
add("json", "env-kwargs-not-an-object", "evaluate", ["--env-kwargs", "[1, 2]"], "--env-kwargs")
add("json", "env-kwargs-malformed", "evaluate", ["--env-kwargs", "{"], "--env-kwargs")
add("json", "env-kwargs-unknown-key", "evaluate", ["--env-kwargs", '{"bogus": 1}'], "bogus")
add("json", "env-kwargs-bad-value", "evaluate", ["--env-kwargs", '{"c_max": -1}'], "c_max")
add("json", "env-kwargs-nan", "evaluate", ["--env-kwargs", '{"c_max": NaN}'], "c_max")
add("json", "env-kwargs-duplicate-key", "evaluate", ["--env-kwargs", '{"c_max": 100, "c_max": 200}'], "twice")
add("json", "env-kwargs-nested-duplicate-key", "evaluate",
    ["--env-kwargs", '{"reward": {"effort": 0.1, "effort": 0.2}}'], "twice")
add("json", "study-set-deep-yaml", "study", ["--set", "learning_rate=" + "[" * 20000], "--set")
add("json", "study-set-malformed-yaml", "study", ["--set", "learning_rate=[1"], "--set")
add("json", "tune-set-deep-yaml", "tune", ["--set", "learning_rate=" + "{a: " * 20000], "--set")

# ----------------------------------------------------------------------------- conflicting options
for _cmd in ("critical-speed", "simulate", "sweep", "params"):
    add("conflict", f"{_cmd}-damping-twice", _cmd, ["--damping", "ratio", "--param", "damping=literal"], "--damping")
    add("conflict", f"{_cmd}-param-twice", _cmd, ["--param", "K_S=5e5", "--param", "K_S=6e5"], "K_S")
for _cmd in ("critical-speed", "simulate"):
    add("conflict", f"{_cmd}-c-sh-twice", _cmd, ["--c-sh", "50", "--param", "C_Sh=60"], "--c-sh")
add("conflict", "sweep-c-sh-twice", "sweep", ["--c-sh", "50,60", "--param", "C_Sh=60"], "--c-sh")
add("conflict", "simulate-free-play-twice", "simulate", ["--free-play", "1e-3", "--param", "theta_fp=2e-3"],
    "--free-play")
add("conflict", "sweep-free-play-twice", "sweep", ["--free-play", "1e-3", "--param", "theta_fp=2e-3"], "--free-play")
add("conflict", "simulate-window-past-t-end", "simulate", ["--window", "5"], "--window")
add("conflict", "tune-workers-without-ray", "tune", ["--workers", "2"], "--workers")

# ----------------------------------------------------------------------------- choices, unknown and missing options
for _cmd in BASE:
    add("usage", f"{_cmd}-unknown-option", _cmd, ["--bogus-option"], "--bogus-option")
for _cmd in ("critical-speed", "simulate", "sweep", "params"):
    add("usage", f"{_cmd}-preset-unknown", _cmd, ["--preset", "bogus"], "--preset")
    add("usage", f"{_cmd}-damping-unknown", _cmd, ["--damping", "bogus"], "--damping")
    add("usage", f"{_cmd}-param-unknown-name", _cmd, ["--param", "bogus=1"], "bogus")
    add("usage", f"{_cmd}-param-no-value", _cmd, ["--param", "K_S"], "--param")
for _cmd in ("sweep", "evaluate", "study", "tune"):
    add("usage", f"{_cmd}-executor-unknown", _cmd, ["--executor", "bogus"], "--executor")
add("usage", "evaluate-grid-unknown", "evaluate", ["--grid", "bogus"], "--grid")
add("usage", "evaluate-env-unknown", "evaluate", ["--env", "CartPole-v1"], "--env")
add("usage", "evaluate-observation-mode-unknown", "evaluate", ["--observation-mode", "pixels"], "--observation-mode")
add("usage", "evaluate-controller-unknown", "evaluate", ["--controllers", "bogus"], "bogus")
add("usage", "evaluate-shards-without-ray", "evaluate", ["--shards", "2"], "--shards")
add("usage", "tune-space-missing", "tune", ["--space", "{tmp}/nope.yaml"], "--space")
add("usage", "study-config-missing", "study", ["--config", "{tmp}/nope.yaml"], "nope.yaml")
add("usage", "tune-config-missing", "tune", ["--config", "{tmp}/nope.yaml"], "nope.yaml")
add("usage", "study-config-name-too-long", "study", ["--config", "a" * 5000 + ".yaml"], "--config")
add("usage", "tune-config-name-too-long", "tune", ["--config", "a" * 5000 + ".yaml"], "--config")
add("usage", "study-config-unknown-name", "study", ["--config", "bogus"], "bogus")
MISSING = {"simulate": ["simulate"], "sweep": ["sweep", "--out", "{tmp}/sw"], "coexistence-map": ["coexistence-map"],
           "lco-branches": ["lco-branches"], "study": ["study", "--config", "ppo"], "tune": ["tune", "--config", "ppo"]}
for _cmd, _argv in MISSING.items():
    CASES.append(("usage", f"usage:{_cmd}-required-missing", _argv, "required"))
CASES.append(("usage", "usage:no-command", [], "required"))
CASES.append(("usage", "usage:unknown-command", ["bogus-command"], "bogus-command"))

#: Cases per category (the issue's closing note gives them).
CATEGORIES: Counter[str] = Counter(c[0] for c in CASES)


def test_corpus_size() -> None:
    assert len(CASES) >= 300, CATEGORIES
    assert len({c[1] for c in CASES}) == len(CASES)  # the ids are unique


def _quiet_as_python() -> None:
    """Warning filters as a plain ``python`` run has them (pytest shows more)."""
    warnings.resetwarnings()
    warnings.simplefilter("default")
    for cat in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
        warnings.simplefilter("ignore", cat)


@pytest.mark.parametrize("argv,needle", [c[2:] for c in CASES], ids=[c[1] for c in CASES])
def test_bad_input_is_one_line_exit_2(argv: list[str], needle: str, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "afile").write_text("x")
    _contract([a.replace("{tmp}", str(tmp_path)) for a in argv], needle, capsys)


# =============================================================================================
# Training budgets and bounded config files (issue #26, item 5): ``train``'s numbers, and bad
# config files written into the test's folder.  Own cases and tests (the corpus above is
# parametrised before this block); the same contract.
# =============================================================================================
#: (id, extra argv after ``train --config ppo --run-dir {tmp}/run``, needle).
TRAIN_CASES: list[tuple[str, list[str], str]] = [
    *((f"train{_opt}={_name}", [_opt, _text], _opt)
      for _opt in ("--n-timesteps", "--seed") for _name, _text in NOT_NUMBERS.items()),
    ("train--n-timesteps=past-limit", ["--n-timesteps", "100000000000"], "--n-timesteps"),
    ("train--n-timesteps=1e308", ["--n-timesteps", "1e308"], "--n-timesteps"),
    ("train--config=name-too-long", ["--config", "a" * 5000 + ".yaml"], "File name too long"),
]


def _bomb_yaml() -> str:
    rows = ["  policy_kwargs:", "    a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    rows += [f"    a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)]
    return "base: ppo\nNLGShimmy-v0:\n" + "\n".join(rows) + "\n"


def _deep_block_yaml(depth: int = 300) -> str:
    return "base: ppo\nNLGShimmy-v0:\n" + "".join("  " * (i + 1) + f"k{i}:\n" for i in range(depth)) + \
        "  " * (depth + 1) + "1\n"


#: (id, config file text, needle): each refused before any env or model is built.
CONFIG_CASES: list[tuple[str, str, str]] = [
    ("n_timesteps-1e308", "base: ppo\nNLGShimmy-v0:\n  n_timesteps: 1.0e+308\n", "n_timesteps"),
    ("n_envs-1e7", "base: ppo\nNLGShimmy-v0:\n  n_envs: 10000000\n", "n_envs"),
    ("n_steps-1e7", "base: ppo\nNLGShimmy-v0:\n  n_steps: 10000000\n  batch_size: 320\n", "n_steps"),
    ("buffer_size-1e10", "base: sac\nNLGShimmy-v0:\n  buffer_size: 10000000000\n", "buffer_size"),
    ("frame_stack-1e9", "base: ppo\nNLGShimmy-v0:\n  frame_stack: 1000000000\n", "frame_stack"),
    ("clip_obs-negative", "base: ppo\nNLGShimmy-v0:\n  normalize: \"{'clip_obs': -5}\"\n", "clip_obs"),
    ("epsilon-0", "base: ppo\nNLGShimmy-v0:\n  normalize: \"{'epsilon': 0.0}\"\n", "epsilon"),
    ("clip_reward-negative", "base: ppo\nNLGShimmy-v0:\n  normalize: \"{'clip_reward': -1.0}\"\n", "clip_reward"),
    ("mr_saturation-denormal", "base: ppo\nNLGShimmy-v0:\n  env_kwargs: {mr_saturation: 5.0e-324}\n", "mr_saturation"),
    ("alias-bomb", _bomb_yaml(), "alias"),
    ("alias", "base: ppo\nNLGShimmy-v0:\n  env_kwargs: &e {}\n  policy_kwargs: *e\n", "alias"),
    ("deep-flow", "base: ppo\nNLGShimmy-v0:\n  env_kwargs: " + "[" * 20000 + "]" * 20000 + "\n", "nested"),
    ("deep-block", _deep_block_yaml(), "nested"),
    ("deep-literal", "base: ppo\nNLGShimmy-v0:\n  policy_kwargs: \"" + "[" * 5000 + "]" * 5000 + "\"\n", "nests"),
    ("too-many-values", "NLGShimmy-v0:\n  x: [" + ", ".join(["1"] * 20000) + "]\n", "values"),
    ("too-large", "base: ppo\n" + "#" * 200_000 + "\n", "bytes"),
]
CATEGORIES.update({"train-number": sum(c[0].startswith(("train--n-timesteps=", "train--seed=")) for c in TRAIN_CASES),
                   "train-config": len(CONFIG_CASES) + 1})


def _contract(argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]) -> None:
    """The corpus's assertions for one command line."""
    with warnings.catch_warnings(record=True) as caught:
        _quiet_as_python()
        code = main(argv)
    captured = capsys.readouterr()
    err = captured.err
    assert "Traceback" not in err, err
    assert len(err.splitlines()) == 1 and err.endswith("\n"), err
    assert code == 2, err
    assert not caught, [str(w.message) for w in caught]
    assert needle in err, err
    assert not captured.out, captured.out  # nothing computed, nothing printed


@pytest.mark.parametrize("extra,needle", [c[1:] for c in TRAIN_CASES], ids=[c[0] for c in TRAIN_CASES])
def test_train_bad_number_is_one_line_exit_2(extra: list[str], needle: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    _contract([a.replace("{tmp}", str(tmp_path)) for a in [*BASE["train"], *extra]], needle, capsys)


@pytest.mark.parametrize("text,needle", [c[1:] for c in CONFIG_CASES], ids=[c[0] for c in CONFIG_CASES])
def test_train_bad_config_is_one_line_exit_2(text: str, needle: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("stable_baselines3")
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    _contract(["train", "--config", str(f), "--run-dir", str(tmp_path / "run")], needle, capsys)
    assert not (tmp_path / "run").exists()  # refused before anything is built


def test_train_config_path_too_long_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _contract(["train", "--config", str(tmp_path / ("b" * 300 + ".yaml"))], "File name too long", capsys)
