"""Storage of the episode table: ``episodes.csv`` (appended per chunk, flushed and fsynced)
and the resume lookup of complete results of the same grid.

The resume identity of a row is (grid id, controller name, spec) and the code that computed
it: ``episodes.code.json`` beside the csv holds :func:`~shimmy_env.provenance.code_identity`
(package version and source hash) of the run that started the file; a csv without it, or
from other code, is set aside (``episodes.csv.bak``) instead of reused."""

from __future__ import annotations

import csv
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

__all__ = ["CODE_FILE", "code_file", "read_episodes_csv", "reusable", "written_by_this_code", "write_csv"]

#: Beside ``episodes.csv``: the code identity of the run that started it.
CODE_FILE = "episodes.code.json"


def code_file(csv_path: Path) -> Path:
    """The code-identity file beside ``csv_path``."""
    return Path(csv_path).with_name(CODE_FILE)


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


def write_csv(path: Path, table: EpisodeTable) -> None:
    """Append ``table`` to ``path`` (header written for a new file), flushed and fsynced."""
    new = not path.exists() or path.stat().st_size == 0
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(list(EPISODE_COLUMNS))
        cols = [table.columns[k] for k in EPISODE_COLUMNS]
        types = list(EPISODE_COLUMNS.values())
        for i in range(len(table)):
            w.writerow([_fmt_cell(c[i], t) for c, t in zip(cols, types)])
        f.flush()
        os.fsync(f.fileno())
    if new:
        code_file(path).write_text(json.dumps(code_identity(), indent=2) + "\n")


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
    body = [r for r in rows[1:] if len(r) == len(header)]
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
    """Complete results of these controllers on this grid already in ``path``."""
    if not path.exists():
        return {}
    try:
        if not written_by_this_code(path):
            raise ValueError(f"{path} was written by other code (or its {CODE_FILE} is missing)")
        old = read_episodes_csv(path)
    except ValueError:
        bak = path.with_suffix(".csv.bak")
        path.replace(bak)  # keep an incompatible file, start a new one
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

