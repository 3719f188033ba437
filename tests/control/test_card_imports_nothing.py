"""A model card imports nothing: its ``env_id`` must be one of the package's registered ids.

``gymnasium.make("mod:Env-v0")`` imports ``mod`` first, so a card naming ``"mod:NLGShimmy-v0"``
would run ``mod``'s code on loading the model.  The two routes of issue #26 (a module beside
the model, run from its folder with ``python -m``; an installed module through the console
script) each leave a marker if the module's code runs; both must be refused with one line on
stderr and exit status 2, before anything is imported.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import shimmy_env
from shimmy_env.control import ModelCard, ModelCardError
from shimmy_env.control.model_card import ENV_IDS, check_env_id
from shimmy_env.resources import policy_path

SHIPPED = "ppo_default"
#: What the module the card names does on import: create the marker file.
EVIL_SOURCE = "import pathlib\npathlib.Path({marker!r}).write_text('imported')\n"


def _card_dict(env_id: str) -> dict[str, object]:
    d = json.loads((policy_path(SHIPPED).parent / "model_card.json").read_text())
    d["env_id"] = env_id
    return d


def _crafted_model(folder: Path, env_id: str) -> Path:
    """The shipped policy copied into ``folder`` with a card whose env_id is ``env_id``."""
    src = policy_path(SHIPPED).parent
    folder.mkdir(parents=True, exist_ok=True)
    for f in ("model.zip", "vecnormalize.npz"):
        shutil.copy(src / f, folder / f)
    (folder / "model_card.json").write_text(json.dumps(_card_dict(env_id), indent=2))
    return folder / "model.zip"


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    root = str(Path(shimmy_env.__file__).resolve().parents[1])
    paths = [*extra.pop("PREPEND_PATH", "").split(os.pathsep), root, env.get("PYTHONPATH", "")]
    env["PYTHONPATH"] = os.pathsep.join(p for p in paths if p)
    env.update(OMP_NUM_THREADS="1", MPLBACKEND="Agg", **extra)
    return env


def test_registered_ids_are_the_packages() -> None:
    assert ENV_IDS == (shimmy_env.ENV_ID, shimmy_env.REALISTIC_ENV_ID)
    gym = pytest.importorskip("gymnasium")
    for env_id in ENV_IDS:
        assert env_id in gym.registry
        assert check_env_id(env_id) == env_id


@pytest.mark.parametrize("env_id", ["evilmod_shimmy:NLGShimmy-v0", "this:NLGShimmy-v0", "shimmy_env:NLGShimmy-v0",
                                    "NLGShimmy-v1", "CartPole-v1", "", "nlgshimmy-v0", ":NLGShimmy-v0"])
def test_card_refuses_other_env_ids(env_id: str, tmp_path: Path) -> None:
    with pytest.raises(ModelCardError, match="env_id") as e:
        ModelCard.from_dict(_card_dict(env_id), "crafted card")
    assert "crafted card" in str(e.value)
    p = tmp_path / "model_card.json"
    p.write_text(json.dumps(_card_dict(env_id)))
    with pytest.raises(ModelCardError, match="NLGShimmy-v0"):
        ModelCard.read(p)


def test_card_object_refuses_a_prefixed_env_id() -> None:
    card = ModelCard.from_dict(_card_dict("NLGShimmy-v0"))
    fields = {f: getattr(card, f) for f in card.__dataclass_fields__}
    with pytest.raises(ModelCardError, match="env_id"):
        ModelCard(**{**fields, "env_id": "os:NLGShimmy-v0"})
    assert ModelCard(**{**fields, "env_id": "NLGShimmyRealistic-v0"}).env_id == "NLGShimmyRealistic-v0"


def _assert_refused(proc: subprocess.CompletedProcess[str], marker: Path) -> None:
    assert not marker.exists(), "the module named by the card's env_id was imported"
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "env_id" in lines[0] and "Traceback" not in proc.stderr
    assert "Beautiful is better than ugly" not in proc.stdout + proc.stderr


def test_module_beside_the_model_is_not_imported(tmp_path: Path) -> None:
    """Route 1: ``evilmod_shimmy.py`` in the model's folder, ``python -m shimmy_env evaluate`` run there."""
    folder = tmp_path / "model"
    _crafted_model(folder, "evilmod_shimmy:NLGShimmy-v0")
    marker = tmp_path / "marker_route1"
    (folder / "evilmod_shimmy.py").write_text(EVIL_SOURCE.format(marker=str(marker)))
    proc = subprocess.run([sys.executable, "-m", "shimmy_env", "evaluate", "--controllers", "model.zip",
                           "--speeds", "100", "--free-play", "5e-4", "--initial-conditions", "1", "--t-end", "1.2",
                           "--passive-sweep", "50", "--no-plots", "--no-traces", "--no-progress",
                           "--out", str(tmp_path / "out")],
                          cwd=folder, env=_env(), capture_output=True, text=True, timeout=300)
    _assert_refused(proc, marker)
    assert not (tmp_path / "out" / "summary.json").exists()


def test_installed_module_is_not_imported_by_the_console_script(tmp_path: Path) -> None:
    """Route 2: ``"this:NLGShimmy-v0"`` (an installed module) through the ``shimmy-env`` console
    script; and the same with a module on the path that leaves a marker."""
    script = Path(sys.executable).with_name("shimmy-env")
    if not script.is_file():
        pytest.skip("the shimmy-env console script is not installed beside this interpreter")
    site = tmp_path / "site"
    site.mkdir()
    marker = tmp_path / "marker_route2"
    (site / "evilmod_installed.py").write_text(EVIL_SOURCE.format(marker=str(marker)))
    for env_id in ("this:NLGShimmy-v0", "evilmod_installed:NLGShimmy-v0"):
        folder = tmp_path / env_id.split(":")[0]
        model = _crafted_model(folder, env_id)
        proc = subprocess.run([str(script), "evaluate", "--controllers", str(model), "--speeds", "100",
                               "--free-play", "5e-4", "--initial-conditions", "1", "--t-end", "1.2",
                               "--passive-sweep", "50", "--no-plots", "--no-traces", "--no-progress", "--out",
                               str(tmp_path / "out")],
                              cwd=tmp_path, env=_env(PREPEND_PATH=str(site)), capture_output=True, text=True,
                              timeout=300)
        _assert_refused(proc, marker)
