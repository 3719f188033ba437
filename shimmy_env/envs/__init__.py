"""Gymnasium environments of shimmy_env.

* :class:`NLGShimmyEnv` - ``gym.make("NLGShimmy-v0")``, one episode.
* :class:`NLGShimmyVectorEnv` - ``gym.make_vec("NLGShimmy-v0", num_envs=N,
  vectorization_mode="vector_entry_point")``, N episodes in one kernel call per step.
* ``shimmy_env.envs.sb3_vec.NLGShimmySB3VecEnv`` - the same batch as a Stable-Baselines3
  ``VecEnv`` (imported lazily: SB3 is optional).
* :class:`NLGShimmyCore` - the batched step logic all three share.

Modules: ``config`` (:class:`EnvConfig`, every constructor argument, validated),
``layout`` (names of every row / column the kernels share, the observation channels and
the output rows), ``kernels`` (the numba pre-step, post-step and observation kernels),
``episodes`` (reset sampling), ``profiles`` (speed profiles), ``core``, ``state``
(:class:`CoreState`, the frozen state of envs of the core: snapshot / restore, pickling),
``nlg_env``, ``vector``, ``sb3_vec``, ``render``, ``observation`` (the signed-log codec).
"""

from __future__ import annotations

from typing import Any

from .config import SPEED_PROFILES, THETA_REF_FLOOR, EnvConfig, ResetFocus, RewardWeights, SensorNoise, resolve_params
from .core import NLGShimmyCore
from .episodes import OPTION_KEYS
from .kernels import action_of_command, command_of_action
from .layout import INFO_KEYS, OBS_CHANNELS, OUT_ROWS, REWARD_TERM_KEYS, SENSOR_OBS_NAMES, STATE_OBS_NAMES
from .nlg_env import NLGShimmyEnv
from .observation import ObservationCodec
from .state import CoreState
from .vector import NLGShimmyVectorEnv

__all__ = [
    "NLGShimmyEnv",
    "NLGShimmyVectorEnv",
    "NLGShimmySB3VecEnv",
    "NLGShimmyCore",
    "CoreState",
    "EnvConfig",
    "RewardWeights",
    "SensorNoise",
    "ResetFocus",
    "ObservationCodec",
    "STATE_OBS_NAMES",
    "SENSOR_OBS_NAMES",
    "OBS_CHANNELS",
    "INFO_KEYS",
    "REWARD_TERM_KEYS",
    "OUT_ROWS",
    "OPTION_KEYS",
    "SPEED_PROFILES",
    "THETA_REF_FLOOR",
    "resolve_params",
    "command_of_action",
    "action_of_command",
]


def __getattr__(name: str) -> Any:
    if name == "NLGShimmySB3VecEnv":  # needs stable-baselines3 (optional dependency)
        from .sb3_vec import NLGShimmySB3VecEnv

        return NLGShimmySB3VecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
