"""The physics' thread policy: the one place that decides serial vs threaded drivers.

:func:`shimmy_env.physics.run_windows` and :func:`shimmy_env.physics.bind_windows` ask
:func:`plan` which driver to use for a batch.  The requested thread count comes from,
first to last:

1. :func:`set_num_threads` (``set_num_threads(None)`` forgets it);
2. the environment variable ``SHIMMY_ENV_NUM_THREADS`` (read at import), a positive int;
3. :data:`DEFAULT_NUM_THREADS`.

A request of ``None`` (the default) is automatic: batches of at least
``BLOCK_MIN_BATCH`` elements may run threaded with however many threads numba has (``NUMBA_NUM_THREADS``, all cores by
default), smaller ones serially.  One-shot calls (:func:`run_windows`: ``simulate``,
``sweep``) run threaded; a bound stepper (:func:`bind_windows`: every environment step)
times its threaded driver against the serial one while it runs and uses the faster
(``windows._AdaptiveStep``), because a threaded call waits for its slowest thread: while
another process keeps a core busy, each short parallel region can stall for a scheduler
time slice, and the threaded env step then loses to the serial one (measured by
``benchmarks/bench_contention.py``).  A long one-shot call has no such per-call stall
(each thread's share takes as long as on the shared core), so it stays threaded.

A request of 1 runs everything serially (the block
driver still vectorises over elements, on the calling thread); n > 1 runs the same
batches threaded on ``min(n, NUMBA_NUM_THREADS)`` threads (``numba.set_num_threads``
before each threaded call; numba keeps that setting for the calling thread, so later
numba kernels called from it use it too).  An explicit ``parallel=`` argument of
``run_windows`` still overrides the policy.

To change the default (e.g. serial physics when the caller already runs one process per
core), set :data:`DEFAULT_NUM_THREADS` here, or ``SHIMMY_ENV_NUM_THREADS=1`` in the
environment.  Results do not depend on the thread count (each element's arithmetic is
the same on any thread): the serial and threaded block drivers run the same block
routine, and every call, recorded or not and whatever its size, runs it, so an env's
episode or a ``simulate`` run is bit-identical for any batch size, thread count and
recording (``tests/physics/test_physics_drivers.py``, ``tests/evaluation/test_one_answer.py``).
"""

from __future__ import annotations

import os

import numba

__all__ = ["ENV_VAR", "DEFAULT_NUM_THREADS", "automatic", "set_num_threads", "get_num_threads", "plan"]

#: Environment variable with the physics' thread count (a positive int).
ENV_VAR = "SHIMMY_ENV_NUM_THREADS"
#: Thread count when neither :func:`set_num_threads` nor ``SHIMMY_ENV_NUM_THREADS`` gives
#: one: ``None`` = numba's (threaded from the batch-size thresholds), 1 = always serial.
DEFAULT_NUM_THREADS: int | None = None


def _max_threads() -> int:
    """numba's thread-pool size (``NUMBA_NUM_THREADS``), the most a call can use."""
    return int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]


def _checked(n: object, where: str) -> int:
    """``n`` as an int >= 1, or a ValueError naming ``where``."""
    try:
        v = int(str(n)) if isinstance(n, str) else int(n)  # type: ignore[call-overload]
    except (TypeError, ValueError):
        raise ValueError(f"{where} = {n!r} must be a whole number of threads >= 1") from None
    if (isinstance(n, float) and n != v) or v < 1:
        raise ValueError(f"{where} = {n!r} must be a whole number of threads >= 1")
    return v


def _from_env() -> int | None:
    raw = os.environ.get(ENV_VAR, "").strip()
    return _checked(raw, ENV_VAR) if raw else None


_env: int | None = _from_env()
_explicit: int | None = None


def set_num_threads(n: int | None) -> None:
    """Set the physics' thread count (``None``: back to ``SHIMMY_ENV_NUM_THREADS`` or the default).

    Parameters
    ----------
    n : int or None
        Threads >= 1 for the threaded drivers; 1 runs every batch serially.
    """
    global _explicit
    _explicit = None if n is None else _checked(n, "n")


def _requested() -> int | None:
    if _explicit is not None:
        return _explicit
    return _env if _env is not None else DEFAULT_NUM_THREADS


def automatic() -> bool:
    """No thread count was requested (the default policy): :func:`shimmy_env.physics.bind_windows`
    then times its threaded driver against the serial one and runs the faster."""
    return _requested() is None


def get_num_threads() -> int:
    """Threads a threaded physics call runs on (1: the physics runs serially)."""
    n = _requested()
    if n is None:
        return int(numba.get_num_threads())
    return min(n, _max_threads())


def plan(B: int, min_batch: int) -> tuple[bool, int | None]:
    """Driver choice for a batch of ``B`` elements whose threaded driver pays from ``min_batch``.

    Returns
    -------
    threaded : bool
        Use the threaded driver.
    n_threads : int or None
        Threads to set with ``numba.set_num_threads`` before the call (None: leave numba's).
    """
    n = _requested()
    if n is None:
        return B >= min_batch, None
    if n == 1:
        return False, None
    return B >= min_batch, min(n, _max_threads())
