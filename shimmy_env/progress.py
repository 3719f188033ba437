"""Progress output that knows where it goes: a redrawn tqdm bar on a terminal, a few plain
lines anywhere else (a file, a pipe, a CI log), never carriage-return frames into a file.

:func:`progress_bar` is the one place the package makes a progress bar (the evaluation's
bar over control steps, the sweep's over simulated seconds).  Its object has the part of
tqdm's interface they use: ``update(n)``, ``n``, ``total``, ``set_description(text)`` and
``close()``.

Training has its own route: SB3's ``progress_bar`` on a terminal, plain lines otherwise
(:mod:`shimmy_env.train.core`).
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

__all__ = ["PLAIN_LINES", "PlainProgress", "interactive", "progress_bar"]

#: Plain lines a non-terminal progress prints over a whole run (at 25, 50, 75 and 100 %).
PLAIN_LINES = 4


def interactive(stream: IO[str] | Any) -> bool:
    """True when ``stream`` is a terminal (or a notebook's stderr, where tqdm.auto draws a
    widget): a redrawn bar belongs there; False for a file or a pipe."""
    try:
        if stream.isatty():
            return True
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False
    return stream is sys.stderr and "ipykernel" in sys.modules


class PlainProgress:
    """Progress as at most :data:`PLAIN_LINES` whole lines on ``stream``, each
    ``"<desc>: 50 % (1250/2500 <unit>), 3 s"``; nothing else is written.

    Parameters
    ----------
    total : float
        Units in the whole run (> 0).
    desc : str
        Label of the lines (changed by :meth:`set_description`).
    unit : str
        Unit of ``total`` (``"step"``, ``"s simulated"``).
    stream : file
        Where the lines go (default stderr).
    """

    def __init__(self, total: float, desc: str, unit: str = "", stream: IO[str] | None = None) -> None:
        self.total = float(total)
        self.n = 0.0
        self.desc = desc
        self.unit = unit
        self.stream = sys.stderr if stream is None else stream
        self.t0 = time.perf_counter()
        self._next = 1  # the next quarter to report

    def update(self, n: float = 1) -> None:
        """Advance by ``n`` units; print a line at each quarter of ``total`` passed."""
        self.n += float(n)
        if self.total <= 0 or self._next > PLAIN_LINES:
            return
        k = int(PLAIN_LINES * min(self.n, self.total) / self.total + 1e-9)
        if k >= self._next:
            self._next = k + 1
            done = f"{self.n:.4g}/{self.total:.4g}{' ' + self.unit if self.unit else ''}"
            print(f"{self.desc}: {100 * k // PLAIN_LINES} % ({done}), {time.perf_counter() - self.t0:.0f} s",
                  file=self.stream, flush=True)

    def set_description(self, desc: str) -> None:
        """Label of the next lines."""
        self.desc = desc

    def close(self) -> None:
        """Nothing to clear (the lines stay)."""


def progress_bar(total: float, desc: str, unit: str = "it", *, stream: IO[str] | None = None,
                 bar_format: str | None = None) -> Any:
    """A progress bar over ``total`` units on ``stream`` (default stderr): tqdm (``tqdm.auto``,
    ``leave=False``) when the stream is :func:`interactive`, else a :class:`PlainProgress`.

    Parameters
    ----------
    total : float
        Units in the whole run.
    desc : str
        Label.
    unit : str
        Unit of ``total``.
    stream : file, optional
        Default ``sys.stderr`` (looked up at the call).
    bar_format : str, optional
        tqdm's ``bar_format`` on a terminal.
    """
    out = sys.stderr if stream is None else stream
    if not interactive(out):
        return PlainProgress(total, desc, unit, out)
    from tqdm.auto import tqdm

    kw: dict[str, Any] = {} if bar_format is None else {"bar_format": bar_format}
    return tqdm(total=total, desc=desc, unit=unit, file=out, leave=False, **kw)
