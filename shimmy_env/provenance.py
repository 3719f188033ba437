"""Which code produced a result: the package version and a hash of the package's source.

:func:`code_identity` is recorded in evaluation outputs (``summary.json``) and in the resume
identity of ``episodes.csv`` (:mod:`shimmy_env.evaluation.store`), so that rows computed by a
different version, or by the same version with edited code, are not reused.  The hash covers
every ``.py`` file of the installed package (relative path and bytes), computed once per
process.  Standard library only.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import shimmy_env

__all__ = ["code_hash", "code_identity"]


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 (first 16 hex digits) over the package's ``.py`` files, in path order."""
    root = Path(shimmy_env.__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        rel = p.relative_to(root).as_posix()
        if "__pycache__" in rel:
            continue
        h.update(rel.encode() + b"\0")
        h.update(p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def code_identity() -> dict[str, str]:
    """``{"package_version": ..., "code_hash": ...}`` of the running package."""
    return {"package_version": shimmy_env.__version__, "code_hash": code_hash()}
