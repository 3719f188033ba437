"""Storage of the episode table: ``episodes.csv`` (appended per chunk, flushed and fsynced)
and the resume lookup of complete results of the same grid.

The resume identity of a row is (grid id, controller name, spec) and the code that computed
it: ``episodes.code.json`` beside the csv holds :func:`~shimmy_env.provenance.code_identity`
(package version and source hash) of the run that started the file; a csv without it, or
from other code, is set aside (``episodes.csv.bak``) instead of reused.

Every chunk of rows evaluate appends (``write_csv(..., record=True)``) is recorded in
``episodes.chunks.jsonl`` beside the csv, after the rows are flushed and fsynced: one JSON
line per chunk with its byte range in the csv, its row count and the SHA-256 of those bytes.  Resume reuses only the
rows of chunks whose bytes, row count and checksum match their record; a torn last row (an
interrupted write), an altered row or rows without a record are dropped, the file is rewritten
with the verified chunks alone, and their controllers are computed again."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..provenance import code_identity
from .grid import EvalGrid
from .results import EPISODE_COLUMNS, EpisodeTable

__all__ = ["CHUNKS_SUFFIX", "CODE_FILE", "chunks_file", "code_file", "read_episodes_csv",
           "reusable", "set_aside", "verified_rows", "written_by_this_code", "write_csv"]

#: Beside ``episodes.csv``: the code identity of the run that started it.
CODE_FILE = "episodes.code.json"

#: Beside ``NAME.csv``: ``NAME`` + this, the records of its chunks (byte range, rows, SHA-256).
CHUNKS_SUFFIX = ".chunks.jsonl"


def code_file(csv_path: Path) -> Path:
    """The code-identity file beside ``csv_path``."""
    return Path(csv_path).with_name(CODE_FILE)


def chunks_file(csv_path: Path) -> Path:
    """The chunk records beside ``csv_path`` (``episodes.csv`` -> ``episodes.chunks.jsonl``)."""
    csv_path = Path(csv_path)
    return csv_path.with_name(csv_path.stem + CHUNKS_SUFFIX)


def written_by_this_code(csv_path: Path) -> bool:
    """``csv_path``'s rows were computed by this package version and source (its
    :data:`CODE_FILE` matches :func:`~shimmy_env.provenance.code_identity`)."""
    try:
        return bool(json.loads(code_file(csv_path).read_text()) == code_identity())
    except (OSError, ValueError):
        return False


def _fmt_cell(v: Any, t: type) -> str:
    if t is bool:
        return "1" if bool(v) else "0"
    if t is float:
        x = float(v)
        return "nan" if math.isnan(x) else ("inf" if x == math.inf else ("-inf" if x == -math.inf else repr(x)))
    return str(v)


def _header() -> bytes:
    """The header line of an episode csv."""
    buf = io.StringIO(newline="")
    csv.writer(buf).writerow(list(EPISODE_COLUMNS))
    return buf.getvalue().encode()


def _csv_text(table: EpisodeTable) -> bytes:
    """The csv lines of the rows of ``table``."""
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    cols = [table.columns[k] for k in EPISODE_COLUMNS]
    types = list(EPISODE_COLUMNS.values())
    for i in range(len(table)):
        w.writerow([_fmt_cell(c[i], t) for c, t in zip(cols, types)])
    return buf.getvalue().encode()


def _append_synced(path: Path, data: bytes) -> int:
    """Append ``data`` to ``path``, flushed and fsynced; the offset [bytes] it starts at."""
    with open(path, "ab") as f:
        start = f.seek(0, os.SEEK_END)
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    return start


def _chunk_record(start: int, data: bytes, rows: int) -> dict[str, Any]:
    return {"start": start, "end": start + len(data), "rows": rows, "sha256": hashlib.sha256(data).hexdigest()}


def write_csv(path: Path, table: EpisodeTable, *, record: bool = False) -> None:
    """Append ``table`` to ``path`` (header written for a new file), flushed and fsynced.

    With ``record``, then append the chunk's record (byte range, row count, SHA-256) to
    :func:`chunks_file`, flushed and fsynced too: what resume checks (:func:`verified_rows`)."""
    new = not path.exists() or path.stat().st_size == 0
    path.parent.mkdir(parents=True, exist_ok=True)
    if new and record:
        chunks_file(path).unlink(missing_ok=True)  # records of an earlier file are not this file's
    head = _header() if new else b""
    data = _csv_text(table)
    start = _append_synced(path, head + data) + len(head)
    if new:
        code_file(path).write_text(json.dumps(code_identity(), indent=2) + "\n")
    if record:
        _append_synced(chunks_file(path), (json.dumps(_chunk_record(start, data, len(table))) + "\n").encode())


def set_aside(path: Path) -> None:
    """Move ``path`` to ``path.csv.bak`` (kept, not reused) and drop its chunk records."""
    path.replace(path.with_suffix(".csv.bak"))
    chunks_file(path).unlink(missing_ok=True)


def _records(path: Path) -> list[dict[str, Any]]:
    """The readable chunk records of ``path`` (a torn last record line is skipped)."""
    try:
        text = chunks_file(path).read_text()
    except OSError:
        return []
    out = []
    for line in text.splitlines():
        try:
            r = json.loads(line)
        except ValueError:
            continue
        if isinstance(r, dict) and all(isinstance(r.get(k), int) for k in ("start", "end", "rows")) \
                and isinstance(r.get("sha256"), str):
            out.append(r)
    return out


def _n_rows(data: bytes) -> int:
    """Complete csv rows of ``data`` (-1 unless it ends with a line end)."""
    if data and not data.endswith(b"\n"):
        return -1
    try:
        return len(list(csv.reader(io.StringIO(data.decode(), newline=""))))
    except (UnicodeDecodeError, csv.Error):
        return -1


def verified_rows(path: Path) -> EpisodeTable:
    """The rows of ``path`` in its verified chunks (byte range, row count and SHA-256 as
    recorded, after the header).  If anything else is in the file (a torn or altered chunk,
    rows without a record), the file and its records are rewritten with the verified chunks
    only, so that the next chunk appends after a complete row.

    Raises ValueError for a file with another header (older format)."""
    raw = path.read_bytes()
    head = _header()
    if not raw.startswith(head):
        raise ValueError(f"{path} does not start with the header {list(EPISODE_COLUMNS)}")
    good: list[bytes] = []
    pos = len(head)
    clean = True
    for r in _records(path):
        data = raw[r["start"]:r["end"]]
        ok = (r["start"] >= len(head) and len(data) == r["end"] - r["start"]
              and hashlib.sha256(data).hexdigest() == r["sha256"]
              and _n_rows(data) == r["rows"])
        clean = clean and ok and r["start"] == pos
        if ok:
            good.append(data)
            pos = r["end"]
    clean = clean and pos == len(raw)
    if not clean:  # rewrite: header + the verified chunks, then their records
        tmp = path.with_suffix(".csv.tmp")
        tmp.write_bytes(head + b"".join(good))
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        tmp.replace(path)
        recs: list[str] = []
        start = len(head)
        for data in good:
            recs.append(json.dumps(_chunk_record(start, data, _n_rows(data))) + "\n")
            start += len(data)
        tmp_rec = chunks_file(path).with_suffix(".jsonl.tmp")
        tmp_rec.write_text("".join(recs))
        tmp_rec.replace(chunks_file(path))
    rows = list(csv.reader(io.StringIO(b"".join(good).decode(), newline="")))
    return _table_of(path, rows)


def read_episodes_csv(path: str | Path) -> EpisodeTable:
    """Read an ``episodes.csv`` written by :func:`evaluate` (rows of any grid).

    A file with a different header (older format) raises ValueError; a truncated last
    line (an interrupted write) is skipped.
    """
    path = Path(path)
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return EpisodeTable.concat([])
    header = rows[0]
    if header != list(EPISODE_COLUMNS):
        raise ValueError(f"{path} has columns {header}, expected {list(EPISODE_COLUMNS)}")
    return _table_of(path, [r for r in rows[1:] if len(r) == len(header)])


def _table_of(path: Path, body: list[list[str]]) -> EpisodeTable:
    """The rows ``body`` (lists of cells) of ``path`` as a table; ValueError naming a bad column."""
    if any(len(r) != len(EPISODE_COLUMNS) for r in body):
        raise ValueError(f"{path}: a row without {len(EPISODE_COLUMNS)} columns")
    cols: dict[str, NDArray[Any]] = {}
    for j, (k, t) in enumerate(EPISODE_COLUMNS.items()):
        raw = [r[j] for r in body]
        try:
            if t is bool:
                cols[k] = np.array([s == "1" for s in raw], dtype=bool)
            elif t is int:
                cols[k] = np.array([int(s) for s in raw], dtype=np.int64)
            elif t is float:
                cols[k] = np.array([float(s) for s in raw], dtype=np.float64)
            else:
                cols[k] = np.array(raw, dtype=object)
        except ValueError:
            raise ValueError(f"{path}: bad value in column {k!r}") from None
    return EpisodeTable(cols)


def reusable(path: Path, grid: EvalGrid, names_specs: Mapping[str, str]) -> dict[str, EpisodeTable]:
    """Complete results of these controllers on this grid already in ``path``, from its
    verified chunks only (:func:`verified_rows`)."""
    if not path.exists():
        return {}
    try:
        if not written_by_this_code(path):
            raise ValueError(f"{path} was written by other code (or its {CODE_FILE} is missing)")
        old = verified_rows(path)
    except ValueError:
        set_aside(path)  # keep an incompatible file, start a new one
        return {}
    if not len(old):
        return {}
    gid = grid.grid_id
    out = {}
    for name, spec in names_specs.items():
        m = (old["grid_id"] == gid) & (old["controller"] == name) & (old["spec"] == spec)
        if not m.any():
            continue
        sub = EpisodeTable({k: v[m] for k, v in old.columns.items()})
        # keep the last row of every episode index (a re-run appends)
        ep = sub["episode"]
        last = {int(e): i for i, e in enumerate(ep)}
        if set(last) != set(range(grid.n_points)):
            continue
        idx = np.array([last[e] for e in range(grid.n_points)])
        out[name] = EpisodeTable({k: v[idx] for k, v in sub.columns.items()})
    return out

