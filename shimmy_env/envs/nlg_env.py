"""The single Gymnasium environment ``NLGShimmy-v0`` (the batched core with B = 1)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from ..physics import KMH, NLGParams
from .config import EnvConfig
from .core import CoreState, CoreViews, NLGShimmyCore
from .layout import INFO_KEYS, O_REW, O_TERM, OUT_INDEX, REWARD_TERM_KEYS, X_THETA, X_Y

__all__ = ["NLGShimmyEnv"]

_RENDER_HISTORY = 250  # steps of time trace in the rendering (0.5 s at 2 ms)


def _make_info_builder() -> Any:
    """``info`` dict from the flat output row, as one literal (the fastest way to build it)."""
    items = ", ".join(f"{k!r}: v[{OUT_INDEX[k]}]" for k in INFO_KEYS)
    terms = ", ".join(f"{k!r}: v[{OUT_INDEX['term:' + k]}]" for k in REWARD_TERM_KEYS)
    src = f"def _info(v):\n    return {{{items}, 'reward_terms': {{{terms}}}}}\n"
    ns: dict[str, Any] = {}
    exec(src, ns)  # generated from INFO_KEYS / REWARD_TERM_KEYS only
    return ns["_info"]


_info = _make_info_builder()


class NLGShimmyEnv(CoreViews, gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    r"""Semi-active shimmy damper of a nose-wheel landing gear with torsional free play.

    ## Description

    The 3-DOF nose-wheel landing-gear (NLG) model of the paper in
    ``shimmy_env/physics`` (strut lateral bending y, wheel swivel theta with a torsional
    free play of half-width theta_fp, Moreland point-contact tire deflection Delta)
    rolls at forward speed V.  Between about 65 and 265 km/h a free-play gear runs into a
    shimmy limit cycle (two coexist between about 158 and 178 km/h; above the linear
    critical speed it diverges).  The agent sets the coefficient C_Sh of a semi-active
    torsional shimmy damper every control period to keep the wheel quiet with as little
    damping as possible.

    The environment adds no physics: each step holds (V, C_Sh) for one control period
    and advances the Newmark-beta integrator of :mod:`shimmy_env.physics`
    (``bind_windows``) over ``n_sub`` substeps.  The substep is the paper's step ``dtau / omega_s``
    (6.37e-5 s at dtau = 0.01) shortened so that a whole number fills the control
    period: ``n_sub = ceil(control_period_s / (dtau / omega_s))``,
    ``h = control_period_s / n_sub`` (32 substeps of 6.25e-5 s at the 2 ms default).
    The substep is fixed at construction from the constructor's ``params``.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``, mapped affinely to the damper coefficient
    (``shimmy_env.envs.command_of_action``; its inverse ``action_of_command``)::

        C_Sh_cmd = c_min + (clip(a, -1, 1) + 1) / 2 * (c_max - c_min)     [N m s/rad]

    with ``0 <= c_min < c_max`` (default [0, 200]), so the damper can only dissipate.
    Finite out-of-range actions are clipped; a NaN or infinite action raises ValueError.
    The applied coefficient follows the command through an optional first-order lag
    (``actuator_tau_s``: ``C += (1 - exp(-T / tau)) (C_cmd - C)`` per step) and rate
    limit (``rate_limit``: ``|dC| <= rate_limit * T``), and is held over the step.

    ## Observation Space

    ``Box(float32)`` with finite bounds.  Physical channels go through the signed-log map
    of :class:`~shimmy_env.envs.observation.ObservationCodec`::

        s(x) = clip(asinh(x / x0) / asinh(x_max / x0), -1, 1)

    linear below the resolution scale x0 and logarithmic above it, so a swivel angle of
    1e-5 rad (0.22), 1e-3 rad (0.55) and 1e-1 rad (0.88) all stay visible
    (theta0 = 1e-6 rad, theta_max = ``theta_limit_rad``; the other channels use the
    matching scales for a 20 Hz oscillation, see ``codec.scales()``).
    ``env.unwrapped.codec.decode(obs, mode)`` returns the SI values exactly.

    The channels of each mode are defined in ``shimmy_env.envs.layout.OBS_CHANNELS`` (names,
    kinds and sources; the spaces and the codec follow from it).

    ``observation_mode="state"`` (default), 7 entries:

    ====  ============  ================================  ===========================
    idx   name          value                             range
    ====  ============  ================================  ===========================
    0     y             s(y), strut lateral displacement   [-1, 1]
    1     theta         s(theta), swivel angle             [-1, 1]
    2     y_dot         s(y')                              [-1, 1]
    3     theta_dot     s(theta')                          [-1, 1]
    4     Delta         s(Delta), tire deflection          [-1, 1]
    5     V             V / 100 m/s                        [0, max_speed_kmh / 360]
    6     C_Sh          applied C_Sh / c_max               [0, 1]
    ====  ============  ================================  ===========================

    ``observation_mode="sensor"``, 5 entries (partial observability: what an aircraft
    measures): s(hub lateral acceleration y'' + L theta''), s(theta), s(theta'), V / 100,
    C_Sh / c_max, with optional Gaussian noise (``sensor_noise``) on the first three.
    The free play is never observed (wear is not measured on an aircraft).

    ## Rewards

    Per step, from the step's max |theta| and max |hub acceleration| (over all substeps)
    and the applied C_Sh (weights in :class:`~shimmy_env.envs.config.RewardWeights`)::

        rho    = max|theta| / theta_ref,  theta_ref = max(theta_fp, 1e-5 rad)
        osc    = clip((rho - deadband) / (cap - deadband), 0, 1)   (deadband 0.25, cap 3)
        acc    = min(max|hub accel| / (accel_ref_g * g), 1)          (accel_ref_g 1)
        effort = C_Sh / c_max
        exc    = clip(max|hub accel| / (accel_limit_g * g) - 1, 0, accel_excess_cap)
                                                      (accel_limit_g 0.3, accel_excess_cap 1)
        r = -(w_osc * osc + w_acc * acc + w_effort * effort + w_exc * exc)
                                                      (defaults 1, 0.1, 0.2, 0: exc off)

    so ``-(w_osc + w_acc + w_effort + w_exc * accel_excess_cap) <= r <= 0``.  The
    oscillation term is invariant in theta_fp (the response is homogeneous in it) and
    exactly 0 while the wheel stays
    inside a quarter of the free-play gap (the "suppressed" criterion); the acceleration
    term is the ride-quality measure of the paper.  On a physical failure the step also
    pays ``failure_penalty`` (default that bound times ``max(1000 - k, 1)``,
    k = steps taken: failing never pays off).  The hinge ``exc`` (``accel_excess``) prices
    only the hub-acceleration peaks above a ride-quality limit.  Every signed term is in
    ``info["reward_terms"]`` (keys oscillation, acceleration, effort, failure, accel_excess;
    they sum to the reward).

    ## Costs

    Per step, for constrained RL, in the style of Safety-Gymnasium: ``info["cost"]`` is the
    sum of the named terms ``info["cost_<name>"]`` (Safety-Gymnasium's builder puts named
    ``cost_*`` terms into ``info``, and its Gymnasium conversion the total into
    ``info["cost"]``).  Costs never enter the reward.  Each term is in [0, 1] per step, so
    ``0 <= cost <= 2``; the episode cost is their sum over the episode's steps:

    * ``cost_contact = 1.0 if max|theta| > theta_ref else 0.0`` (theta_ref = max(theta_fp,
      1e-5 rad), the reward's reference: the free play itself for every free play of the reset
      range): the swivel left the free play and hit the stops during the step.  An indicator,
      not a normalised excess: a limit cycle's amplitude over theta_fp barely changes with the
      controller (it is set by the gear), while *whether* the wheel reaches the stops is what
      the evaluation's limit-cycle criterion counts (sustained contact), so the episode cost is
      the number of contact steps, comparable to the criterion's contact fraction.
    * ``cost_hub_accel_excess = clip(max|hub accel| / cost_hub_accel_limit_g - 1, 0, 1)``
      (limit default 0.4 g, an ``EnvConfig`` field; see its docstring for the basis): the
      step's hub-acceleration peak above the limit, relative to it.  A graded hinge, so that a
      multiplier sees how far a peak is over the limit; capped at 1 (twice the limit) so that
      one violent step cannot dominate an episode.

    A step that ends in physical failure costs 1 in each term.  The autoreset step of the
    vector env costs 0 (as its reward).

    ## Starting State

    ``reset(seed)`` draws, from the env's generator:

    * forward speed V ~ U(``speed_range_kmh``), default U[10, 300] km/h,
    * free play theta_fp ~ log-U(``free_play_range_rad``), default [5e-4, 1e-2] rad,
    * the paper's initial condition (y' = 0.02 L omega_s, theta' = -0.02 omega_s, the rest
      0) times a random sign and a log-uniform scale in ``ic_scale_range`` (default
      0.05...5), so both coexisting limit cycles are met,

    and starts the damper at C_Sh = c_min.  With ``focus`` (a
    :class:`~shimmy_env.envs.config.ResetFocus`, default off) a fraction of the episodes
    draws speed, free play and IC scale from the focus box instead (a sixth random number
    picks the box), to train on a rare corner such as high speed with a small free play.
    ``options`` may fix any of them:

    * ``speed_kmh`` (float), ``free_play_rad`` (float, 0 = linear model),
      ``ic_scale`` (signed float, replaces scale and sign), ``initial_state``
      (5 floats [y m, theta rad, y' m/s, theta' rad/s, Delta m]), ``c_sh_init``
      (float in [c_min, c_max]),
    * ``params``: an NLGParams, preset name or mapping of field overrides for this
      episode (their ``theta_fp`` and ``C_Sh`` fields are not used: see ``params``),
    * ``speed_profile``: ``"constant"``, ``"takeoff"`` (constant acceleration
      ``profile_accel_mps2``, default 2.5 m/s^2, from the start speed up to the top of
      ``speed_range_kmh``), ``"landing"`` (constant deceleration, default 3 m/s^2, down to
      rest), a callable ``t [s] -> V [km/h]``, or a table ``(times_s, speeds_kmh)``
      (linear interpolation, ends held).  V changes between control steps.
    * ``profile_accel_mps2``: acceleration magnitude of the named profiles.

    Unknown keys and out-of-range values raise ValueError.  ``info`` at reset has the
    episode's ``speed_kmh``, ``free_play_rad``, ``ic_scale`` (NaN with ``initial_state``)
    and ``C_Sh``.

    ## Episode End

    ``terminated`` only on physical failure: |theta| > ``theta_limit_rad`` (default
    0.5 rad, the end of the small-angle range), |y| > ``y_limit_m`` (default
    L * theta_limit_rad = 0.0375 m, a structural limit), or a non-finite state; the
    observation is then the last good state and the step pays the failure penalty.
    ``truncated`` comes from the TimeLimit wrapper: ``max_episode_steps=1000`` (2 s) at
    registration.

    ## Arguments

    ``gym.make("NLGShimmy-v0", **kwargs)``:

    * ``params``: NLGParams, preset name (``shimmy_env.physics.PRESETS``) or mapping of
      field overrides; default the paper's Table 1.  ``params.theta_fp`` is replaced by
      each episode's free play and ``params.C_Sh`` by the action.
    * ``c_min``, ``c_max``: damper range [N m s/rad], default 0, 200.
    * ``control_period_s``: default 2e-3 s; ``dtau``: nondimensional substep bound, 0.01.
    * ``actuator_tau_s``: first-order lag time constant [s], default 0 (ideal);
      ``rate_limit``: max |dC_Sh/dt| [N m s/rad per s], default inf.
    * ``observation_mode``: ``"state"`` or ``"sensor"``; ``sensor_noise``:
      :class:`~shimmy_env.envs.config.SensorNoise` or mapping (``hub_accel_g``,
      ``theta_rad``, ``theta_dot_radps``), default noise-free.
    * ``reward``: :class:`~shimmy_env.envs.config.RewardWeights` or mapping of its fields.
    * ``speed_range_kmh``, ``free_play_range_rad``, ``ic_scale_range``,
      ``random_ic_sign``: the reset distributions (a pair with equal ends fixes a value);
      ``focus``: :class:`~shimmy_env.envs.config.ResetFocus` or mapping (``fraction``,
      ``speed_range_kmh``, ``free_play_range_rad``, ``ic_scale_range``), default off.
    * ``speed_profile``, ``profile_accel_mps2``: default profile of every episode (see
      options); ``profile_steps``: steps tabulated for a profile (later steps hold the
      last value), default 1000.
    * ``max_speed_kmh``: upper speed bound (observation bound), default 400.
    * ``theta_limit_rad``, ``y_limit_m``: failure limits.
    * ``disturbance_rate_hz`` (default 0 = off), ``disturbance_y_dot_mps`` (0.05),
      ``disturbance_theta_dot_radps`` (0.5): random lateral runway disturbances, as
      velocity impulses added to y' and theta' between control steps (Poisson events,
      Gaussian magnitudes with these standard deviations).
    * ``encoder_bits`` (default 0 = not quantised), ``track_rms_m`` (default 0 = no runway
      track), ``track_length_m``: the realistic track's encoder and runway excitation
      (``NLGShimmyRealistic-v0``).
    * ``measurement_delay_steps`` (default 0): the measured observation channels (all but
      C_Sh) are those of that many control steps earlier (at most 10); an episode's first
      steps repeat its reset reading.  Rewards and dynamics do not change.
    * ``mr_saturation`` (default 0 = linear damper): with kappa > 0 the action commands the
      normalised coil current u = (a + 1) / 2, the lag and rate limit act on the current
      (``info["C_Sh_command"]`` is it, in coefficient units) and the applied C_Sh is
      ``c_min + (c_max - c_min) (1 - exp(-kappa u)) / (1 - exp(-kappa))``;
      ``action_for(c_sh)`` and the classical laws command a coefficient through the curve's
      inverse.
    * ``cost_hub_accel_limit_g`` (default 0.4 g): where the ``hub_accel_excess`` cost starts
      (see Costs); it changes no observation or reward.
    * ``render_mode``: ``"rgb_array"`` or ``"human"``.
    * ``config``: an :class:`~shimmy_env.envs.config.EnvConfig` whose values the other
      keywords override (how a variant registration sets its own defaults).

    The keywords besides ``render_mode`` are the fields of
    :class:`~shimmy_env.envs.config.EnvConfig` (SI units and ranges documented there), which
    validates them: a bad value raises ValueError naming it and its range.

    ``env.unwrapped`` exposes ``codec``, ``c_min``, ``c_max``, ``params`` (this
    episode's NLGParams), ``speed_mps``, ``free_play_rad``, ``state`` (SI state
    [y, theta, y', theta', Delta]), ``control_period_s``, ``substep_s``, ``n_sub``.

    Per-step ``info``: ``C_Sh`` (applied), ``C_Sh_command``, ``damper_moment`` (C_Sh
    theta' at the step end, N m), ``damper_power`` (mean dissipated power over the step,
    W, >= 0), ``theta_absmax_rad``, ``theta_absmax_rel``, ``hub_accel_absmax_g``,
    ``speed_kmh``, ``time_s``, ``failed``, ``cost``, ``cost_contact``,
    ``cost_hub_accel_excess`` (see Costs), ``reward_terms``.

    ## State and Pickling

    ``env.unwrapped.get_state()`` returns a frozen copy of the whole env state
    (:class:`~shimmy_env.envs.state.CoreState`: physics, actuator, time, speed profile,
    observation and delay history, runway track and reset generator), and
    ``env.unwrapped.set_state(state)`` continues from it bit for bit (the next steps and the
    next reset); what planning controllers ask of an env.  The env pickles (``pickle``,
    ``cloudpickle``, SB3's ``SubprocVecEnv``) as its configuration and that state, and the
    unpickled env continues bit-identically.

    ## Version History

    * v0: initial release.  (Internal refactors since - EnvConfig, the named layout, the
      removal of the fused large-batch kernel - changed no observation, reward or info.)
      The optional ``accel_excess`` reward term (weight 0 by default) added the key
      ``accel_excess`` (0.0 by default) to ``info["reward_terms"]``; the default
      observations, rewards and dynamics are bit-identical, so the suffix stays.
      The optional reset ``focus`` (off by default) changes no default episode: without it
      the reset draws the same five numbers as before.  The optional
      ``measurement_delay_steps`` (0 by default) leaves the default observations unchanged,
      and the optional ``mr_saturation`` (0 by default) the default damper.  The cost signals
      (``info["cost"]``, ``info["cost_contact"]``, ``info["cost_hub_accel_excess"]``) are new
      info keys only: observations, rewards, dynamics and the other infos are bit-identical.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, config: EnvConfig | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} must be None or one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.core = NLGShimmyCore(1, EnvConfig.from_kwargs(config, **kwargs))
        self.observation_space = self.core.observation_space
        self.action_space = self.core.action_space
        self._out = self.core.new_out()
        self._flags = self.core.new_flags()
        self._out_col = self._out[:, 0]
        self._renderer: Any = None
        self._history: Any = None
        self._needs_reset = True  # step() before the first reset() raises ResetNeeded

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        core = self.core
        core.set_rng(0, self.np_random)
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"options = {options!r} must be a dict")
        obs = core.reset_rows([0], options)[0].copy()
        self._needs_reset = False
        info = {k: float(v[0]) for k, v in core.reset_info([0]).items()}
        if self.render_mode is not None:
            from collections import deque

            self._history = deque(maxlen=_RENDER_HISTORY)
            self._record()
            if self.render_mode == "human":
                self.render()
        return obs, info

    def step(self, action: NDArray[np.float32]) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise gym.error.ResetNeeded("NLGShimmyEnv.step() called before reset(): call reset() first")
        obs, _, _, _ = self.core.step(action, self._out, self._flags)
        v = self._out_col.tolist()
        info = _info(v)
        if self._history is not None:
            self._record()
            if self.render_mode == "human":
                self.render()
        return obs, v[O_REW], v[O_TERM] != 0.0, False, info

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode (use render_mode='rgb_array')")
            return None
        if self._renderer is None:
            from .render import ShimmyRenderer

            self._renderer = ShimmyRenderer(c_max=self.c_max, human=self.render_mode == "human",
                                            fps=self.metadata["render_fps"])
        if self._history is None:
            return self._renderer.draw_empty()
        core = self.core
        frame = self._renderer.draw(
            history=self._history, theta_fp=self.free_play_rad, L=self.params.L,
            speed_kmh=self.speed_mps / KMH, time_s=float(core.steps[0]) * core.control_period_s,
        )
        return None if self.render_mode == "human" else frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ state
    def get_state(self) -> CoreState:
        """A frozen copy of the env's state (:class:`~shimmy_env.envs.core.CoreState`: the
        physics, the actuator, time, the speed profile, the observation and delay history, the
        runway track and the reset generator); :meth:`set_state` continues from it bit for bit.

        Not in it: the configuration, the render history, and the Gymnasium wrappers' state
        (``TimeLimit``'s step count: call it on ``env.unwrapped`` and keep the wrappers' count
        yourself, or pickle the whole wrapped env)."""
        return self.core.snapshot([0])

    def set_state(self, state: CoreState) -> None:
        """Continue from ``state`` (from :meth:`get_state`, of an env of the same observation
        mode and measurement delay, or one env of a vector env's
        ``core.snapshot(rows)``): the next steps, and the next reset without a seed, are
        those that followed the snapshot.  ``np_random`` becomes the restored generator."""
        self.core.restore([0], state)
        self._np_random = self.core.rngs[0]
        self._needs_reset = False

    def __getstate__(self) -> dict[str, Any]:
        """Pickle support: the core pickles as its configuration and a snapshot; the output
        buffers and the renderer are rebuilt on unpickling."""
        d = {k: v for k, v in self.__dict__.items() if k not in ("_out", "_flags", "_out_col", "_renderer")}
        d["_rng_shared"] = self.__dict__.get("_np_random") is self.core.rngs[0]
        return d

    def __setstate__(self, d: dict[str, Any]) -> None:
        d = dict(d)
        shared = d.pop("_rng_shared", False)
        self.__dict__.update(d)
        self._renderer = None
        self._out = self.core.new_out()
        self._flags = self.core.new_flags()
        self._out_col = self._out[:, 0]
        if shared and self._np_random is not None:  # the core draws resets from np_random, as before
            self.core.set_rng(0, self._np_random)

    def _record(self) -> None:
        core = self.core
        x = core.states()[0]
        self._history.append((float(core.steps[0]) * core.control_period_s, float(x[X_Y]), float(x[X_THETA]),
                              self.c_sh))

    # ------------------------------------------------------------------ views
    @property
    def params(self) -> NLGParams:
        """This episode's parameters (``theta_fp`` = the episode's free play)."""
        return self.core.params_of(0)

    @property
    def speed_mps(self) -> float:
        """Current forward speed V [m/s] (held over the last / next step)."""
        return float(self.core.speeds()[0])

    @property
    def free_play_rad(self) -> float:
        """This episode's free play theta_fp [rad] (not observed by the agent)."""
        return float(self.core.free_plays()[0])

    @property
    def state(self) -> NDArray[np.float64]:
        """Physical state [y m, theta rad, y' m/s, theta' rad/s, Delta m] (a copy)."""
        return self.core.states()[0].copy()

    @property
    def c_sh(self) -> float:
        """Applied damper coefficient [N m s/rad]."""
        return float(self.core.c_applied()[0])

    @property
    def control_period_s(self) -> float:
        """Control period T [s]."""
        return self.core.control_period_s

    @property
    def substep_s(self) -> float:
        """Integrator substep h = T / n_sub [s]."""
        return self.core.substep_s

    @property
    def n_sub(self) -> int:
        """Integrator substeps per control step."""
        return self.core.n_sub
