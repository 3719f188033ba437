"""Bad inputs of issue #26 (item 5) outside training's config: a model card's ``frame_stack``
(1e9 asked ``VecFrameStack`` for 26.1 GiB at load time) and ``python -m agents.evaluate`` on a
garbage zip (a ValueError traceback), both one line and exit 2, in-process."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from agents.evaluate import cli as agents_evaluate
from shimmy_env.cli.main import main
from shimmy_env.control.model_card import ModelCard, ModelCardError
from shimmy_env.limits import MAX_FRAME_STACK
from shimmy_env.resources import policy_dir

POLICY = policy_dir() / "ppo_default"


def _one_line(err: str) -> str:
    assert "Traceback" not in err, err
    assert len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize("value", [1e9, 10**9, MAX_FRAME_STACK + 1])
def test_card_frame_stack_past_the_limit_is_refused(value: float, tmp_path: Path) -> None:
    d = ModelCard(algo="ppo", policy="MlpPolicy", env_id="NLGShimmy-v0").to_dict()
    d["frame_stack"] = value
    bound = rf"card.json: frame_stack = .* must be an integer in \[1, {MAX_FRAME_STACK}\]"
    with pytest.raises(ModelCardError, match=bound):
        ModelCard.from_dict(d, "card.json")
    with pytest.raises(ModelCardError, match="frame_stack"):  # nor written (the writer checks as the reader)
        ModelCard(algo="ppo", policy="MlpPolicy", env_id="NLGShimmy-v0", frame_stack=int(value)).write(
            tmp_path / "card.json")
    assert not (tmp_path / "card.json").exists()
    d["frame_stack"] = MAX_FRAME_STACK
    assert ModelCard.from_dict(d).frame_stack == MAX_FRAME_STACK


def test_evaluate_a_model_whose_card_stacks_1e9_frames(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "model"
    d.mkdir()
    for name in ("model.zip", "model_card.json", "vecnormalize.npz"):
        shutil.copy(POLICY / name, d / name)
    card = json.loads((d / "model_card.json").read_text())
    card["frame_stack"] = 1e9
    (d / "model_card.json").write_text(json.dumps(card))
    code = main(["evaluate", "--controllers", str(d / "model.zip"), "--no-progress", "--out", str(tmp_path / "ev")])
    line = _one_line(capsys.readouterr().err)
    assert code == 2 and "frame_stack" in line, line


def test_agents_evaluate_garbage_zip_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    z = tmp_path / "garbage.zip"
    z.write_bytes(b"\x00garbage, not a zip" * 20)
    code = agents_evaluate([str(z), "--no-baselines", "--no-progress", "--out", str(tmp_path / "ev")])
    line = _one_line(capsys.readouterr().err)
    assert code == 2 and "garbage.zip" in line, line


def test_agents_evaluate_bad_option_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = agents_evaluate(["--speeds", "1_00", "--out", str(tmp_path / "ev")])
    line = _one_line(capsys.readouterr().err)
    assert code == 2 and "--speeds" in line, line
