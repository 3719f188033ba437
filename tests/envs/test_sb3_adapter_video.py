"""The SB3 adapter as a video source and for env methods (issue #15): render metadata like the
single env's, ``env_method`` / ``get_attr`` reaching the env API."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from shimmy_env.envs import NLGShimmyEnv  # noqa: E402
from shimmy_env.envs.sb3_vec import NLGShimmySB3VecEnv  # noqa: E402


def test_render_metadata_matches_the_single_env() -> None:
    venv = NLGShimmySB3VecEnv(num_envs=2, render_mode="rgb_array")
    assert venv.metadata["render_fps"] == NLGShimmyEnv.metadata["render_fps"] == 50
    assert "rgb_array" in venv.metadata["render_modes"]
    venv.reset()
    venv.step(np.zeros((2, 1), np.float32))
    frame = venv.render()
    assert frame is not None and frame.dtype == np.uint8 and frame.ndim == 3


def test_env_method_and_get_attr_reach_the_env_api() -> None:
    venv = NLGShimmySB3VecEnv(num_envs=3, c_min=20.0, c_max=120.0)
    acts = venv.env_method("action_for", 70.0)
    single = NLGShimmyEnv(c_min=20.0, c_max=120.0).action_for(70.0)
    assert len(acts) == 3 and all(np.array_equal(a, single) for a in acts)
    assert venv.env_method("action_for", 500.0, indices=[1])[0][0] == np.float32(1.0)  # clipped to c_max
    assert venv.get_attr("c_max") == [120.0] * 3
    venv.reset()
    assert len(venv.get_attr("speed_mps", indices=[0, 2])) == 2
    with pytest.raises(ValueError, match="finite"):
        venv.env_method("action_for", float("nan"))
