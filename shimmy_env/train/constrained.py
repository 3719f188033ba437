"""Constrained RL with Lagrange multipliers: the config's ``shimmy_env.constrained`` block.

A config such as::

    shimmy_env:
      constrained:
        costs:                       # per-step cost rates of the env's info (layout.COST_KEYS)
          cost_contact: {limit: 2.0e-3}
          cost_hub_accel_excess: {limit: 1.0e-4}
        lr_lambda: 5.0               # multiplier step per unit of rate excess, per rollout
        lambda_init: 1.0             # every multiplier's start value
        lambda_max: 100.0            # the multipliers' upper bound

makes :func:`~shimmy_env.train.train` (on-policy algorithms: ``ppo``, ``ppo_lstm``)

* wrap the training env in :class:`~shimmy_env.train.lagrangian.LagrangianVecEnv` (above
  VecMonitor, so the episode returns it logs stay the env's own reward; under VecNormalize):
  the policy is trained on ``reward' = reward - sum_k lambda_k * cost_k``, each ``cost_k`` the
  step's ``info[cost_k]`` (the env docstring's Costs: per step in [0, 1], never in the env's
  reward);
* after each rollout (:class:`~shimmy_env.train.lagrangian.LagrangeCallback`) update every
  multiplier by projected gradient ascent on the Lagrangian, ``lambda_k <- clip(lambda_k +
  lr_lambda * (J_k - limit_k), 0, lambda_max)``, where ``J_k`` is the cost rate: the mean of
  ``cost_k`` per env-step over the last ``ceil(max_episode_steps / n_steps)`` rollouts, every
  env's last episode's worth of steps (the mean episode cost per step; one rollout alone would
  swing with the initial transients, which the batched envs' synchronised episodes put all
  into one rollout in that many);
* log ``constrained/lambda_<k>``, ``constrained/rate_<k>`` and ``constrained/limit_<k>`` (the
  SB3 logger: TensorBoard), append them to ``constrained.csv`` of the run directory, keep them
  in the model (the attribute :data:`STATE_ATTR`, a JSON mapping of the multipliers and the
  window's cost sums, saved in ``model.zip`` and in every checkpoint, so a resumed run
  continues them) and record the last ones in ``meta.json`` (:func:`meta_record`).

The limits are rates (cost per step, the episode cost divided by its steps), so they do not
depend on the episode length.  The evaluation does not change: the trained policy is a plain
SB3 model of the env's observations (the multipliers only price its training reward), and
the validation env's wrapper keeps its multipliers at 0 (its ``eval/mean_reward`` is the env's
reward).

This module holds the settings and the update rule and imports neither stable-baselines3 nor
torch (the config check needs it); the wrapper and the callback are
:mod:`shimmy_env.train.lagrangian`'s.

Why plain gradient ascent, not a PID-Lagrangian (Stooke et al. 2020): it is the method of
PPO-Lagrangian in Safety Gym (Ray et al. 2019), with one step size and no gains to tune; the
PID's proportional and derivative gains damp the multipliers' overshoot, but choosing them is
a tuning of its own, and the studies here choose among at most a few variants fixed before the
runs.  The bound ``lambda_max`` limits the overshoot instead.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shimmy_env.common import check_real
from shimmy_env.envs.layout import COST_KEYS

__all__ = ["COST_NAMES", "CSV_FILE", "STATE_ATTR", "ConstrainedSettings", "CostLimit", "meta_record",
           "parse_constrained", "update_lambdas"]

#: Costs a multiplier can price: the env's total ``cost`` or its named terms (not both).
COST_NAMES = ("cost", *COST_KEYS)
#: Largest limit of each cost [per step]: the total is in [0, 2], each term in [0, 1].
_MAX_RATE = {"cost": float(len(COST_KEYS)), **{k: 1.0 for k in COST_KEYS}}
#: The model attribute holding the multipliers (saved by SB3 in ``model.zip`` as plain JSON).
STATE_ATTR = "constrained_state"
#: The run directory's history of the updates (one row per rollout).
CSV_FILE = "constrained.csv"
_KEYS = ("costs", "lr_lambda", "lambda_init", "lambda_max")


@dataclass(frozen=True)
class CostLimit:
    """The limit of one cost.

    Attributes
    ----------
    limit : float
        Largest allowed rate of the cost [per step], in [0, 1] for a term (``cost_contact``:
        the fraction of steps in contact), [0, 2] for the total ``cost``.
    """

    limit: float

    def __post_init__(self) -> None:
        check_real("limit", self.limit, 0.0, max(_MAX_RATE.values()), "per step")


@dataclass(frozen=True)
class ConstrainedSettings:
    """The ``shimmy_env.constrained`` block of a config.

    Attributes
    ----------
    costs : dict of str to CostLimit
        The priced costs (keys of :data:`COST_NAMES`) and their limits; at least one.
    lr_lambda : float
        Step size of the multipliers' gradient ascent [per unit of rate excess, per rollout], > 0.
    lambda_init : float
        Start value of every multiplier [reward per unit of cost], in [0, ``lambda_max``].
    lambda_max : float
        Upper bound of the multipliers [reward per unit of cost], > 0.
    """

    costs: dict[str, CostLimit] = field(default_factory=dict)
    lr_lambda: float = 1.0
    lambda_init: float = 0.0
    lambda_max: float = 100.0

    def __post_init__(self) -> None:
        if not self.costs:
            raise ValueError("costs must name at least one cost")
        for k, c in self.costs.items():
            if k not in COST_NAMES:
                raise ValueError(f"unknown cost {k!r}; allowed: {list(COST_NAMES)}")
            if not isinstance(c, CostLimit):
                raise ValueError(f"costs.{k} must be a CostLimit")
            check_real(f"costs.{k}.limit", c.limit, 0.0, _MAX_RATE[k], "per step")
        if "cost" in self.costs and len(self.costs) > 1:
            raise ValueError("costs: 'cost' is the sum of the terms; price it or its terms, not both")
        check_real("lr_lambda", self.lr_lambda, 0.0, None, "per unit of rate", lo_strict=True)
        check_real("lambda_max", self.lambda_max, 0.0, None, "per unit of cost", lo_strict=True)
        check_real("lambda_init", self.lambda_init, 0.0, self.lambda_max, "per unit of cost")

    @property
    def names(self) -> tuple[str, ...]:
        """The priced costs, in the config's order."""
        return tuple(self.costs)

    @property
    def limits(self) -> NDArray[np.float64]:
        """Their limits [per step], in :attr:`names`' order."""
        return np.array([c.limit for c in self.costs.values()], dtype=np.float64)


def parse_constrained(value: Any, key: str, src: str, error: type[Exception] = ValueError,
                      on_policy: bool = True) -> ConstrainedSettings | None:
    """The ``shimmy_env.constrained`` block of a config file (a mapping, or null: off) as
    :class:`ConstrainedSettings`; raise ``error`` with one line naming ``src`` and the key
    (also when the config's algorithm is not ``on_policy``)."""
    if value is None:
        return None
    if not on_policy:
        raise error(f"{src}: {key} is for on-policy algorithms (ppo, ppo_lstm): a replay buffer would keep "
                    "rewards priced with old multipliers")
    if not isinstance(value, Mapping):
        raise error(f"{src}: {key} must be a mapping (or null), got {type(value).__name__}")
    unknown = sorted(set(value) - set(_KEYS))
    if unknown:
        raise error(f"{src}: unknown key {key}.{unknown[0]}; allowed: {sorted(_KEYS)}")
    costs = value.get("costs")
    if not isinstance(costs, Mapping) or not costs:
        raise error(f"{src}: {key}.costs must be a non-empty mapping of cost names to {{limit: L}}; "
                    f"allowed names: {list(COST_NAMES)}")
    limits: dict[str, CostLimit] = {}
    for name, block in costs.items():
        if name not in COST_NAMES:
            raise error(f"{src}: unknown cost {key}.costs.{name}; allowed: {list(COST_NAMES)}")
        if not isinstance(block, Mapping) or set(block) != {"limit"}:
            extra = sorted(set(block) - {"limit"}) if isinstance(block, Mapping) else []
            why = f"unknown key {key}.costs.{name}.{extra[0]}" if extra else f"{key}.costs.{name} must be {{limit: L}}"
            raise error(f"{src}: {why}; allowed: ['limit']")
        limits[str(name)] = CostLimit(_number(block["limit"], f"{key}.costs.{name}.limit", src, error))
    nums = {k: _number(value[k], f"{key}.{k}", src, error) for k in _KEYS[1:] if k in value}
    try:
        return ConstrainedSettings(costs=limits, **nums)
    except ValueError as e:
        raise error(f"{src}: {key}: {e}") from None


def _number(value: Any, key: str, src: str, error: type[Exception]) -> float:
    """A number of the block (a string gets PyYAML's hint), >= 0 (the ranges: the dataclasses)."""
    if isinstance(value, str):
        raise error(f"{src}: {key} = {value!r} is a string; PyYAML reads numbers like 1e5 as strings, write 1.0e+5")
    try:
        return check_real(key, value, 0.0)
    except ValueError as e:
        raise error(f"{src}: {e}") from None


def update_lambdas(lambdas: NDArray[np.float64], rates: NDArray[np.float64], settings: ConstrainedSettings
                   ) -> NDArray[np.float64]:
    """One projected gradient-ascent step: ``clip(lambdas + lr_lambda * (rates - limits), 0, lambda_max)``."""
    step = np.asarray(lambdas, np.float64) + settings.lr_lambda * (np.asarray(rates, np.float64) - settings.limits)
    return np.clip(step, 0.0, settings.lambda_max)


def meta_record(model: Any) -> dict[str, Any]:
    """``{"constrained": <the model's multipliers, limits and number of updates>}`` for
    ``meta.json``, or ``{}`` when the model has none."""
    state = getattr(model, STATE_ATTR, None)
    return {"constrained": dict(state)} if isinstance(state, Mapping) else {}
