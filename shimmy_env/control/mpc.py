"""``mpc_oracle``: a privileged sampling-based model-predictive controller that plans on copies
of the env's own core.

Why: every bound the project had on what a controller could save was inside one law family.
A planner that knows the true state, the free play and the speed, and simulates the very model
the env integrates, gives a reference for how much effort any controller could save at the
evaluation's objective.  It is a reference, not a baseline: no aircraft measures the state or
the free play.

What it knows and does not know: at every replanning step it copies the true state of its envs
(:meth:`~shimmy_env.envs.core.NLGShimmyCore.snapshot`: physics, actuator, free play, V, speed
profile) into a planning core of the env's configuration without the runway track and the
impulse disturbances: it does not know the future track, and plans as if the track stayed
where it is (certainty equivalence; the track's effect so far is in the copied state).

Planning (CEM over C_Sh sequences): each env's plan is a piecewise-constant action sequence of
``horizon`` steps in blocks of ``block`` steps; ``iterations`` rounds of ``samples`` sequences
(the current mean and full damping always among them) are simulated in one batched core of
n_envs * samples rows; the ``samples // 8`` cheapest (at least 2) give the next mean and spread.
The best sequence found is applied for ``replan`` steps, then the plan is redone from the new
true state (warm-started from the old plan, shifted).

Cost of a sequence (the evaluation's objective, per step of the horizon, summed)::

    C_Sh / c_max + w_contact * cost_contact + w_hub * clip(max|hub accel| / limit_g - 1, 0, 1)

with the env's contact cost (``info["cost_contact"]``: the swivel at the stops, the signature
of a contact limit cycle) and the hub-acceleration excess over the planner's own limit
``limit_g``.  A sample that fails pays ``(1 + w_contact + w_hub) * horizon`` more and nothing
after.  The weights (default 10) make a contact step, or a step at twice the limit, cost ten
steps of full damping: the planner damps whenever its horizon shows a contact or a peak it can
avoid, and otherwise uses as little damping as it can.

The limit, default 0.15 g, is below the steady peaks it is meant to reach: the planner prices
the accelerations of the *nominal* model (no future track), and the track's unforeseen forcing
adds to them.

Measured (``studies/mpc_oracle/README.md``: a sweep on 24 episodes of the realistic tuning grid,
the report on 64 episodes of the held-out grid, rules written before the runs): a 100-step
horizon is enough (200 steps cost 8 % more effort; 50 steps, the first default, let one
300-km/h, 1e-2-rad episode reach a 4 g steady peak), but more samples still lowered the effort
at 128, the sweep's largest (0.453 against 0.468 at 64, horizon 50): the claim that more
samples no longer lower it is *not* shown, so its front is an upper bound of what a controller
could reach.  Three iterations lowered the effort 1.4 % at a higher peak.  Held out, the defaults
give effort 0.399 at a 0.316 g steady peak, LCO-free on every episode: 0.82 x the laws' front at
that peak (0.485, ``onoff:threshold=0.02,speed_exponent=2,ref_speed_kmh=150,max_threshold=0.02``
at 0.300 g) and 0.89 x the speed-scheduled ramp
(``ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200``, 0.449 at
0.329 g); the shipped ``ppo_realistic`` is at 0.478 and 0.310 g on the same episodes.  Lower
``limit_g`` trades effort for a lower steady peak (the study's front).

Defaults (the study's choice): ``horizon=100`` steps (0.2 s, four cycles of the ~20 Hz shimmy),
``samples=128``, ``iterations=2``, ``replan=5`` steps, ``block=5`` steps: 128 * 100 * 2 / 5 =
5120 simulated env steps per real step; the time per episode against the ramp law's is
``benchmarks/bench_mpc.py``.

Use: the evaluation attaches it to its vector env (``attach_env(core, rows)``) before the
first step; in a loop of your own, ``ctrl.attach_env(env.unwrapped.core, [0])`` after each
``reset`` (then ``ctrl.predict(obs)`` as any controller).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..envs import layout as lo
from ..envs.core import NLGShimmyCore
from .base import Controller, ControllerConfig

__all__ = ["MPCOracle"]


def _count(name: str, value: Any, lo_: int, hi: int) -> int:
    v = float(value)
    if not (math.isfinite(v) and v == int(v) and lo_ <= v <= hi):
        raise ValueError(f"mpc_oracle {name} = {value!r} must be an integer in [{lo_}, {hi}]")
    return int(v)


class MPCOracle(Controller):
    """Privileged CEM planner on copies of the env's core (see the module docstring).

    Parameters
    ----------
    horizon : int
        Planning horizon [control steps], in [1, 2000].
    samples : int
        Action sequences per env and iteration, in [4, 4096].
    iterations : int
        CEM rounds per plan, in [1, 20].
    replan : int
        Steps a plan is applied before the next one [control steps], in [1, horizon].
    block : int
        Steps per piecewise-constant knot of a sequence [control steps], in [1, horizon].
    w_contact, w_hub : float
        Weights of the contact and hub-acceleration-excess costs per step [-], in [0, 1e6].
    limit_g : float
        Hub acceleration where the planner's excess cost starts [g], in (0, 100].
    seed : int
        Seed of the sampling.
    config : ControllerConfig, optional
        The damper range and codec (from the env; as for every controller).
    """

    kind = "mpc_oracle"
    measures = ()  # it reads the env's state, not the observation (privileged)

    def __init__(self, horizon: float = 100, samples: float = 128, iterations: float = 2, replan: float = 5,
                 block: float = 5, w_contact: float = 10.0, w_hub: float = 10.0, limit_g: float = 0.15,
                 seed: float = 0, config: ControllerConfig | None = None) -> None:
        super().__init__(config)
        self.horizon = _count("horizon", horizon, 1, 2000)
        self.samples = _count("samples", samples, 4, 4096)
        self.iterations = _count("iterations", iterations, 1, 20)
        self.replan = _count("replan", replan, 1, self.horizon)
        self.block = _count("block", block, 1, self.horizon)
        self.seed = _count("seed", seed, 0, 2 ** 31)
        for name, w in (("w_contact", w_contact), ("w_hub", w_hub)):
            if not (math.isfinite(float(w)) and 0.0 <= float(w) <= 1e6):
                raise ValueError(f"mpc_oracle {name} = {w!r} must be in [0, 1e6]")
        self.w_contact, self.w_hub = float(w_contact), float(w_hub)
        if not (math.isfinite(float(limit_g)) and 0.0 < float(limit_g) <= 100.0):
            raise ValueError(f"mpc_oracle limit_g = {limit_g!r} g must be in (0, 100]")
        self.limit_g = float(limit_g)
        self._core: NLGShimmyCore | None = None

    @property
    def spec(self) -> str:
        return (f"mpc_oracle:horizon={self.horizon},samples={self.samples},iterations={self.iterations},"
                f"replan={self.replan},block={self.block},w_contact={self.w_contact:g},w_hub={self.w_hub:g},"
                f"limit_g={self.limit_g:g},seed={self.seed}")

    # ------------------------------------------------------------------ the env it plans on
    def attach_env(self, core: NLGShimmyCore, rows: ArrayLike) -> None:
        """Plan for envs ``rows`` of ``core`` (the env's own batched core, read through
        ``snapshot``); the next :meth:`predict` gets their observations, in this order."""
        self._core = core
        self._rows = np.asarray(rows, dtype=np.intp).reshape(-1)
        n = self._rows.size
        if n == 0 or self._rows.min() < 0 or self._rows.max() >= core.num_envs:
            raise ValueError(f"rows = {rows!r} must be env indices of the core (0 .. {core.num_envs - 1})")
        cfg = core.config
        if self.config.c_max != cfg.c_max or self.config.c_min != cfg.c_min:
            raise ValueError("mpc_oracle was built for another damper range than the env it is attached to")
        # the nominal model: the env's configuration without the runway track and the impulses
        self._plan_core = NLGShimmyCore(n * self.samples, dataclasses.replace(cfg, track_rms_m=0.0,
                                                                             disturbance_rate_hz=0.0))
        self._out = self._plan_core.new_out()
        self._flags = self._plan_core.new_flags()
        self._rng = np.random.default_rng(self.seed)
        self._knots = -(-self.horizon // self.block)
        self._mean = np.zeros((n, self._knots))
        self._plan = np.zeros((n, self.horizon))
        self._age = self.replan  # plan at the first step

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the attached env (Ray workers attach their own)."""
        return {k: v for k, v in self.__dict__.items()
                if k in ("config", "horizon", "samples", "iterations", "replan", "block", "seed", "w_contact",
                         "w_hub", "limit_g")} | {"_core": None}

    # ------------------------------------------------------------------ planning
    def _cost(self, start: Any, actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """Summed cost (n, S) of the action sequences (n, S, knots) from ``start`` (state repeated S times)."""
        core, H = self._plan_core, self.horizon
        n, S, _ = actions.shape
        core.restore(None, start)
        steps = np.repeat(actions.reshape(n * S, -1), self.block, axis=1)[:, :H]
        J = np.zeros(n * S)
        alive = np.ones(n * S, dtype=bool)
        inv_c, inv_lim = 1.0 / self.config.c_max, 1.0 / self.limit_g
        fail_pay = (1.0 + self.w_contact + self.w_hub) * H
        for t in range(H):
            _, out, flags, _ = core.step(np.ascontiguousarray(steps[:, t]), self._out, self._flags)
            hub = np.clip(out[lo.O_ACC_G] * inv_lim - 1.0, 0.0, 1.0)
            c = out[lo.O_C_SH] * inv_c + self.w_contact * out[lo.O_COST_CONTACT] + self.w_hub * hub
            term = flags[lo.F_TERM]
            J += np.where(alive, c + np.where(term, fail_pay, 0.0), 0.0)
            alive &= ~term
        return J.reshape(n, S)

    def _replan(self) -> None:
        assert self._core is not None
        n, S, K = self._rows.size, self.samples, self._knots
        start = self._core.snapshot(self._rows).repeat(S)
        mean, sigma = self._mean.copy(), np.full((n, K), 0.6)
        best_a, best_J = np.zeros((n, K)), np.full(n, np.inf)
        n_elite = max(2, S // 8)
        for _ in range(self.iterations):
            a = np.clip(mean[:, None] + sigma[:, None] * self._rng.standard_normal((n, S, K)), -1.0, 1.0)
            a[:, 0] = np.clip(mean, -1.0, 1.0)
            a[:, 1] = 1.0  # full damping is always a candidate
            J = self._cost(start, a)
            order = np.argsort(J, axis=1, kind="stable")
            i0 = order[:, 0]
            better = J[np.arange(n), i0] < best_J
            best_J = np.where(better, J[np.arange(n), i0], best_J)
            best_a[better] = a[np.arange(n), i0][better]
            elite = np.take_along_axis(a, order[:, :n_elite, None], axis=1)
            mean, sigma = elite.mean(axis=1), np.maximum(elite.std(axis=1), 0.05)
        self._plan = np.repeat(best_a, self.block, axis=1)[:, : self.horizon]
        shifted = np.concatenate([self._plan[:, self.replan:], np.repeat(self._plan[:, -1:], self.replan, axis=1)],
                                 axis=1)
        self._mean = shifted[:, :: self.block][:, :K]
        self._age = 0

    def predict(self, observation: ArrayLike, state: Any = None, episode_start: NDArray[np.bool_] | None = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        """Actions (N, 1) for the N attached envs (their observations are only counted: the
        plan uses their true state)."""
        if self._core is None:
            raise RuntimeError("mpc_oracle plans on the env's own state: call attach_env(env.unwrapped.core, rows) "
                               "after reset (the evaluation does this)")
        o = np.asarray(observation)
        n = 1 if o.ndim == 1 else o.shape[0]
        if n != self._rows.size:
            raise ValueError(f"mpc_oracle is attached to {self._rows.size} envs, got {n} observations")
        if episode_start is not None and np.any(episode_start):
            self._mean[:] = 0.0
            self._age = self.replan
        if self._age >= self.replan:
            self._replan()
        a = self._plan[:, self._age].astype(np.float32)[:, None]
        self._age += 1
        return (a[0] if o.ndim == 1 else a), state
