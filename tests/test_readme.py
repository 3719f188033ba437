"""README.md, the product's front page: its Python runs, its command lines parse, its claims
hold (the generated tables themselves: ``tests/studies/test_blocks.py``)."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _fenced(name: str, lang: str) -> str:
    """The fenced ``lang`` code of the README's ``name`` block."""
    m = re.search(rf"<!-- {name} -->\n```{lang}\n(.*?)```\n<!-- /{name} -->", README.read_text(), re.S)
    assert m, f"README lacks the {name} block"
    return m.group(1)


def test_readme_is_a_front_page() -> None:
    text = README.read_text()
    lines = text.splitlines()
    assert len(lines) <= 200, len(lines)
    # the first screen: what it is, a figure, then install and use
    first = "\n".join(lines[:60])
    assert "![" in first and "make demo" in first and "make test" in first and "pip install" in first
    assert "gym.make" in first and "shimmy-env evaluate" in first and "shimmy-env train" in first
    assert text.index("gym.make") < text.index("## Results")
    for target in re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", text):
        assert (ROOT / target).is_file(), f"README shows a missing image {target}"
    # every repository path it names in backquotes exists
    for path in re.findall(r"`((?:docs|studies|configs|agents|shimmy_env)/[\w./-]+)`", text):
        assert (ROOT / path).exists(), path


def test_readme_shows_the_two_commands_and_ci_calls_the_test_one() -> None:
    text = README.read_text()
    assert "make demo" in text and "make test" in text
    ci = (ROOT / ".ci" / "run").read_text()
    assert re.search(r"^make test\b", ci, re.M)


def test_readme_names_the_makefiles_extras_and_torch_pin() -> None:
    make = (ROOT / "Makefile").read_text()
    extras = re.search(r"^EXTRAS \?= (\S+)$", make, re.M)
    torch = re.search(r"^TORCH_SPEC \?= (\S+)$", make, re.M)
    assert extras and torch
    text = " ".join(README.read_text().split())  # line breaks do not matter
    assert f"`{extras.group(1)}` extras" in text and f"`{torch.group(1)}`" in text
    # the public-index route installs PyTorch's CPU wheel from PyTorch's index
    assert "pip install torch --index-url https://download.pytorch.org/whl/cpu" in text
    for extra in extras.group(1).split(","):
        assert f"`[{extra}]`" in text, extra


def test_readme_python_runs(tmp_path: Path) -> None:
    """The README's Python, as printed, in a fresh interpreter (tiny grid, one PPO rollout)."""
    pytest.importorskip("stable_baselines3")
    code = _fenced("readme-python", "python")
    for name in ("gym.make", "env.step", "make_controller", "ppo_default", "evaluate(", "train("):
        assert name in code, name
    assert len(code.splitlines()) <= 25
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (tmp_path / "runs" / "readme_ppo" / "model.zip").is_file()
    out = res.stdout.strip().splitlines()
    assert 0.0 < float(out[-2]) < 1.0  # the shipped policy's mean effort on the tiny grid


def test_readme_command_lines_parse() -> None:
    """Every ``shimmy-env`` line of the README's command block is a valid command line: the
    parser accepts it, its controllers build and its config loads."""
    from shimmy_env.cli.main import build_parser
    from shimmy_env.control import make_controller

    lines = [ln.split("#")[0].strip() for ln in _fenced("readme-cli", "bash").splitlines() if ln.strip()]
    assert {ln.split()[1] for ln in lines} >= {"evaluate", "train"}
    for line in lines:
        argv = shlex.split(line)
        assert argv[0] == "shimmy-env", line
        args = build_parser().parse_args(argv[1:])
        if argv[1] == "evaluate":
            specs = argv[argv.index("--controllers") + 1].split(",")
            for spec in specs:
                if spec.startswith("ppo"):
                    pytest.importorskip("stable_baselines3")
                make_controller(spec)
        if argv[1] == "train":
            pytest.importorskip("stable_baselines3")
            from shimmy_env.train.config import load

            load(ROOT / args.config if "/" in args.config else args.config)


@pytest.mark.parametrize("page", ["README.md", "docs/pypi.md", "docs/index.md", "docs/scale.md"])
def test_shown_command_lines_parse(page: str) -> None:
    """Every ``shimmy-env`` line of a bash block of the front pages parses (the subcommand and
    its options exist)."""
    from shimmy_env.cli.main import build_parser

    text = (ROOT / page).read_text()
    lines = [ln.split(" #")[0].strip() for block in re.findall(r"```bash\n(.*?)```", text, re.S)
             for ln in block.splitlines() if "shimmy-env " in ln and "<" not in ln]
    assert lines, page
    for line in lines:
        argv = shlex.split(line[line.index("shimmy-env"):])
        build_parser().parse_args(argv[1:])


def test_readme_recommendations_follow_the_results() -> None:
    """v0: the shipped policy meets the seed target (>= 99.5 % of C_max's suppression) held-out
    with less effort than every law; realistic: the recommended law beats every seed of the
    shipped config on effort and on peak (what the README says)."""
    from studies.results import realistic, v0

    rows = v0.read_heldout()
    by = {r["label"]: r for r in rows}
    ship, cmax = by[v0.SHIPPED], by[v0.PASSIVE_MAX]
    missed = int(ship["missed_vs_passive_max"])
    assert int(ship["suppressed"]) + missed == int(cmax["suppressed"]) and missed <= 0.005 * int(cmax["suppressed"])
    laws = [r for r in rows if not r["group"] and not r["label"].startswith(v0.SHIPPED)]  # not a learned policy
    assert laws and all(float(ship["mean_effort"]) < float(r["mean_effort"]) for r in laws)
    best = v0.best_law(rows)
    saving = 1 - float(ship["mean_effort"]) / float(best["mean_effort"])
    text = " ".join(README.read_text().split())
    assert (f"({missed} of {cmax['suppressed']} missed)" if missed
            else "suppresses every episode passive C_max suppresses") in text
    assert f"{round(100 * saving)} % less than the best classical law" in text
    assert f"{round(100 * (1 - float(ship['mean_effort'])))} % less damping than C_max" in text

    rrows = realistic.read_rows()
    rec = next(r for r in rrows if r["label"] == realistic.RECOMMENDED)
    seeds = [r for r in rrows if r["group"] == realistic.SHIPPED_GROUP]
    assert len(seeds) == 3 and float(rec["lco_free_rate"]) == 1.0
    for r in seeds:
        assert float(rec["mean_effort"]) < float(r["mean_effort"])
        assert float(rec["peak_hub_accel_g"]) < float(r["peak_hub_accel_g"])
    assert f"speed-scheduled ramp law** `{realistic.RECOMMENDED}`" in text
