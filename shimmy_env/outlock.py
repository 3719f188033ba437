"""One writer per output folder: :func:`output_lock`, taken by ``evaluate``, ``sweep``,
``study`` and ``tune`` (and :func:`shimmy_env.evaluation.evaluate` with an ``out_dir``) on
their output folder before they write.

The lock is an advisory lock of the whole file ``DIR/.shimmy-env.lock`` (``fcntl.flock``;
``msvcrt.locking`` on Windows), which the holder keeps open.  Why a kernel lock, not a file
created with ``O_CREAT | O_EXCL``: the kernel drops the lock when its process ends, however
it ends (``kill -9``, a crash, a lost terminal), so a lock left by a dead process is taken
over at once, with no guess about a PID's liveness (a PID can be reused, by a process on
another host too), and two processes can never both decide that a lock is stale and both
take it.  The file holds the holder's PID, host, command and start time (UTC), for the
message a second writer gets; it is removed when the holder is done.

The lock is re-entrant within a process (a command that locks its folder and then calls
:func:`~shimmy_env.evaluation.evaluate` on it takes it once).
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["LOCK_FILE", "OutputLocked", "output_lock"]

#: The lock file inside a locked output folder.
LOCK_FILE = ".shimmy-env.lock"

#: Folders locked by this process: resolved path -> [open file descriptor, depth].
_HELD: dict[str, list[int]] = {}


class OutputLocked(ValueError):
    """The output folder is being written by another process (the CLI: exit status 2)."""


def _try_lock(fd: int) -> bool:
    """Take the lock of the open file ``fd`` without waiting; False if another holds it."""
    if sys.platform == "win32":  # pragma: no cover - exercised on Windows only
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as e:  # a file system without locks (ENOLCK, EOPNOTSUPP): a runtime failure, exit 1
        raise OSError(e.errno, f"cannot lock the output folder ({e.strerror}): choose an --out on a local "
                               "file system") from None
    return True


def _holder(path: Path) -> dict[str, Any]:
    """The holder's record in the lock file (it writes it right after locking: a few tries)."""
    for _ in range(20):
        try:
            info = json.loads(path.read_text())
            if isinstance(info, dict) and "pid" in info:
                return info
        except (OSError, ValueError):
            pass
        time.sleep(0.01)
    return {}


def _acquire(folder: Path, command: str) -> int:
    """Lock ``folder`` (created if missing); the open descriptor of the lock file."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_FILE
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            if not _try_lock(fd):
                info = _holder(path)
                who = (f"PID {info.get('pid')} on {info.get('host', '?')} ({info.get('command') or '?'}, since "
                       f"{info.get('started', '?')})") if info else "another process"
                raise OutputLocked(f"output folder {str(folder)!r} is being written by {who}; wait for it to "
                                   f"finish or choose another --out (lock file {path})")
            # the file may have been removed by the holder we waited on: lock the file that is there
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(path))
            except FileNotFoundError:
                same = False
            if same:
                break
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)
    record = {"pid": os.getpid(), "host": socket.gethostname(), "command": command,
              "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    data = (json.dumps(record) + "\n").encode()
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, data)
    return fd


@contextlib.contextmanager
def output_lock(folder: str | Path, command: str = "") -> Iterator[Path]:
    """Hold the lock of the output folder ``folder`` (created if missing) inside the block.

    Parameters
    ----------
    folder : str or Path
        The output folder.
    command : str
        What writes there (recorded for the message of a refused writer).

    Yields
    ------
    Path
        The folder.

    Raises
    ------
    OutputLocked
        Another process holds the lock; the message names its PID, host and command.
    """
    folder = Path(folder)
    key = str(folder.resolve())
    held = _HELD.get(key)
    if held is not None:
        held[1] += 1
        try:
            yield folder
        finally:
            held[1] -= 1
        return
    fd = _acquire(folder, command)
    _HELD[key] = [fd, 1]
    try:
        yield folder
    finally:
        del _HELD[key]
        with contextlib.suppress(OSError):
            os.unlink(folder / LOCK_FILE)  # before the unlock: a waiter then re-opens the new file
        os.close(fd)
