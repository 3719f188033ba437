"""The local executor runs trials in the caller's process and leaves its threads as they were."""

from __future__ import annotations

import os

import numba
import pytest

from shimmy_env.scale.cluster import TASK_ENV, restored_threads, single_thread


def test_restored_threads_undoes_single_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    for k in TASK_ENV:
        monkeypatch.delenv(k, raising=False)
    before = numba.get_num_threads()
    with restored_threads():
        single_thread()  # what a trial / tuning worker does at its start
        assert numba.get_num_threads() == 1 and all(os.environ[k] == "1" for k in TASK_ENV)
    assert numba.get_num_threads() == before
    assert not any(k in os.environ for k in TASK_ENV)


def test_restored_threads_restores_on_an_exception(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    with pytest.raises(KeyboardInterrupt), restored_threads():
        single_thread()
        raise KeyboardInterrupt
    assert os.environ["OMP_NUM_THREADS"] == "3"
