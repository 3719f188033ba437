"""Stable-Baselines3 ``VecEnv`` over the batched ``NLGShimmy-v0`` core.

SB3 cannot take Gymnasium vector envs, so :class:`NLGShimmySB3VecEnv` exposes the same
batch (:class:`~shimmy_env.envs.core.NLGShimmyCore`, one physics call per step) with
SB3's conventions: same-step autoreset, ``dones = terminated | truncated``, and for an
env whose episode just ended ``infos[i]["terminal_observation"]`` (its last
observation) and ``infos[i]["TimeLimit.truncated"]`` (True when the time limit, not a
failure, ended it); the returned observation is then the first of the next episode.

This module imports stable-baselines3 (an optional dependency: ``pip install
shimmy-damper-env[train]``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from .config import EnvConfig
from .core import CoreViews, NLGShimmyCore
from .layout import F_TERM, F_TRUNC, INFO_KEYS, O_INFO, O_REW, O_TERMS, OUT_INDEX, REWARD_TERM_KEYS
from .nlg_env import NLGShimmyEnv

__all__ = ["NLGShimmySB3VecEnv"]

# attributes get_attr returns per env (from the batch arrays) rather than shared
_PER_ENV = {
    "speed_mps": lambda core, i: float(core.speeds()[i]),
    "free_play_rad": lambda core, i: float(core.free_plays()[i]),
    "params": lambda core, i: core.params_of(i),
    "state": lambda core, i: core.states()[i].copy(),
    "c_sh": lambda core, i: float(core.c_applied()[i]),
}


class NLGShimmySB3VecEnv(CoreViews, VecEnv):
    """``num_envs`` ``NLGShimmy-v0`` episodes as an SB3 ``VecEnv``.

    Parameters
    ----------
    num_envs : int
        Number of environments.
    max_episode_steps : int
        Time limit per episode [steps] (default 1000, as the registered env).
    seed : int, optional
        Seed of the first reset (env i gets ``seed + i``); also settable with
        :meth:`seed` before :meth:`reset`, as for any SB3 VecEnv.
    step_info : bool
        Put the single env's per-step info (``C_Sh``, ..., the costs ``cost``,
        ``cost_contact``, ``cost_hub_accel_excess``, ``reward_terms``) into every
        ``infos[i]`` (slower: one dict per env per step).  Default False: ``infos[i]``
        is empty except at episode ends; :meth:`step_values` reads named info values
        of the last step without the dicts.
    **kwargs
        Constructor arguments of :class:`~shimmy_env.envs.nlg_env.NLGShimmyEnv`.

    Notes
    -----
    ``set_options(dict)`` before ``reset()`` applies reset options (per env dicts, or one
    dict for all); they apply to that reset only, as in SB3.  Attributes ``codec``,
    ``c_min``, ``c_max``, ``observation_mode`` are shared; ``get_attr`` also serves the
    per-env ``speed_mps``, ``free_play_rad``, ``params``, ``state``, ``c_sh``, and
    ``env_method`` the env methods that hold for every env, such as
    ``env_method("action_for", 50.0)``.

    The adapter pickles (SB3's ``SubprocVecEnv`` uses cloudpickle) and continues
    bit-identically after unpickling.

    Video: ``metadata["render_fps"]`` is the single env's (50), and a frame is one control
    step, so with the default 2 ms control period a ``VecVideoRecorder`` video plays at 1/10
    of real time. For real time keep every ``round(1 / (render_fps * control_period_s))``-th
    frame (every 10th), or write the frames at ``1 / control_period_s`` frames per second.
    """

    def __init__(self, num_envs: int = 1, max_episode_steps: int = 1000, seed: int | None = None,
                 step_info: bool = False, config: EnvConfig | None = None, **kwargs: Any) -> None:
        if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer)) \
                or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps = {max_episode_steps!r} must be an integer >= 1")
        self.render_mode = kwargs.pop("render_mode", None)
        if self.render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {self.render_mode!r} must be None or 'rgb_array'")
        self.core = NLGShimmyCore(num_envs, EnvConfig.from_kwargs(config, **kwargs))
        self.max_episode_steps = int(max_episode_steps)
        self.core.time_limit = self.max_episode_steps
        self.step_info = bool(step_info)
        self._info_values: NDArray[np.float64] | None = None  # the last step's info rows (step_values)
        self._actions: NDArray[np.float32] | None = None
        self._render_env: Any = None
        super().__init__(self.core.num_envs, self.core.observation_space, self.core.action_space)
        # SB3 sets only render_modes; VecVideoRecorder reads render_fps (else 30): the single env's
        self.metadata = {**self.metadata, "render_fps": NLGShimmyEnv.metadata["render_fps"]}
        if seed is not None:
            self.seed(seed)

    # ------------------------------------------------------------------ SB3 API
    def reset(self) -> NDArray[np.float32]:
        core = self.core
        n = self.num_envs
        if any(s is not None for s in self._seeds) or not hasattr(self, "_seeded"):
            core.seed_rows(range(n), self._seeds)
            self._seeded = True
        if all(not o for o in self._options):
            core.reset_rows(np.arange(n))
        else:
            for i in range(n):
                core.reset_rows([i], self._options[i] or None)
        info = core.reset_info(np.arange(n))
        self.reset_infos = [{k: float(v[i]) for k, v in info.items()} for i in range(n)]
        self._reset_seeds()
        self._reset_options()
        self._was_reset = True
        if self._render_env is not None:
            self._render_env.reset_history()
            self._render_env.record()
        return core.reset_observations().copy()

    def step_async(self, actions: NDArray[np.float32]) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        core = self.core
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        if not getattr(self, "_was_reset", False):
            self._actions = None
            raise RuntimeError("NLGShimmySB3VecEnv.step() called before reset(): call reset() first")
        actions, self._actions = self._actions, None  # a failed step does not keep its actions
        obs_flat, out, flags, n_done = core.step(actions)
        obs = obs_flat.reshape(self.num_envs, core.n_obs)
        terminated = flags[F_TERM]
        truncated = flags[F_TRUNC]
        dones = terminated | truncated
        rewards = out[O_REW].astype(np.float32)
        self._info_values = out[O_INFO:O_TERMS].copy()  # before the resets below touch the core
        n = self.num_envs
        if self.step_info:
            infos = [self._info_of(out, i) for i in range(n)]
        else:
            infos = [{} for _ in range(n)]
        if n_done:
            rows = np.flatnonzero(dones)
            for i in rows.tolist():
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            obs[rows] = core.reset_rows(rows)
            if self._render_env is not None and rows[0] == 0:
                self._render_env.reset_history()
        if self._render_env is not None:
            self._render_env.record()
        return obs, rewards, dones, infos

    def step_values(self, keys: Sequence[str]) -> NDArray[np.float64]:
        """The last step's info values ``keys`` (names of ``layout.INFO_KEYS``, e.g. the costs),
        shape ``(num_envs, len(keys))``: what ``infos[i][key]`` holds with ``step_info=True``,
        without building a dict per env (``step_info`` makes a 32-env step ~5x slower).

        Raises
        ------
        KeyError
            A key that is not an info key.
        RuntimeError
            Before the first step.
        """
        if self._info_values is None:
            raise RuntimeError("step_values() called before a step")
        bad = [k for k in keys if k not in INFO_KEYS]
        if bad:
            raise KeyError(bad[0])
        return self._info_values[[OUT_INDEX[k] - O_INFO for k in keys]].T.copy()

    @staticmethod
    def _info_of(out: NDArray[np.float64], i: int) -> dict[str, Any]:
        v = out[:, i].tolist()
        info: dict[str, Any] = dict(zip(INFO_KEYS, v[O_INFO:O_TERMS]))
        info["reward_terms"] = dict(zip(REWARD_TERM_KEYS, v[O_TERMS:]))
        return info

    def close(self) -> None:
        if self._render_env is not None:
            self._render_env.close()
            self._render_env = None

    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """A frame of env 0 (others None), in ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        if self._render_env is None:
            from .vector import _RenderEnv0

            self._render_env = _RenderEnv0(self.core)
            self._render_env.record()
        return [self._render_env.frame()] + [None] * (self.num_envs - 1)

    def render(self, mode: str | None = None) -> NDArray[np.uint8] | None:
        if (mode or self.render_mode) != "rgb_array":
            return None
        return self.get_images()[0]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = self._indices(indices)
        if attr_name in _PER_ENV:
            return [_PER_ENV[attr_name](self.core, i) for i in idx]
        if hasattr(self.core, attr_name) and attr_name not in ("step", "reset_rows"):
            value = getattr(self.core, attr_name)
        elif attr_name in self.__dict__ or hasattr(type(self), attr_name):
            value = getattr(self, attr_name)
        else:
            raise AttributeError(f"NLGShimmySB3VecEnv envs have no attribute {attr_name!r}")
        return [value for _ in idx]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if indices is not None and list(self._indices(indices)) != list(range(self.num_envs)):
            raise ValueError("attributes of the batched env can only be set for all envs at once")
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def _indices(self, indices: VecEnvIndices) -> Iterable[int]:
        return list(self._get_indices(indices))

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        """Pickle support (SB3's ``SubprocVecEnv`` and cloudpickle): the core pickles as its
        configuration and a snapshot; the renderer is rebuilt when next needed."""
        return {k: (None if k == "_render_env" else v) for k, v in self.__dict__.items()}

    def __setstate__(self, d: dict[str, Any]) -> None:
        self.__dict__.update(d)

    # ------------------------------------------------------------------ views
    @property
    def np_random(self) -> np.random.Generator:
        """Generator of env 0 (for API symmetry; each env has its own)."""
        return self.core.rngs[0] if self.core.rngs else seeding.np_random()[0]
