"""Provenance of evaluation results (issue #15): summary.json names the package version and
a hash of the package source; episodes.csv rows from other code are not reused on resume."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import shimmy_env
from shimmy_env import provenance
from shimmy_env.evaluation import EvalGrid, evaluate, write_outputs
from shimmy_env.evaluation.store import CODE_FILE

GRID = EvalGrid(speeds_kmh=(100,), free_plays_rad=(1e-3,), ic_scales=(1.0,), t_end_s=1.0, passive_sweep=(0.0, 200.0))


def test_code_identity_is_the_version_and_a_cached_source_hash() -> None:
    ident = provenance.code_identity()
    assert ident["package_version"] == shimmy_env.__version__
    assert re.fullmatch(r"[0-9a-f]{16}", ident["code_hash"])
    assert provenance.code_hash() is provenance.code_hash()  # computed once
    assert provenance.code_hash.cache_info().misses == 1


def test_summary_holds_the_code_identity_and_keeps_its_fields(tmp_path: Path) -> None:
    r = evaluate(["passive:50"], GRID, out_dir=tmp_path, traces=False)
    write_outputs(r, tmp_path, plots=False)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["package_version"] == shimmy_env.__version__
    assert summary["code_hash"] == provenance.code_hash()
    for key in ("controllers", "passive_sweep", "grid", "c_min", "c_max", "control_period_s", "t_end_s",
                "n_episodes_per_controller", "elapsed_s", "command"):
        assert key in summary
    assert json.loads((tmp_path / CODE_FILE).read_text()) == provenance.code_identity()


def test_rows_of_other_code_are_not_reused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first = evaluate(["passive:50"], GRID, out_dir=tmp_path, traces=False)
    assert first.reused == ()
    assert "passive:50" in evaluate(["passive:50"], GRID, out_dir=tmp_path, traces=False).reused
    # another version of the package (or edited source): a fresh file, the old one set aside
    other = {"package_version": "0.0.0", "code_hash": "0" * 16}
    monkeypatch.setattr("shimmy_env.evaluation.store.code_identity", lambda: other)
    again = evaluate(["passive:50"], GRID, out_dir=tmp_path, traces=False)
    assert again.reused == ()
    assert (tmp_path / "episodes.csv.bak").is_file()
    assert json.loads((tmp_path / CODE_FILE).read_text()) == other
    # a csv without its code file (written before it existed) is not reused either
    (tmp_path / CODE_FILE).unlink()
    assert evaluate(["passive:50"], GRID, out_dir=tmp_path, traces=False).reused == ()
