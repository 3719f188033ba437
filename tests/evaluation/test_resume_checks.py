"""Resume reuses only verified rows: a torn last row, an altered row or rows written without
their chunk record are computed again, and the result equals a clean run's bit for bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shimmy_env.evaluation import EPISODE_COLUMNS, EvalGrid, evaluate
from shimmy_env.evaluation.store import chunks_file

#: Two points where every controller's last column (a cost sum) has several digits; two
#: envs per vector env: one controller per chunk (five chunks: 2 requested + 2 passive + ...).
GRID = EvalGrid(speeds_kmh=(200.0, 280.0), free_plays_rad=(1e-2,), ic_scales=(1.0,), t_end_s=0.3,
                steady_window_s=0.1, passive_sweep=(0.0, 20.0))
CONTROLLERS = ["passive:50", "onoff"]


def _run(out: Path, **kw: object) -> object:
    return evaluate(CONTROLLERS, GRID, out_dir=out, traces=False, max_envs=2, **kw)


def _assert_same(a: object, b: object) -> None:
    ea, eb = a.episodes, b.episodes  # type: ignore[attr-defined]
    assert len(ea) == len(eb)
    for k, t in EPISODE_COLUMNS.items():
        if t is float:
            np.testing.assert_array_equal(ea[k], eb[k], err_msg=k)
        else:
            assert list(ea[k]) == list(eb[k]), k
    assert a.summaries == b.summaries  # type: ignore[attr-defined]


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    out = tmp_path_factory.mktemp("clean")
    return out, _run(out)


def test_torn_last_field_is_recomputed(clean: tuple[Path, object], tmp_path: Path) -> None:
    ref_dir, ref = clean
    _run(tmp_path)
    path = tmp_path / "episodes.csv"
    raw = path.read_bytes()
    assert raw == (ref_dir / "episodes.csv").read_bytes()
    # an interrupted write: the last line cut inside its last field (its column count intact)
    body = raw.rstrip(b"\r\n")
    last_comma = body.rindex(b",")
    field = body[last_comma + 1:]
    torn = body[:last_comma + 1 + max(1, len(field) // 2)]
    assert torn.count(b",") == body.count(b",") and float(torn[last_comma + 1:]) != float(field)
    path.write_bytes(torn)
    res = _run(tmp_path)
    assert set(res.reused) and set(res.reused) != set(ref.specs)  # the torn chunk ran again, the rest not
    _assert_same(res, ref)
    assert path.read_bytes() == raw  # the file too, byte for byte
    assert chunks_file(path).read_text() == chunks_file(ref_dir / "episodes.csv").read_text()


def test_altered_row_and_unrecorded_rows_are_recomputed(clean: tuple[Path, object], tmp_path: Path) -> None:
    ref_dir, ref = clean
    _run(tmp_path)
    path = tmp_path / "episodes.csv"
    raw = path.read_bytes()
    lines = raw.split(b"\r\n")
    # a row of the first chunk altered in place (same length: the other chunks keep their offsets)
    row = lines[1].split(b",")
    j = list(EPISODE_COLUMNS).index("rms_hub_accel_g")
    digit = next(i for i, ch in enumerate(row[j]) if chr(ch) in "123456789")
    cell = bytearray(row[j])
    cell[digit] = ord("9") if cell[digit] != ord("9") else ord("8")
    row[j] = bytes(cell)
    lines[1] = b",".join(row)
    path.write_bytes(b"\r\n".join(lines))
    # and the record of the last chunk lost (the rows were written, the record was not)
    recs = chunks_file(path).read_text().splitlines(keepends=True)
    chunks_file(path).write_text("".join(recs[:-1]))
    res = _run(tmp_path)
    assert len(res.reused) == len(recs) - 2
    _assert_same(res, ref)
    again = _run(tmp_path)  # everything verified now: all reused, nothing appended
    assert set(again.reused) == set(ref.specs)
    _assert_same(again, ref)
    assert sorted(path.read_bytes().split(b"\r\n")) == sorted(raw.split(b"\r\n"))


def test_no_resume_sets_the_file_and_its_records_aside(clean: tuple[Path, object], tmp_path: Path) -> None:
    ref_dir, ref = clean
    _run(tmp_path)
    res = _run(tmp_path, resume=False)
    assert res.reused == ()
    _assert_same(res, ref)
    assert (tmp_path / "episodes.csv.bak").is_file()
    assert (tmp_path / "episodes.csv").read_bytes() == (ref_dir / "episodes.csv").read_bytes()
    assert chunks_file(tmp_path / "episodes.csv").read_text() == chunks_file(ref_dir / "episodes.csv").read_text()
