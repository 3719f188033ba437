"""One episode, one answer (issue #26): an episode's float64 state, infos and evaluation row
do not depend on the batch it runs in (block, slot, thread count, ``--max-envs``).

On-off control is the hard case: it switches the damper on a threshold of theta', so a
last-bit difference of the state changes a switching instant, and the episode diverges from
there (before the drivers agreed, the default evaluation and ``--max-envs 126`` disagreed
in 904 of 1008 rows of a 1008-episode grid).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from shimmy_env.cli.evaluate import main
from shimmy_env.control import make_controller
from shimmy_env.envs.vector import NLGShimmyVectorEnv
from shimmy_env.physics import BLOCK_MIN_BATCH, threads
from shimmy_env.physics.newmark import BK

#: Batch sizes on both sides of a block (BK elements) and of the threaded driver's threshold,
#: with full and partial last blocks.  (Before issue #26 batches below 64 ran a scalar
#: element driver.)
SIZES = sorted({1, BK - 1, BK, BLOCK_MIN_BATCH - 1, BLOCK_MIN_BATCH, 200})
N_STEPS = 400


def _onoff_run(B: int) -> dict[str, Any]:
    """Envs 0..B-1 (env i seeded 1000 + i, whatever B) under the on-off law for N_STEPS steps:
    the float64 states, rewards, info values (reward terms included) and done flags of every
    step, the final accelerations and observations; env axis first."""
    env = NLGShimmyVectorEnv(num_envs=B, max_episode_steps=250)
    ctrl = make_controller("onoff", env)
    obs, _ = env.reset(seed=[1000 + i for i in range(B)])
    steps: list[dict[str, np.ndarray]] = []
    for _ in range(N_STEPS):
        action, _ = ctrl.predict(obs)
        obs, r, term, trunc, info = env.step(action)
        row = {"state": env.core.states().copy(), "reward": r.copy(), "done": term | trunc}
        for k, v in info.items():
            if isinstance(v, np.ndarray) and not k.startswith("_"):
                row["info:" + k] = np.array(v, copy=True)
        for k, v in info.get("reward_terms", {}).items():
            row["term:" + k] = np.array(v, copy=True)
        steps.append(row)
    out = {k: np.stack([s[k] for s in steps], axis=1) for k in steps[0]}
    out["acc"] = env.core.accelerations().copy()
    out["obs"] = obs
    env.close()
    return out


@pytest.fixture
def thread_policy() -> Any:
    yield
    threads.set_num_threads(None)


@pytest.mark.parametrize("n_threads", [None, 1, 2])
def test_onoff_episodes_are_bit_identical_in_every_batch(thread_policy: None, n_threads: int | None) -> None:
    """The float64 state after every step (not only the float32 observations), rewards and
    infos of each env, for batch sizes on both sides of a block and of the threaded driver's
    threshold, and 1, 2 or automatic threads."""
    threads.set_num_threads(n_threads)
    ref = _onoff_run(SIZES[-1])
    assert ref["done"].any()  # episodes end and restart (the autoreset path too)
    assert len([k for k in ref if k.startswith("info:")]) >= 3 and len([k for k in ref if k.startswith("term:")]) >= 3
    assert ref["state"].shape == (SIZES[-1], N_STEPS, 5)
    for B in SIZES[:-1]:
        got = _onoff_run(B)
        assert got.keys() == ref.keys()
        for k, v in got.items():
            np.testing.assert_array_equal(v, ref[k][:B], err_msg=f"{k}, B = {B}, threads {n_threads}")


def _episodes_csv(out: Path, max_envs: int | None) -> str:
    argv = ["evaluate", "--controllers", "onoff,clipped", "--speeds", "80:320:30", "--free-play", "5e-4,2e-3",
            "--passive-sweep", "0,200", "--t-end", "1.5", "--no-plots", "--no-traces", "--no-progress",
            "--out", str(out)]
    if max_envs is not None:
        argv += ["--max-envs", str(max_envs)]
    assert main(argv) == 0
    return (out / "episodes.csv").read_text()


def test_evaluate_gives_the_same_episodes_whatever_max_envs(tmp_path: Path) -> None:
    """``evaluate`` in one vector env and with ``--max-envs`` small enough for partial blocks
    on the calling thread: the same episodes.csv, byte for byte."""
    ref = _episodes_csv(tmp_path / "default", None)
    rows = ref.splitlines()
    assert len(rows) == 1 + 4 * 9 * 2 * 6  # header + (2 controllers + 2 passive) x 9 speeds x 2 free plays x 6 ICs
    assert "onoff" in ref
    for max_envs in (100, 12):
        assert _episodes_csv(tmp_path / f"max{max_envs}", max_envs) == ref, f"--max-envs {max_envs}"
