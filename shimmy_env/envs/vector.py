"""Native Gymnasium vector environment of ``NLGShimmy-v0`` (the batched core, B = num_envs).

``gym.make_vec("NLGShimmy-v0", num_envs=1024, vectorization_mode="vector_entry_point")``
builds :class:`NLGShimmyVectorEnv`: all envs advance in one call of the physics kernel
per step.  Autoreset is ``AutoresetMode.NEXT_STEP`` (as Gymnasium's own vector envs):
the step after an episode ends resets that env, returns its first observation with
reward 0, terminated = truncated = False, and ignores its action.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from ..physics import KMH, NLGParams
from .config import EnvConfig
from .core import CoreState, CoreViews, NLGShimmyCore
from .episodes import RESET_MASK
from .layout import F_TERM, F_TRUNC, INFO_KEYS, REWARD_TERM_KEYS, X_THETA, X_Y

__all__ = ["NLGShimmyVectorEnv"]


class NLGShimmyVectorEnv(CoreViews, VectorEnv[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]):
    """``num_envs`` independent ``NLGShimmy-v0`` episodes stepped together.

    Same model, spaces, reward, options and constructor arguments as
    :class:`~shimmy_env.envs.nlg_env.NLGShimmyEnv` (see its docstring), plus:

    Parameters
    ----------
    num_envs : int
        Number of environments.
    max_episode_steps : int
        Truncation horizon [steps] (``gym.make_vec`` passes the registered 1000).
    render_mode : {None, "rgb_array"}
        Renders env 0.
    **kwargs
        Constructor arguments of the single env.

    Seeding: ``reset(seed=s)`` seeds env i with ``s + i`` (or ``seed[i]`` for a list), so
    env i reproduces a single env reset with seed ``s + i`` under the same actions.
    ``reset(options=...)`` applies the single-env options to every env; the scalar
    options (``speed_kmh``, ``free_play_rad``, ``ic_scale``, ``c_sh_init``) may also be
    arrays of ``num_envs`` values, ``initial_state`` a (num_envs, 5) array, and
    ``reset_mask`` (bool, num_envs) resets only the selected envs.

    Step ``info`` holds arrays of the single env's info keys (``C_Sh``, ..., the costs
    ``cost``, ``cost_contact``, ``cost_hub_accel_excess``, ``reward_terms`` as a dict of
    arrays), each with its Gymnasium ``_key`` mask (all True).  For an env that was autoreset
    in this step the reward terms and the costs are 0.
    ``get_state(rows)`` / ``set_state(state, rows)`` copy and restore envs
    (:class:`~shimmy_env.envs.state.CoreState`; one env's state broadcasts to many rows), and
    the vector env pickles and continues bit-identically, as the single env.
    Attributes ``codec``, ``c_min``, ``c_max``, ``speeds_mps``, ``free_plays_rad``,
    ``states`` and ``c_sh`` mirror the single env's views, per env.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, max_episode_steps: int = 1000, render_mode: str | None = None,
                 config: EnvConfig | None = None, **kwargs: Any) -> None:
        if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer)) \
                or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps = {max_episode_steps!r} must be an integer >= 1")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} must be None or 'rgb_array'")
        self.core = NLGShimmyCore(num_envs, EnvConfig.from_kwargs(config, **kwargs))
        self.num_envs = self.core.num_envs
        self.max_episode_steps = int(max_episode_steps)
        self.core.time_limit = self.max_episode_steps
        self.render_mode = render_mode
        self.single_observation_space = self.core.observation_space
        self.single_action_space = self.core.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._no_done = np.zeros(self.num_envs, dtype=bool)
        self._no_done.flags.writeable = False
        self._prev_done = self._no_done
        self._any_prev_done = False
        self._seeded = False
        self._true = np.ones(self.num_envs, dtype=bool)
        self._true.flags.writeable = False
        self._render_env: Any = None
        self._info_keys = INFO_KEYS
        self._obs_shape = (self.num_envs, self.core.n_obs)
        self._masks = {"_" + k: self._true for k in (*INFO_KEYS, "reward_terms")}
        self._needs_reset = True  # step() before the first reset() raises ResetNeeded

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        core = self.core
        n = self.num_envs
        if seed is not None or not self._seeded:
            if seed is None:
                seeds: list[int | None] = [None] * n
            elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
                seeds = [int(seed) + i for i in range(n)]
            elif isinstance(seed, Sequence) and len(seed) == n:
                seeds = list(seed)
            else:
                raise ValueError(f"seed = {seed!r} must be None, an int or {n} ints")
            core.seed_rows(range(n), seeds)
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
            self._seeded = True
        opts = dict(options) if options else {}
        mask = opts.pop(RESET_MASK, None)
        if mask is None:
            rows = np.arange(n)
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != bool:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},)")
            rows = np.flatnonzero(mask)
        if rows.size:
            core.reset_rows(rows, opts)
            self._needs_reset = self._needs_reset and rows.size < n
        if self._any_prev_done:  # envs reset now need no autoreset any more
            self._prev_done[rows] = False
            self._any_prev_done = bool(self._prev_done.any())
        if self._render_env is not None and 0 in rows:
            self._render_env.reset_history()
            self._render_env.record()
        info: dict[str, Any] = {}
        for k, v in core.reset_info(np.arange(n)).items():
            info[k] = v
            info["_" + k] = self._true
        return core.reset_observations().copy(), info

    def step(self, actions: NDArray[np.float32]) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        core = self.core
        if self._needs_reset:
            raise gym.error.ResetNeeded("NLGShimmyVectorEnv.step() called before reset(): call reset() first")
        obs_flat, out, flags, n_done = core.step(actions)
        obs = obs_flat.reshape(self._obs_shape)
        terminated = flags[F_TERM]
        truncated = flags[F_TRUNC]
        if self._any_prev_done:  # NEXT_STEP autoreset of the envs that ended last step
            rows = np.flatnonzero(self._prev_done)
            obs[rows] = core.reset_rows(rows)
            core.fill_reset_out(rows, out)
            terminated[rows] = False
            truncated[rows] = False
            if self._render_env is not None and rows[0] == 0:
                self._render_env.reset_history()
            n_done = int(np.count_nonzero(terminated | truncated))
        self._any_prev_done = n_done > 0
        self._prev_done = (terminated | truncated) if n_done else self._no_done
        # row views, in the order of layout.OUT_ROWS (an iterator over out is the cheapest way
        # to make them; zip stops at the end of the key tuple without taking another row)
        out_rows = iter(out)
        reward = next(out_rows)  # O_REW
        next(out_rows)  # O_TERM (terminated as float; flags[F_TERM] is returned instead)
        info: dict[str, Any] = dict(zip(self._info_keys, out_rows))
        info.update(self._masks)
        info["reward_terms"] = dict(zip(REWARD_TERM_KEYS, out_rows))
        if self._render_env is not None:
            self._render_env.record()
        return obs, reward, terminated, truncated, info

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """Frame of env 0 (a 1-tuple), in ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            return None
        if self._render_env is None:
            self._render_env = _RenderEnv0(self.core)
            self._render_env.record()
        return (self._render_env.frame(),)

    def close_extras(self, **kwargs: Any) -> None:
        if self._render_env is not None:
            self._render_env.close()
            self._render_env = None

    # ------------------------------------------------------------------ state
    def get_state(self, rows: Sequence[int] | None = None) -> CoreState:
        """A frozen copy of envs ``rows`` (default all): :class:`~shimmy_env.envs.core.CoreState`."""
        return self.core.snapshot(rows)

    def set_state(self, state: CoreState, rows: Sequence[int] | None = None) -> None:
        """Write ``state`` into envs ``rows`` (default all; a state of one env broadcasts to
        every row).  An env whose state ended its episode (failure, or the time limit reached)
        is autoreset by the next step, as it would have been."""
        core = self.core
        core.restore(rows, state)
        r = np.arange(self.num_envs) if rows is None else np.asarray(rows, dtype=np.intp)
        t_lim = core.time_limit
        ended = np.broadcast_to((state.fail >= 0) | ((t_lim > 0) & (state.steps >= t_lim)), r.shape)
        prev = self._prev_done.copy() if self._any_prev_done else np.zeros(self.num_envs, dtype=bool)
        prev[r] = ended
        self._any_prev_done = bool(prev.any())
        self._prev_done = prev if self._any_prev_done else self._no_done
        if r.size == self.num_envs:
            self._needs_reset = False

    def __getstate__(self) -> dict[str, Any]:
        """Pickle support: the core pickles as its configuration and a snapshot; the renderer
        is rebuilt when next needed."""
        return {k: (None if k == "_render_env" else v) for k, v in self.__dict__.items()}

    def __setstate__(self, d: dict[str, Any]) -> None:
        self.__dict__.update(d)

    # ------------------------------------------------------------------ views
    @property
    def speeds_mps(self) -> NDArray[np.float64]:
        """Current forward speed of every env [m/s] (copy)."""
        return self.core.speeds().copy()

    @property
    def free_plays_rad(self) -> NDArray[np.float64]:
        """Free play of every env's episode [rad] (copy)."""
        return self.core.free_plays().copy()

    @property
    def states(self) -> NDArray[np.float64]:
        """Physical states (num_envs, 5) [y, theta, y', theta', Delta] in SI (copy)."""
        return self.core.states().copy()

    @property
    def c_sh(self) -> NDArray[np.float64]:
        """Applied damper coefficients [N m s/rad] (copy)."""
        return self.core.c_applied()

    def params_of(self, i: int) -> NLGParams:
        """NLGParams of env i's current episode."""
        return self.core.params_of(i)

    @property
    def control_period_s(self) -> float:
        """Control period [s]."""
        return self.core.control_period_s


class _RenderEnv0:
    """Rendering of env 0 of a batch (history of its recent steps)."""

    def __init__(self, core: NLGShimmyCore) -> None:
        from collections import deque

        from .nlg_env import _RENDER_HISTORY
        from .render import ShimmyRenderer

        self.core = core
        self.renderer = ShimmyRenderer(c_max=core.c_max)
        self.history: Any = deque(maxlen=_RENDER_HISTORY)

    def reset_history(self) -> None:
        self.history.clear()

    def record(self) -> None:
        c = self.core
        x = c.states()
        self.history.append((float(c.steps[0]) * c.control_period_s, float(x[0, X_Y]), float(x[0, X_THETA]),
                             float(c.c_applied()[0])))

    def frame(self) -> NDArray[np.uint8]:
        c = self.core
        return self.renderer.draw(self.history, theta_fp=float(c.free_plays()[0]), L=c.params_of(0).L,
                                  speed_kmh=float(c.speeds()[0]) / KMH,
                                  time_s=float(c.steps[0]) * c.control_period_s)

    def close(self) -> None:
        self.renderer.close()
