"""Gymnasium environments of shimmy_env.

* :class:`NLGShimmyEnv` - ``gym.make("NLGShimmy-v0")``, one episode.
* :class:`NLGShimmyVectorEnv` - ``gym.make_vec("NLGShimmy-v0", num_envs=N,
  vectorization_mode="vector_entry_point")``, N episodes in one kernel call per step.
* ``shimmy_env.envs.sb3_vec.NLGShimmySB3VecEnv`` - the same batch as a Stable-Baselines3
  ``VecEnv`` (imported lazily: SB3 is optional).
* :class:`NLGShimmyCore` - the batched step logic all three share.
"""

from __future__ import annotations

from typing import Any

from .core import INFO_KEYS, OPTION_KEYS, REWARD_TERM_KEYS, NLGShimmyCore, RewardWeights, SensorNoise
from .nlg_env import NLGShimmyEnv
from .observation import SENSOR_OBS_NAMES, STATE_OBS_NAMES, ObservationCodec
from .vector import NLGShimmyVectorEnv

__all__ = [
    "NLGShimmyEnv",
    "NLGShimmyVectorEnv",
    "NLGShimmySB3VecEnv",
    "NLGShimmyCore",
    "RewardWeights",
    "SensorNoise",
    "ObservationCodec",
    "STATE_OBS_NAMES",
    "SENSOR_OBS_NAMES",
    "INFO_KEYS",
    "REWARD_TERM_KEYS",
    "OPTION_KEYS",
]


def __getattr__(name: str) -> Any:
    if name == "NLGShimmySB3VecEnv":  # needs stable-baselines3 (optional dependency)
        from .sb3_vec import NLGShimmySB3VecEnv

        return NLGShimmySB3VecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
