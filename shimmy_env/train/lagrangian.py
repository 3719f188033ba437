"""The stable-baselines3 side of :mod:`shimmy_env.train.constrained` (Lagrange multipliers on
the env's costs): the reward-pricing VecEnv wrapper and the callback that updates the
multipliers after each rollout, logs them and keeps them in the model for a resume."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper

from .constrained import CSV_FILE, STATE_ATTR, ConstrainedSettings, update_lambdas

__all__ = ["LagrangeCallback", "LagrangianVecEnv", "find_wrapper", "wrap_env"]


class LagrangianVecEnv(VecEnvWrapper):  # type: ignore[misc]
    """An SB3 ``VecEnvWrapper`` whose reward is priced by Lagrange multipliers.

    ``step_wait`` returns ``reward - costs @ lambdas`` (float64, cast back to the reward's dtype)
    with ``costs[i, k] = infos[i][names[k]]`` (read as arrays from the batched adapter), and accumulates the costs for
    :meth:`pop_sums`; observations, dones and infos pass unchanged.

    Parameters
    ----------
    venv : VecEnv
        A VecEnv over the batched adapter (which gives the named costs as arrays,
        :meth:`~shimmy_env.envs.sb3_vec.NLGShimmySB3VecEnv.step_values`), or one whose step
        infos hold them (a DummyVecEnv of the env).
    names : sequence of str
        The priced info keys.
    lambdas : array_like
        Their start multipliers, >= 0.
    """

    def __init__(self, venv: Any, names: tuple[str, ...] | list[str], lambdas: Any) -> None:
        super().__init__(venv)
        self.names = tuple(names)
        self.lambdas = np.asarray(lambdas, dtype=np.float64).copy()
        if self.lambdas.shape != (len(self.names),) or not np.all(np.isfinite(self.lambdas)) \
                or np.any(self.lambdas < 0):
            raise ValueError(f"lambdas = {lambdas!r} must be {len(self.names)} finite numbers >= 0")
        self._sum = np.zeros(len(self.names))
        self._steps = 0
        inner = venv
        while isinstance(inner, VecEnvWrapper):
            inner = inner.venv
        # the batched adapter gives the costs as arrays (no info dict per env and step)
        self._step_values = getattr(inner, "step_values", None)

    def reset(self) -> Any:
        return self.venv.reset()

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        try:
            if self._step_values is not None:
                costs = np.asarray(self._step_values(self.names), dtype=np.float64)
            else:
                costs = np.array([[info[k] for k in self.names] for info in infos], dtype=np.float64)
        except KeyError as e:
            raise KeyError(f"LagrangianVecEnv: the step infos have no {e.args[0]!r}") from None
        self._sum += costs.sum(axis=0)
        self._steps += len(infos)
        if not self.lambdas.any():  # nothing to price (the validation env): the env's reward object
            return obs, rewards, dones, infos
        priced = (np.asarray(rewards, np.float64) - costs @ self.lambdas).astype(np.asarray(rewards).dtype)
        return obs, priced, dones, infos

    def pop_sums(self) -> tuple[NDArray[np.float64], int]:
        """The summed costs of each name and the number of env-steps since the last call; resets."""
        out = (self._sum, self._steps)
        self._sum = np.zeros(len(self.names))
        self._steps = 0
        return out


def find_wrapper(venv: Any) -> LagrangianVecEnv | None:
    """The :class:`LagrangianVecEnv` in a VecEnv wrapper chain (None without one)."""
    while venv is not None:
        if isinstance(venv, LagrangianVecEnv):
            return venv
        venv = getattr(venv, "venv", None)
    return None


class LagrangeCallback(BaseCallback):  # type: ignore[misc]
    """Update the multipliers of the training env's :class:`LagrangianVecEnv` after each rollout.

    The cost rate of an update is the mean cost per env-step over the last ``window`` rollouts
    (the rollout just collected and the ones before it): with ``window = ceil(max_episode_steps
    / n_steps)`` that is every env's last episode's worth of steps, the episode cost per step.
    (The batched envs' episodes all start together, so one rollout in ``window`` holds every
    initial transient: the rate of a single rollout would swing with it.)  At the start of
    training the multipliers and the window saved in the model (:data:`STATE_ATTR`, a resumed
    run) replace the wrapper's start values; after each rollout they take one
    :func:`~shimmy_env.train.constrained.update_lambdas` step, are logged (``constrained/*``),
    appended to ``run_dir/constrained.csv`` and stored back into the model.

    Parameters
    ----------
    settings : ConstrainedSettings
    max_episode_steps : int
        The training episodes' length [steps], >= 1 (sets the window with the model's ``n_steps``).
    run_dir : Path, optional
        Where ``constrained.csv`` goes (None: no file).
    """

    def __init__(self, settings: ConstrainedSettings, max_episode_steps: int, run_dir: Path | None = None) -> None:
        super().__init__()
        self.settings = settings
        self.max_episode_steps = int(max_episode_steps)
        self.run_dir = None if run_dir is None else Path(run_dir)
        self.wrapper: LagrangianVecEnv | None = None
        self.window = 1
        self.history: list[list[float]] = []  # per rollout of the window: the K cost sums, then the steps

    def _on_training_start(self) -> None:
        self.wrapper = find_wrapper(self.training_env)
        if self.wrapper is None:
            raise RuntimeError("LagrangeCallback: the training env has no LagrangianVecEnv")
        self.window = max(1, math.ceil(self.max_episode_steps / int(getattr(self.model, "n_steps", 1))))
        state = getattr(self.model, STATE_ATTR, None)
        if isinstance(state, Mapping) and "lambdas" in state:  # a resumed run: its multipliers go on
            saved = state["lambdas"]
            if set(saved) != set(self.settings.names):
                raise ValueError(f"the model's multipliers {sorted(saved)} are not the config's costs "
                                 f"{sorted(self.settings.names)}")
            self.wrapper.lambdas = np.array([float(saved[k]) for k in self.settings.names])
            self.history = [[float(v) for v in row] for row in state.get("window", [])][-self.window:]
        else:
            self._store(0)
        self.wrapper.pop_sums()  # count from this rollout on (not the demonstrations of a warm start)

    def _on_step(self) -> bool:
        return True

    def rates(self) -> NDArray[np.float64]:
        """The cost rates [per step] over the window (nan before any step)."""
        h = np.asarray(self.history, dtype=np.float64).reshape(-1, len(self.settings.names) + 1)
        steps = h[:, -1].sum()
        return h[:, :-1].sum(axis=0) / steps if steps > 0 else np.full(len(self.settings.names), np.nan)

    def _on_rollout_end(self) -> None:
        assert self.wrapper is not None
        sums, steps = self.wrapper.pop_sums()
        if steps == 0:
            return
        self.history = [*self.history, [*map(float, sums), float(steps)]][-self.window:]
        rates = self.rates()
        self.wrapper.lambdas = update_lambdas(self.wrapper.lambdas, rates, self.settings)
        state = getattr(self.model, STATE_ATTR, None)
        self._store(int(state.get("updates", 0)) + 1 if isinstance(state, Mapping) else 1)
        row: dict[str, float] = {"num_timesteps": float(self.model.num_timesteps)}
        for k, name in enumerate(self.settings.names):
            self.logger.record(f"constrained/lambda_{name}", float(self.wrapper.lambdas[k]))
            self.logger.record(f"constrained/rate_{name}", float(rates[k]))
            self.logger.record(f"constrained/limit_{name}", float(self.settings.limits[k]))
            row[f"rate_{name}"], row[f"lambda_{name}"] = float(rates[k]), float(self.wrapper.lambdas[k])
        if self.run_dir is not None:
            path = self.run_dir / CSV_FILE
            new = not path.exists()
            with path.open("a", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(row))
                if new:
                    w.writeheader()
                w.writerow({k: (int(v) if k == "num_timesteps" else repr(v)) for k, v in row.items()})

    def _store(self, updates: int) -> None:
        assert self.wrapper is not None
        setattr(self.model, STATE_ATTR, {
            "lambdas": {k: float(v) for k, v in zip(self.settings.names, self.wrapper.lambdas)},
            "limits": {k: float(v) for k, v in zip(self.settings.names, self.settings.limits)},
            "updates": int(updates), "window": [list(r) for r in self.history]})


def wrap_env(venv: Any, settings: Any, price: bool = True) -> Any:
    """``venv`` in a :class:`~shimmy_env.train.lagrangian.LagrangianVecEnv` for a constrained
    config, unchanged otherwise.  ``price``: multipliers at ``lambda_init`` (the training env; a
    resumed run's :class:`~shimmy_env.train.lagrangian.LagrangeCallback` sets the saved ones);
    False: at 0 for good (the validation env, whose wrapper stack must match the training env's
    for SB3's normalisation sync, and whose reward stays the env's own)."""
    con = getattr(settings, "constrained", None)
    if con is None:
        return venv
    return LagrangianVecEnv(venv, con.names, np.full(len(con.names), con.lambda_init if price else 0.0))
