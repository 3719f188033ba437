"""Training callbacks: the validation EvalCallback with the domain metrics.

:class:`DomainEvalCallback` is SB3's ``EvalCallback`` (``eval/evaluations.npz``, the best model,
``eval/mean_reward``) that also logs, at each evaluation, to TensorBoard and
``eval/domain.npz``:

* ``eval/suppression_rate`` - share of validation episodes that end suppressed: not failed
  and max|theta| / theta_ref <= the evaluation's suppression ratio (0.25) over the last
  steady window (1 s), the criterion of :mod:`shimmy_env.evaluation` (theta_ref = theta_fp);
* ``eval/effort`` - mean applied C_Sh / c_max [-];
* ``eval/mean_c_sh`` - mean applied C_Sh [N m s/rad];

and evaluates once more at the end of training unless the last evaluation was at the final
step, so that a run shorter than the evaluation interval still has a learning-curve point.

:class:`ActionBoundsCallback` (``shimmy_env.bound_actions``, PPO) keeps the policy's Gaussian
mean inside the action box [-1, 1]. SB3's PPO clips a sampled action to the box before the env
sees it, so once the mean is well outside it every sample is clipped to the same damper level:
the return no longer depends on the sample, the policy gradient is noise, and the policy stays
there (the v0 seeds that never leave C_max: mean actions of about 1.5-1.7 with a standard
deviation of 0.07). After each PPO update the callback takes Adam steps on the bounds loss
``mean(relu(abs(mu) - 1)^2)`` over the last rollout's observations, in PPO's minibatches and
epochs at PPO's learning rate, on the mean's parameters only, skipping the minibatches where
it is zero (a policy inside the box is left as it is). It is the bounds loss of rl_games'
continuous PPO, as separate steps instead of a term of the PPO loss.

:class:`UpdateBoundary` (on-policy runs) is the callback list of a run that knows where its
last *finished* update is, so that an interrupted run is saved there (:meth:`UpdateBoundary.rewind`)
and not in the middle of a rollout: SB3 counts every env step of a rollout into
``num_timesteps`` as it is collected, but trains on the rollout only once it is whole, so a
model saved mid-rollout counts env steps it was never trained on, and a resumed run, which
starts whole rollouts from there, would shift every later update and evaluation.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback

from shimmy_env.evaluation import EvalGrid

__all__ = ["DOMAIN_FILE", "ActionBoundsCallback", "DomainEvalCallback", "UpdateBoundary", "bounds_loss"]

#: Beside ``evaluations.npz``: timesteps, suppression_rate, effort, mean_c_sh of each evaluation.
DOMAIN_FILE = "domain.npz"
#: The evaluation's suppression criterion (ratio [-] and steady window [s]), one source.
SUPPRESSION_RATIO = float(EvalGrid.suppression_ratio)
STEADY_WINDOW_S = float(EvalGrid.steady_window_s)


class DomainEvalCallback(EvalCallback):
    """``EvalCallback`` plus suppression, effort and mean C_Sh at each evaluation (see the module).

    Parameters
    ----------
    *args, **kwargs
        Those of ``EvalCallback``.
    final_eval : bool
        Evaluate at the end of training when the last evaluation was not at the final step.
    """

    def __init__(self, *args: Any, final_eval: bool = True, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.final_eval = final_eval
        self.c_max = 200.0
        self.domain_history: dict[str, list[float]] = {"timesteps": [], "suppression_rate": [], "effort": [],
                                                       "mean_c_sh": []}
        self._reset_domain()

    def _init_callback(self) -> None:
        super()._init_callback()
        try:
            self.c_max = float(self.eval_env.get_attr("c_max")[0])
        except (AttributeError, IndexError, TypeError):
            pass

    def _reset_domain(self) -> None:
        self._episodes: list[tuple[bool, float]] = []  # (suppressed, mean C_Sh) per finished episode
        self._current: dict[int, list[tuple[float, float, float, float]]] = {}

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        info, i = locals_["info"], int(locals_["i"])
        if "C_Sh" not in info:
            return
        self._current.setdefault(i, []).append((float(info["time_s"]), float(info["theta_absmax_rel"]),
                                                float(info["C_Sh"]), float(info["failed"])))
        if not locals_["done"]:
            return
        steps = np.array(self._current.pop(i))
        t, rel, c, failed = steps.T
        steady = t > t[-1] - STEADY_WINDOW_S
        suppressed = not failed.any() and float(rel[steady].max()) <= SUPPRESSION_RATIO
        self._episodes.append((bool(suppressed), float(c.mean())))
        if len(self._episodes) == self.n_eval_episodes:
            self._record_domain()

    def _record_domain(self) -> None:
        sup = float(np.mean([s for s, _ in self._episodes]))
        c = float(np.mean([m for _, m in self._episodes]))
        values = {"suppression_rate": sup, "effort": c / self.c_max, "mean_c_sh": c}
        for k, v in values.items():
            self.logger.record(f"eval/{k}", v)
            self.domain_history[k].append(v)
        self.domain_history["timesteps"].append(float(self.num_timesteps))
        if self.log_path is not None:
            h = self.domain_history
            np.savez(Path(self.log_path).with_name(DOMAIN_FILE), timesteps=np.asarray(h["timesteps"]),
                     suppression_rate=np.asarray(h["suppression_rate"]), effort=np.asarray(h["effort"]),
                     mean_c_sh=np.asarray(h["mean_c_sh"]))
        self._reset_domain()

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self._reset_domain()
        return bool(super()._on_step())

    def _on_training_end(self) -> None:
        super()._on_training_end()
        if not self.final_eval or self.evaluations_timesteps[-1:] == [self.num_timesteps]:
            return
        freq, self.eval_freq = self.eval_freq, 1  # every call is an evaluation call
        try:
            self._on_step()
        finally:
            self.eval_freq = freq


def bounds_loss(mu: Any) -> Any:
    """``mean(relu(abs(mu) - 1)^2)`` [-]: how far the action means ``mu`` lie outside [-1, 1]."""
    import torch

    return (torch.relu(mu.abs() - 1.0) ** 2).mean()


class ActionBoundsCallback(BaseCallback):
    """Pull a PPO policy's action mean back into [-1, 1] after every update (see the module).

    The rollout's observations are copied when the rollout ends and used when the next one
    starts, i.e. after PPO's update on them, so PPO's ratios are those of the policy that
    collected the rollout. Nothing moves while the actor is frozen (the imitation warm start's
    critic warm-up: its parameters then have no gradient).

    Parameters
    ----------
    seed : int
        Seed of the minibatch order.

    Attributes
    ----------
    last_loss : float
        Bounds loss over the last rollout before the pull [-]; logged as ``train/bounds_loss``.
    steps : int
        Adam steps taken so far.
    """

    def __init__(self, seed: int = 0) -> None:
        super().__init__()
        self._rng = np.random.default_rng(seed)
        self._obs: np.ndarray | None = None
        self._opt: Any = None
        self.last_loss = 0.0
        self.steps = 0

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        obs = self.model.rollout_buffer.observations  # type: ignore[attr-defined]
        self._obs = np.array(obs.reshape(-1, *obs.shape[2:]), dtype=np.float32)

    def _on_rollout_start(self) -> None:
        if self._obs is not None:
            self.pull(self._obs)
            self._obs = None

    def pull(self, obs: np.ndarray) -> float:
        """Adam steps on the bounds loss over ``obs`` (policy inputs, shape (n, n_obs)); returns
        the loss before the steps [-]."""
        import torch

        from .pretrain import actor_mean, actor_parameters

        m = self.model
        params = actor_parameters(m, log_std=False)
        if not all(p.requires_grad for p in params):
            return 0.0
        if self._opt is None:
            self._opt = torch.optim.Adam(params, lr=1e-4)
        for g in self._opt.param_groups:
            g["lr"] = float(m.lr_schedule(m._current_progress_remaining))
        x = torch.as_tensor(obs, device=m.device)
        with torch.no_grad():
            self.last_loss = float(bounds_loss(actor_mean(m, x)))
        if self.last_loss > 0.0:
            m.policy.set_training_mode(True)
            bs = int(getattr(m, "batch_size", len(obs)))
            for _ in range(int(getattr(m, "n_epochs", 1))):
                order = self._rng.permutation(len(obs))
                for start in range(0, len(obs), bs):
                    loss = bounds_loss(actor_mean(m, x[order[start:start + bs]]))
                    if float(loss.detach()) == 0.0:
                        continue
                    self._opt.zero_grad()
                    loss.backward()
                    self._opt.step()
                    self.steps += 1
            m.policy.set_training_mode(False)
        self.logger.record("train/bounds_loss", self.last_loss)
        return self.last_loss


class UpdateBoundary(CallbackList):
    """A ``CallbackList`` that tracks the last finished update of an on-policy run.

    An update is finished when its rollout has been trained on and the callbacks that act
    after the update (:class:`ActionBoundsCallback`'s pull, at the next rollout start) have
    run; it is then the state an uninterrupted run has before it collects the next rollout.
    The list records, atomically, one of two phases:

    * ``collecting`` (from the end of the children's ``on_rollout_start`` to the end of the
      rollout): the policy is the finished one; only ``num_timesteps`` and the normalisation
      statistics (VecNormalize's running means, updated on every env step) moved past it;
    * ``updating`` (from the end of the rollout, through PPO's update and the next rollout
      start's pulls): the policy may be partly updated, so a copy of what SB3 saves of the
      model (its ``_get_torch_save_params``: policy and optimiser state) is taken at the end
      of each rollout, before the update. It costs one copy of the network and optimiser
      per update, nothing per env step, and changes nothing of an uninterrupted run.

    :meth:`rewind` puts the model back at the last finished update: ``num_timesteps``, the
    update counter, the progress of the schedules, the normalisation statistics and (while
    updating) the parameters and optimiser state. The partially collected (or partially
    trained) rollout is discarded; a resumed run collects it again. A run that stops itself
    mid-rollout (the wall-time limit) is rewound before the end-of-training callbacks.

    Parameters
    ----------
    callbacks : list of BaseCallback
        The run's callbacks, in order.

    Attributes
    ----------
    phase : str
        ``collecting`` or ``updating``.
    """

    def __init__(self, callbacks: list[BaseCallback]) -> None:
        super().__init__(callbacks)
        # one attribute, replaced whole, so that an interrupt between two bytecodes never sees
        # a phase with the other phase's data: ("collecting", point) or ("updating", (point, torch state)),
        # a point being (num_timesteps, progress remaining, n_updates, normalisation statistics)
        self._state: tuple[str, Any] = ("collecting", None)

    @property
    def phase(self) -> str:
        """``collecting`` or ``updating`` (see the class)."""
        return self._state[0]

    def _point(self) -> tuple[int, float, int, Any]:
        m = self.model
        vn = m.get_vec_normalize_env()
        norm = None if vn is None else (copy.deepcopy(vn.obs_rms), copy.deepcopy(vn.ret_rms))
        return int(m.num_timesteps), float(m._current_progress_remaining), int(m._n_updates), norm

    def _last_point(self) -> tuple[int, float, int, Any] | None:
        phase, data = self._state
        return data[0] if phase == "updating" else data

    def _on_training_start(self) -> None:
        super()._on_training_start()
        self._state = ("collecting", self._point())

    def _on_rollout_start(self) -> None:
        super()._on_rollout_start()  # after the update's own callbacks (the bounds pull)
        self._state = ("collecting", self._point())

    def _on_rollout_end(self) -> None:
        super()._on_rollout_end()
        self._state = ("updating", (self._last_point(), self._torch_state()))

    def _on_training_end(self) -> None:
        if self.phase == "updating":  # the loop ended after an update: that update is finished
            self._state = ("collecting", self._point())
        elif self._state[1] is not None and self.model.num_timesteps != self._state[1][0]:
            self.rewind()  # stopped mid-rollout (wall time): that rollout is never trained on
        super()._on_training_end()

    def _torch_state(self) -> dict[str, Any]:
        from stable_baselines3.common.save_util import recursive_getattr

        dicts, variables = self.model._get_torch_save_params()
        out: dict[str, Any] = {name: copy.deepcopy(recursive_getattr(self.model, name).state_dict()) for name in dicts}
        for name in variables:
            out["var:" + name] = recursive_getattr(self.model, name).detach().clone()
        return out

    def finished_steps(self) -> int:
        """``num_timesteps`` at the last finished update [env-steps]."""
        point = self._last_point()
        return int(self.model.num_timesteps) if point is None else point[0]

    def rewind(self) -> int:
        """Put the model back at its last finished update (see the class); returns the env
        steps discarded [env-steps]."""
        import torch
        from stable_baselines3.common.save_util import recursive_getattr

        m = self.model
        phase, data = self._state
        if data is None:
            return 0
        point = data[0] if phase == "updating" else data
        if phase == "updating":
            with torch.no_grad():
                for name, value in data[1].items():
                    if name.startswith("var:"):
                        recursive_getattr(m, name[4:]).copy_(value)
                    else:
                        recursive_getattr(m, name).load_state_dict(value)
        steps, progress, n_updates, norm = point
        discarded = int(m.num_timesteps) - steps
        m.num_timesteps, m._current_progress_remaining, m._n_updates = steps, progress, n_updates
        vn = m.get_vec_normalize_env()
        if vn is not None and norm is not None:
            vn.obs_rms, vn.ret_rms = copy.deepcopy(norm[0]), copy.deepcopy(norm[1])
        m._last_obs = None  # the env is mid-episode elsewhere: the next learn() resets it
        for cb in (self, *self.callbacks):  # their copy of the count (the end-of-run evaluation reads it)
            cb.num_timesteps = steps
        self._state = ("collecting", point)
        return discarded
