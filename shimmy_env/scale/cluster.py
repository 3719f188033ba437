"""Connecting to Ray and the resources of one task (the only place that calls ``ray.init``).

Every scale-out task asks for 1 CPU and runs single-threaded: numba, OpenMP / MKL and
torch are held to one thread (:data:`TASK_ENV` in the task's runtime environment, and
:func:`single_thread` at task start), so ``num_cpus`` tasks fill ``num_cpus`` cores
without oversubscription.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["NODE_RETRIES", "RAY_PIN", "TASK_ENV", "ScaleError", "check_reachable", "cluster_cpus", "ray_session",
           "require_ray", "restored_threads", "single_thread", "task_options"]

#: The Ray release the ``[scale]`` extra pins (tested with 2.60.1).
RAY_PIN = "ray==2.60.*"

#: Environment of every task: one numba / OpenMP / MKL thread.
TASK_ENV: dict[str, str] = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


#: Re-runs of a task whose worker process or node died (a system failure: ``NodeDiedError``,
#: ``WorkerCrashedError``; an exception raised by the task itself is never retried).  For the
#: tasks whose result is a pure function of their inputs (evaluation shards) or that start
#: from a clean folder (study trials).
NODE_RETRIES = 3


class ScaleError(ValueError):
    """Bad scale-out input (no Ray installed, a bad address, a refused storage, ...)."""


def require_ray() -> Any:
    """The ``ray`` module, or :class:`ScaleError` naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise ScaleError("--executor ray needs Ray: pip install 'shimmy-damper-env[scale]' "
                         f"({RAY_PIN})") from None
    return ray


def task_options(num_cpus: float = 1.0, max_retries: int = 0) -> dict[str, Any]:
    """``ray.remote(...).options(**task_options())``: ``num_cpus`` CPUs, :data:`TASK_ENV`.

    Parameters
    ----------
    num_cpus : float
        CPUs of the task.
    max_retries : int
        Re-runs of the task after a system failure (its worker process or node died; Ray
        then schedules it again on a node that is alive).  An exception the task raises
        is never retried (``retry_exceptions`` stays off): it is reported, not repeated.
        0 (default): a lost node fails the task.  Only a task that may run twice safely
        takes retries (:data:`NODE_RETRIES`).

    Returns
    -------
    dict
    """
    if isinstance(max_retries, bool) or not isinstance(max_retries, int) or max_retries < 0:
        raise ValueError(f"max_retries = {max_retries!r}; expected an int >= 0")
    return {"num_cpus": num_cpus, "max_retries": max_retries, "retry_exceptions": False,
            "runtime_env": {"env_vars": dict(TASK_ENV)}}


def single_thread() -> None:
    """Hold numba (and torch, when imported) to one thread in this process (task start).

    ``NUMBA_NUM_THREADS`` is set only while numba's thread pool is not launched yet (a fresh
    worker): numba re-reads its environment at every compile and refuses one once the variable
    disagrees with the pool it launched, so in a process whose pool runs already (the local
    executor's, or a worker that compiled before) a kernel compiled after this call on a cold
    cache would fail. There the pool keeps its size and ``numba.set_num_threads(1)`` limits the
    work to one thread."""
    import sys

    import numba
    from numba.np.ufunc import parallel

    env = dict(TASK_ENV)
    if parallel._is_initialized:
        env["NUMBA_NUM_THREADS"] = str(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    os.environ.update(env)
    numba.set_num_threads(1)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


@contextmanager
def restored_threads() -> Iterator[None]:
    """Run a task's body (which calls :func:`single_thread`) in this process and put the
    process back afterwards: :data:`TASK_ENV`'s variables, numba's and torch's thread counts.

    The local executor runs trials and tuning workers in the caller's process; without this a
    local study would leave the caller's numba pinned to one thread, and numba refuses a later
    compile once ``NUMBA_NUM_THREADS`` disagrees with the threads it launched."""
    import sys

    import numba

    env = {k: os.environ.get(k) for k in TASK_ENV}
    nb = numba.get_num_threads()
    torch = sys.modules.get("torch")
    th = torch.get_num_threads() if torch is not None else None
    try:
        yield
    finally:
        for k, v in env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        numba.set_num_threads(nb)
        torch = sys.modules.get("torch")
        if torch is not None and th is not None:
            torch.set_num_threads(th)


def cluster_cpus() -> int:
    """CPUs of the connected Ray cluster (at least 1)."""
    ray = require_ray()
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """:class:`ScaleError` if nothing accepts a TCP connection at ``HOST:PORT`` within
    ``timeout_s`` [s] (Ray itself would wait for minutes); other forms (``auto``,
    ``ray://...``) are left to Ray."""
    import socket

    host, sep, port = address.rpartition(":")
    if not sep or "://" in address or not port.isdigit():
        return
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as e:
        raise ScaleError(f"--address {address!r}: no Ray head answers there ({e.strerror or e}); start one with "
                         "`ray start --head` or leave --address out for a local Ray") from None


@contextmanager
def ray_session(address: str | None = None, *, num_cpus: int | None = None) -> Iterator[Any]:
    """Ray, connected for the duration of the ``with`` block.

    Parameters
    ----------
    address : str, optional
        ``HOST:PORT`` of a running cluster (``ray start --head``), ``"auto"``, or None: the
        ``RAY_ADDRESS`` environment variable if set, else a new local Ray (all this
        machine's CPUs, or ``num_cpus``).
    num_cpus : int, optional
        CPUs of a new local Ray (ignored when connecting to a cluster).

    Yields
    ------
    module
        ``ray``.  A session already open in this process (``ray.init`` called by the
        caller) is used as is and left open; one opened here is shut down at the end.
    """
    ray = require_ray()
    if ray.is_initialized():
        yield ray
        return
    address = address or os.environ.get("RAY_ADDRESS") or None
    kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": True}
    if address is None:
        kw["num_cpus"] = num_cpus
    else:
        check_reachable(address)
    try:
        ray.init(address=address, **kw)
    except (ConnectionError, ValueError, RuntimeError) as e:
        raise ScaleError(f"--address {address!r}: cannot connect to Ray ({str(e).splitlines()[0]})") from None
    try:
        yield ray
    finally:
        ray.shutdown()
