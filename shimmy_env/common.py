"""Helpers shared by the evaluation, the command line and the writers of shimmy_env.

* validators that name the value and its allowed range: :func:`check_real`,
  :func:`check_int`, :func:`check_reals`;
* the strict reading of a number typed on a command line: :func:`plain_number` (plain ASCII,
  no ``_`` digit separators) and :func:`parse_int`, used by every command-line parser
  (``shimmy_env.cli.args`` and ``shimmy_env.train.cli``);
* JSON conversion: :func:`to_jsonable` (numpy scalars and arrays, dataclasses, mappings,
  sequences, non-finite floats -> ``None``), used by every JSON writer of the package;
* constants: :data:`ENV_ID` (the registered environment id).

Plotting style (palette, cell edges, figure saving) lives in :mod:`shimmy_env.plotstyle` so
that this module stays free of matplotlib.  The physics (:mod:`shimmy_env.physics`) does
not import this module.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np

from . import ENV_ID

__all__ = ["ENV_ID", "check_int", "check_real", "check_reals", "parse_int", "plain_number", "to_jsonable"]


def plain_number(text: str) -> bool:
    """True unless ``text`` has what Python's ``float`` / ``int`` take but a number on a
    command line should not: ``_`` digit separators (``1_00``) and non-ASCII characters
    (full-width or other scripts' digits)."""
    return text.isascii() and "_" not in text


def parse_int(text: str) -> int:
    """``text`` as an int (plain ASCII digits with an optional sign, :func:`plain_number`);
    ValueError otherwise."""
    if not plain_number(text):
        raise ValueError(text)
    return int(text)


def _range_text(lo: float | None, hi: float | None, lo_strict: bool, hi_strict: bool) -> str:
    """``in [lo, hi]`` (brackets by strictness) with both bounds, ``> lo`` / ``<= hi`` with one, else ``finite``."""
    if lo is not None and hi is not None:
        return f"in {'(' if lo_strict else '['}{lo:g}, {hi:g}{')' if hi_strict else ']'}"
    if lo is not None:
        return f"{'>' if lo_strict else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_strict else '<='} {hi:g}"
    return "finite"


def check_real(name: str, value: Any, lo: float | None = None, hi: float | None = None, unit: str = "", *,
               lo_strict: bool = False, hi_strict: bool = False) -> float:
    """A real number inside ``[lo, hi]`` (bounds optional, strict on request), as float.

    The one real-number validator of the package (the env config, the evaluation grid, ...).
    A missing bound means finite on that side; an infinite value passes only an explicit
    infinite bound (``hi=math.inf``: "no limit" allowed).  NaN never passes.

    Parameters
    ----------
    name : str
        The value's name for the message (e.g. ``"EvalGrid.t_end_s"``, ``"RewardWeights.cap"``).
    value : object
        The value to check (a Python or numpy real; bools are rejected).
    lo, hi : float, optional
        Bounds (inclusive unless ``lo_strict`` / ``hi_strict``), in ``unit``.
    unit : str
        Unit for the message (e.g. ``"N m s/rad"``).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        ``"<name> = <value> must be a real number"`` for a non-number, or
        ``"<name> = <value> <unit> is out of range: must be in [lo, hi]"`` (``> lo`` / ``<= hi``
        with one bound, ``finite`` with none).
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} = {value!r} must be a real number")
    x = float(value)
    lo_ok = (x > -math.inf) if lo is None else (x > lo if lo_strict else x >= lo)
    hi_ok = (x < math.inf) if hi is None else (x < hi if hi_strict else x <= hi)
    if math.isnan(x) or not (lo_ok and hi_ok):
        rng = _range_text(lo, hi, lo_strict, hi_strict)
        raise ValueError(f"{name} = {value!r} {unit} is out of range: must be {rng}".replace("  ", " "))
    return x


def check_int(name: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """An integer (not a bool) inside ``[lo, hi]`` (bounds optional), as int.

    Raises
    ------
    ValueError
        Naming the value and the allowed range.
    """
    if lo is not None and hi is not None:
        rng = f" in [{lo}, {hi}]"
    elif lo is not None:
        rng = f" >= {lo}"
    elif hi is not None:
        rng = f" <= {hi}"
    else:
        rng = ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ValueError(f"{name} = {value!r} must be an integer{rng}")
    return int(value)


def check_reals(name: str, values: Any, lo: float | None = None, *, lo_strict: bool = False) -> tuple[float, ...]:
    """A non-empty sequence of finite reals, each ``>= lo`` (``> lo`` if ``lo_strict``), as a tuple.

    Raises
    ------
    ValueError
        Naming the sequence and the bad entry.
    """
    try:
        out = tuple(float(v) for v in np.atleast_1d(np.asarray(values, dtype=float)))
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {values!r} must be numbers") from None
    if not out:
        raise ValueError(f"{name} is empty")
    for v in out:
        if not math.isfinite(v) or (lo is not None and (v <= lo if lo_strict else v < lo)):
            cond = "finite" if lo is None else f"{'>' if lo_strict else '>='} {lo:g}"
            raise ValueError(f"{name} has {v!r}: every value must be finite and {cond}"
                             .replace("finite and finite", "finite"))
    return out


def to_jsonable(x: Any) -> Any:
    """A copy of ``x`` that :func:`json.dumps` writes with ``allow_nan=False``.

    Mappings -> dicts with str keys, lists / tuples / numpy arrays -> lists, dataclass
    instances -> dicts of their fields, numpy scalars -> Python scalars, non-finite floats
    (nan, +-inf) -> ``None``, paths -> str; everything else unchanged.
    """
    if isinstance(x, Mapping):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return to_jsonable(x.tolist())
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return to_jsonable(dataclasses.asdict(x))
    if isinstance(x, PurePath):
        return str(x)
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
