"""The local executor runs trials in the caller's process and leaves its threads as they were."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numba
import pytest

from shimmy_env.scale.cluster import TASK_ENV, restored_threads, single_thread


def test_restored_threads_undoes_single_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    for k in TASK_ENV:
        monkeypatch.delenv(k, raising=False)
    before = numba.get_num_threads()
    with restored_threads():
        single_thread()  # what a trial / tuning worker does at its start
        assert numba.get_num_threads() == 1
        # the pool runs already: the variable keeps its size (see the next test), the rest is 1
        assert os.environ["NUMBA_NUM_THREADS"] == str(numba.config.NUMBA_NUM_THREADS)
        assert all(os.environ[k] == "1" for k in TASK_ENV if k != "NUMBA_NUM_THREADS")
    assert numba.get_num_threads() == before
    assert not any(k in os.environ for k in TASK_ENV)


def test_restored_threads_restores_on_an_exception(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    with pytest.raises(KeyboardInterrupt), restored_threads():
        single_thread()
        raise KeyboardInterrupt
    assert os.environ["OMP_NUM_THREADS"] == "3"


def test_a_cold_compile_after_single_thread_works() -> None:
    """A local study on a cold numba cache compiles kernels inside a trial, after
    :func:`single_thread`: numba re-reads ``NUMBA_NUM_THREADS`` at every compile and refused
    it ("Cannot set NUMBA_NUM_THREADS to a different value once the threads have been launched")
    once the pool had
    launched with another size. A fresh interpreter (so the pool really is launched with 2) and
    a parallel kernel no cache holds."""
    code = textwrap.dedent("""
        import numba, numpy as np
        from shimmy_env.scale.cluster import restored_threads, single_thread
        numba.get_num_threads()  # launches the pool with NUMBA_NUM_THREADS = 2
        with restored_threads():
            single_thread()
            @numba.njit(parallel=True, cache=False)
            def f(x):
                s = 0.0
                for i in numba.prange(x.size):
                    s += x[i]
                return s
            assert f(np.ones(10)) == 10.0
            assert numba.get_num_threads() == 1
        print("ok")
    """)
    env = {k: v for k, v in os.environ.items() if k not in TASK_ENV}
    env["NUMBA_NUM_THREADS"] = "2"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
