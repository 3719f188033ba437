"""Episode metrics: per-step accumulators of a rollout, the per-episode metric columns, the
least covering passive damper and the "suppressed but growing" flag (numpy only; the
summaries built from them are in :mod:`shimmy_env.evaluation.summary`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..envs.layout import COST_KEYS
from ..physics import classify_envelope
from .grid import EvalGrid

__all__ = ["COST_COLUMNS", "GROWING_RATE_PER_S", "LCO_CONTACT_FRACTION", "EpisodeAccumulator", "episode_metrics",
           "growing", "least_passive", "lco_free"]

#: The env's per-step cost info keys (``info["cost"]`` and its terms, ``envs.layout.COST_TERMS``):
#: their sums over an episode are columns of the episode table of the same names.
COST_COLUMNS: tuple[str, ...] = ("cost", *COST_KEYS)

#: Envelope growth rate above which a suppressed episode is flagged as still growing [1/s].
GROWING_RATE_PER_S = 0.1
#: Sustained-contact LCO test under excitation: an episode has a limit cycle if at least this
#: fraction of the envelope blocks (ENVELOPE_BLOCK_S) of its second half reach |theta| > theta_fp.
LCO_CONTACT_FRACTION = 0.5

#: Per-env accumulator arrays (1-D, one entry per env) of :class:`EpisodeAccumulator`.
_PER_ENV = ("c_sum", "c_last", "energy", "th_last", "hub_last", "hub_all", "last_violation", "fail_step", "steps",
            "th_sq", "hub_sq")


@dataclass
class EpisodeAccumulator:
    """Per-episode accumulators of a rollout over B envs (no per-step history).

    ``thr`` is the suppression threshold of each env [rad]; :meth:`add` takes one control
    step's damper [N m s/rad], damper power [W], max abs(theta) [rad], max hub acceleration [g],
    failure flags and the step's costs (:data:`COST_COLUMNS`, summed per episode in ``costs``).
    """

    B: int
    n_steps: int
    n_last: int
    block: int
    thr: NDArray[np.float64]  # suppression threshold per env [rad]
    c_sum: NDArray[np.float64] = field(init=False)
    c_last: NDArray[np.float64] = field(init=False)
    energy: NDArray[np.float64] = field(init=False)
    th_last: NDArray[np.float64] = field(init=False)
    hub_last: NDArray[np.float64] = field(init=False)
    hub_all: NDArray[np.float64] = field(init=False)
    last_violation: NDArray[np.int64] = field(init=False)
    fail_step: NDArray[np.int64] = field(init=False)
    steps: NDArray[np.int64] = field(init=False)
    env_blocks: NDArray[np.float64] = field(init=False)
    th_sq: NDArray[np.float64] = field(init=False)  # sum over the second half of (max abs theta per step)^2
    hub_sq: NDArray[np.float64] = field(init=False)  # and of (max abs hub accel per step [g])^2
    costs: NDArray[np.float64] = field(init=False)  # (len(COST_COLUMNS), B): episode sums of the step costs

    def __post_init__(self) -> None:
        B = self.B
        self.c_sum = np.zeros(B)
        self.c_last = np.zeros(B)
        self.energy = np.zeros(B)
        self.th_last = np.zeros(B)
        self.hub_last = np.zeros(B)
        self.hub_all = np.zeros(B)
        self.last_violation = np.zeros(B, dtype=np.int64)
        self.fail_step = np.full(B, -1, dtype=np.int64)
        self.steps = np.zeros(B, dtype=np.int64)
        self.env_blocks = np.zeros((self.n_steps // self.block, B))
        self.th_sq = np.zeros(B)
        self.hub_sq = np.zeros(B)
        self.costs = np.zeros((len(COST_COLUMNS), B))

    def add(self, k: int, c: NDArray[np.float64], power: NDArray[np.float64], th: NDArray[np.float64],
            hub: NDArray[np.float64], failed: NDArray[np.bool_], T: float,
            costs: NDArray[np.float64] | None = None) -> None:
        """Add step k (0-based) for the envs still running (``costs``: the step's
        (len(COST_COLUMNS), B) cost values, None: 0)."""
        alive = self.fail_step < 0
        if costs is not None:
            self.costs += np.where(alive, costs, 0.0)
        if not alive.all():
            c = np.where(alive, c, 0.0)
            power = np.where(alive, power, 0.0)
            th = np.where(alive, th, 0.0)
            hub = np.where(alive, hub, 0.0)
        self.steps += alive
        self.c_sum += c
        self.energy += power * T
        np.maximum(self.hub_all, hub, out=self.hub_all)
        if k >= self.n_steps - self.n_last:
            self.c_last += c
            np.maximum(self.th_last, th, out=self.th_last)
            np.maximum(self.hub_last, hub, out=self.hub_last)
        if k >= self.n_steps - self.n_steps // 2:
            self.th_sq += th * th
            self.hub_sq += hub * hub
        viol = th > self.thr
        self.last_violation[viol] = k + 1
        b = k // self.block
        if b < self.env_blocks.shape[0]:
            np.maximum(self.env_blocks[b], th, out=self.env_blocks[b])
        newly = failed & alive
        self.fail_step[newly] = k + 1


    def select(self, sl: slice) -> EpisodeAccumulator:
        """The accumulators of envs ``sl`` (copies)."""
        out = EpisodeAccumulator(len(range(*sl.indices(self.B))), self.n_steps, self.n_last, self.block, self.thr[sl])
        for name in _PER_ENV:
            setattr(out, name, getattr(self, name)[sl].copy())
        out.env_blocks = self.env_blocks[:, sl].copy()
        out.costs = self.costs[:, sl].copy()
        return out


def lco_free(env_blocks: NDArray[np.float64], free_play: NDArray[np.float64], failed: NDArray[np.bool_]
             ) -> NDArray[np.bool_]:
    """The LCO criterion that works under forcing: no sustained free-play contact.

    An episode is LCO-free if it did not fail and fewer than :data:`LCO_CONTACT_FRACTION` of
    the envelope blocks (max abs(theta) per ENVELOPE_BLOCK_S = 0.05 s, about one shimmy
    cycle) of its second half exceed theta_fp.  A limit cycle of the free-play gear has an
    amplitude above theta_fp and touches the stops every cycle (every block), while the
    forced response of a damped gear stays mostly inside the gap; without excitation an
    episode that today's criterion (max abs(theta) over the last 1 s <= 0.25 theta_fp) calls
    suppressed has no contact at all at the end.

    Parameters
    ----------
    env_blocks : ndarray (n_blocks, B)
        Block maxima of abs(theta) over the episode [rad].
    free_play : ndarray (B,)
        theta_fp of each episode [rad].
    failed : ndarray (B,) of bool
    """
    half = env_blocks[env_blocks.shape[0] // 2:]
    if half.shape[0] == 0:
        return ~np.asarray(failed, dtype=bool)
    contact = np.mean(half > np.asarray(free_play)[None, :], axis=0)
    return ~np.asarray(failed, dtype=bool) & (contact < LCO_CONTACT_FRACTION)


def episode_metrics(acc: EpisodeAccumulator, F: NDArray[np.float64], grid: EvalGrid, T: float,
                    c_max: float) -> dict[str, NDArray[Any]]:
    """Per-episode metric columns (see :data:`EPISODE_COLUMNS`) from a rollout's accumulators.

    On a grid whose env is excited (:attr:`EvalGrid.excited`: runway track input or
    impulse disturbances) ``suppressed`` is the sustained-contact criterion :func:`lco_free`;
    otherwise it is max abs(theta) over the steady window <= suppression_ratio x theta_fp, as
    ever.  Both are also columns of their own (``lco_free``; ``theta_amp_over_fp``).

    Parameters
    ----------
    acc : EpisodeAccumulator
    F : ndarray
        Free play of each env [rad].
    grid : EvalGrid
    T : float
        Control period [s].
    c_max : float
        Upper damper bound [N m s/rad] (effort = mean C_Sh / c_max).
    """
    failed = acc.fail_step >= 0
    steps = np.maximum(acc.steps, 1)
    th = np.where(failed, np.inf, acc.th_last)
    ratio = th / F
    free = lco_free(acc.env_blocks, F, failed)
    suppressed = free if grid.excited else ~failed & (acc.th_last <= acc.thr)
    n_half = max(acc.n_steps // 2, 1)
    cat = np.where(failed, "diverged", np.where(suppressed, "suppressed",
                                                np.where(ratio > grid.large_lco_ratio, "large_lco", "small_lco")))
    t_block = (np.arange(acc.env_blocks.shape[0]) + 1) * acc.block * T
    pcls, rate = [], []
    for i in range(acc.B):
        label, r = classify_envelope(t_block, acc.env_blocks[:, i], failed=bool(failed[i]))
        pcls.append(label)
        rate.append(r)
    mean_c = acc.c_sum / steps
    return {
        "suppressed": suppressed,
        "category": cat.astype(object),
        "physics_class": np.array(pcls, dtype=object),
        "growth_rate_per_s": np.array(rate, dtype=float),
        "theta_amp_rad": th,
        "theta_amp_over_fp": ratio,
        "hub_accel_peak_g": np.where(failed, np.inf, acc.hub_last),
        "hub_accel_max_g": np.where(failed, np.inf, acc.hub_all),
        "mean_c_sh": mean_c,
        "effort": mean_c / c_max,
        "steady_c_sh": np.where(failed, np.nan, acc.c_last / acc.n_last),
        "energy_J": acc.energy,
        "time_to_suppress_s": np.where(suppressed, acc.last_violation * T, np.nan),
        "terminated": failed,
        "failure_time_s": np.where(failed, acc.fail_step * T, np.nan),
        "steps": acc.steps.astype(np.int64),
        "lco_free": free,
        "rms_theta_rad": np.where(failed, np.inf, np.sqrt(acc.th_sq / n_half)),
        "rms_hub_accel_g": np.where(failed, np.inf, np.sqrt(acc.hub_sq / n_half)),
        **{name: acc.costs[j].copy() for j, name in enumerate(COST_COLUMNS)},
    }



def least_passive(c_sh: NDArray[np.float64], sweep_suppressed: NDArray[np.bool_],
                  suppressed_set: NDArray[np.bool_]) -> float | None:
    """Smallest passive C whose suppression set contains ``suppressed_set``.

    Parameters
    ----------
    c_sh : ndarray (nC,)
        Passive damper values, increasing [N m s/rad].
    sweep_suppressed : ndarray (nC, n_points) of bool
    suppressed_set : ndarray (n_points,) of bool

    Returns
    -------
    float or None
        None if no swept damper suppresses every episode of the set.
    """
    s = np.asarray(suppressed_set, dtype=bool)
    covers = np.all(np.asarray(sweep_suppressed)[:, s], axis=1) if s.any() else np.ones(len(c_sh), dtype=bool)
    if not covers.any():
        return None
    return float(np.asarray(c_sh)[int(np.argmax(covers))])



def growing(growth_rate_per_s: NDArray[np.float64], theta_amp_over_fp: NDArray[np.float64],
            suppression_ratio: float, horizon_s: float) -> NDArray[np.bool_]:
    """Episodes whose theta envelope grows faster than :data:`GROWING_RATE_PER_S` [1/s] and,
    extrapolated at that rate for another ``horizon_s`` [s], would leave the suppression band
    (``suppression_ratio`` x theta_fp)."""
    rate = np.nan_to_num(np.asarray(growth_rate_per_s, dtype=float), nan=0.0, posinf=0.0, neginf=0.0)
    amp = np.asarray(theta_amp_over_fp, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        projected = amp * np.exp(np.clip(rate, 0.0, 50.0) * horizon_s)
    return (rate > GROWING_RATE_PER_S) & np.isfinite(amp) & (projected > suppression_ratio)
