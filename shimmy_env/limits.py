"""Resource limits: estimate the memory and the work of a request before allocating it, and
refuse what the machine cannot do with one line naming the value and the limit.

* :func:`available_memory` [bytes]: ``MemAvailable`` of ``/proc/meminfo``, else the physical
  memory (``os.sysconf`` page size x physical pages);
* :data:`WORK_BUDGET`: the most integrator substeps (summed over runs) one command may ask
  for (about an hour of this machine's physics);
* :func:`check` raises :class:`LimitError` (a ValueError) when an estimate is past a limit;
* estimators of the commands: :func:`simulate_cost`, :func:`sweep_cost`,
  :func:`evaluate_cost` (which also counts the fixed cost of a vector-env step, so that a
  tiny control period is refused: :data:`STEP_OVERHEAD_SUBSTEPS`);
* limits on the size of a command-line input before it is built: :data:`MAX_LIST_VALUES`
  (the values a list or range may expand to) and :func:`check_nesting` (the bracket depth of
  a JSON / YAML text, :data:`MAX_NESTING`; the parsers would recurse past Python's stack);
  of a YAML config file: :data:`MAX_CONFIG_BYTES`, :data:`MAX_YAML_NODES` (and no aliases,
  :mod:`shimmy_env.train.config_file`);
* training: :func:`train_cost` (the bytes a training config allocates: envs, rollout or
  replay buffer, minibatch, demonstrations), :data:`MAX_TRAIN_TIMESTEPS`,
  :data:`MAX_TRAIN_ENVS` and :data:`MAX_FRAME_STACK` (also a model card's).

``--no-limits`` on the command line (``enabled=False`` here, or the :func:`disabled` context
for a call that checks deeper down, as training's config validation) skips the checks.
Standard library only (the physics layout sizes are imported lazily).
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass

__all__ = ["MAX_CONFIG_BYTES", "MAX_FRAME_STACK", "MAX_LIST_VALUES", "MAX_NESTING", "MAX_TRAIN_ENVS",
           "MAX_TRAIN_TIMESTEPS", "MAX_YAML_NODES", "STEP_OVERHEAD_SUBSTEPS", "WORK_BUDGET", "Cost", "LimitError",
           "check_total_training",
           "available_memory", "check", "check_nesting", "disabled", "enabled", "evaluate_cost", "simulate_cost",
           "sweep_cost", "train_cost"]

#: Most integrator substeps (summed over all runs / episodes) one request may take [-].
WORK_BUDGET = 1e11
#: Fixed cost of one step of a vector env (the Python around the compiled kernels: policy
#: call, action map, accumulators), in integrator substeps of one env [-].  Measured on this
#: 2-core machine at about 25 us per step of a 2-env vector env (a 1e-5 s control period,
#: one substep per step), that is about 700 substeps at the budget's 36 ns per substep; 500
#: keeps the estimate on the low side.
STEP_OVERHEAD_SUBSTEPS = 500.0
#: Most values one command-line list or ``start:stop:step`` range may expand to [-].
MAX_LIST_VALUES = 100_000
#: Deepest bracket nesting ``[`` / ``{`` of a JSON or YAML input text [-].
MAX_NESTING = 100
#: Largest YAML config file [bytes] (the packaged and study configs are at most 6 kB; PyYAML
#: reads about 1 MB/s, so a refused file costs no more than a tenth of a second).
MAX_CONFIG_BYTES = 100_000
#: Most nodes (scalars, lists, mappings) of one YAML config file [-] (about 0.3 s of PyYAML).
MAX_YAML_NODES = 10_000
#: Largest training budget ``n_timesteps`` [env-steps]: about five days of PPO at the
#: 24,300 env-steps/s of ``studies/v0_seeds`` on this 2-core machine.
MAX_TRAIN_TIMESTEPS = 10**10
#: Most training envs ``n_envs`` [-] (evaluate's default vector env holds 12,000).
MAX_TRAIN_ENVS = 100_000
#: Most stacked observations ``frame_stack`` of a training config or a model card [-].
MAX_FRAME_STACK = 64
#: Bytes per float64 / float32.
_F8 = 8
_F4 = 4
#: Fraction of the available memory a request may use.
_MEMORY_FRACTION = 0.8
#: Rough bytes held per env of a vector env (state, RNG, accumulators, observations) and per
#: stored episode row of an evaluation; a deliberately generous estimate.
_ENV_BYTES = 4096
_ROW_BYTES = 1024


#: False inside :func:`disabled` (``--no-limits`` of a command whose checks run deeper down).
_ENABLED: contextvars.ContextVar[bool] = contextvars.ContextVar("shimmy_env_limits", default=True)
#: Bytes per minibatch sample of the networks' activations and gradients (a deliberately
#: generous estimate: two 256-wide hidden layers, actor and critic, forward and backward).
_SAMPLE_BYTES = 16_384


class LimitError(ValueError):
    """A request past the machine's memory or the work budget (a bad argument: exit 2)."""


def enabled() -> bool:
    """False inside :func:`disabled`, else True."""
    return _ENABLED.get()


@contextlib.contextmanager
def disabled(off: bool = True) -> Iterator[None]:
    """Context in which :func:`enabled` is False (``off=False``: no change): ``--no-limits``
    for checks that run inside a library call (training's config validation)."""
    token = _ENABLED.set(False) if off else None
    try:
        yield
    finally:
        if token is not None:
            _ENABLED.reset(token)


@dataclass(frozen=True)
class Cost:
    """Estimated cost of a request.

    Attributes
    ----------
    memory_bytes : float
        Peak memory of the arrays it allocates [bytes].
    work : float
        Integrator substeps summed over runs [-].
    what : str
        The request, for the message (e.g. ``"simulate --t-end 1e+09 --dtau 0.01"``).
    """

    memory_bytes: float
    work: float
    what: str


def available_memory() -> float:
    """Memory a new allocation can get [bytes]: ``MemAvailable`` (Linux), else the physical
    memory, else infinity (unknown)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except (OSError, ValueError, IndexError):
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE")) * float(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):
        return math.inf


def _gib(x: float) -> str:
    return f"{x / 2**30:.3g} GiB"


def check(cost: Cost, *, enabled: bool = True, work_budget: float = WORK_BUDGET,
          memory_bytes: float | None = None) -> None:
    """Raise :class:`LimitError` when ``cost`` is past the memory or the work budget.

    Parameters
    ----------
    cost : Cost
    enabled : bool
        False (``--no-limits``): no check (nor inside :func:`disabled`).
    work_budget : float
        Most substeps [-] (default :data:`WORK_BUDGET`).
    memory_bytes : float, optional
        Memory limit [bytes] (default 80 % of :func:`available_memory`).
    """
    if not enabled or not _ENABLED.get():
        return
    limit = _MEMORY_FRACTION * available_memory() if memory_bytes is None else float(memory_bytes)
    if not math.isfinite(cost.memory_bytes) or cost.memory_bytes > limit:
        raise LimitError(f"{cost.what} needs about {_gib(cost.memory_bytes)} of memory; this machine has "
                         f"{_gib(limit)} to spare (shorten the run or the grid, or pass --no-limits)")
    if not math.isfinite(cost.work) or cost.work > work_budget:
        raise LimitError(f"{cost.what} needs {cost.work:.3g} integrator substeps, more than the work budget "
                         f"{work_budget:.3g} (raise --dtau / the control period, shorten the run or the grid, "
                         "or pass --no-limits)")


def _windows(t_end: float, h: float, window_s: float) -> tuple[float, float]:
    """(windows, substeps per window) of the physics drivers for a run of ``t_end`` [s]."""
    if not (h > 0.0 and math.isfinite(h)):  # a denormal step: nothing finite fits
        return math.inf, math.inf
    n_sub = max(1.0, float(round(window_s / h))) if window_s / h < 1e300 else math.inf
    return max(1.0, math.ceil(t_end / (n_sub * h) - 1e-9)), n_sub


def simulate_cost(t_end: float, h: float, *, record_every: int = 1, window_s: float = 0.05,
                  what: str = "simulate") -> Cost:
    """Cost of :func:`shimmy_env.physics.simulate` (one run of ``t_end`` [s], substep ``h`` [s])."""
    from .physics import N_REC, N_STATS

    W, n_sub = _windows(t_end, h, window_s)
    n_total = W * n_sub
    mem = W * (N_STATS + 2) * _F8 + (n_total / max(1, record_every)) * N_REC * _F8
    return Cost(memory_bytes=2.0 * mem, work=n_total, what=what)


def sweep_cost(n_runs: int, t_end: float, h: float, *, window_s: float = 0.05, record_tail_s: float = 1.0,
               record_every: int = 4, what: str = "sweep") -> Cost:
    """Cost of :func:`shimmy_env.physics.sweep` / ``simulate_batch`` (``n_runs`` runs)."""
    from .physics import N_REC, N_STATS

    W, n_sub = _windows(t_end, h, window_s)
    n_total = W * n_sub
    n_rec = min(n_total, record_tail_s / h) / max(1, record_every)
    mem = n_runs * (W * (N_STATS + 2) * _F8 + n_rec * N_REC * _F8)
    return Cost(memory_bytes=2.0 * mem, work=n_runs * n_total, what=what)


def evaluate_cost(n_points: int, n_controllers: int, n_steps: int, n_sub: int, max_envs: int, *,
                  n_blocks: int = 0, what: str = "evaluate") -> Cost:
    """Cost of :func:`shimmy_env.evaluation.evaluate`: ``n_controllers`` (sweep included) x
    ``n_points`` episodes of ``n_steps`` control steps of ``n_sub`` substeps, at most
    ``max_envs`` envs at once (``n_blocks`` envelope blocks per episode).

    The work is the substeps of every episode (``n_sub`` + 1 per control step: the substeps
    and the step's own bookkeeping) plus :data:`STEP_OVERHEAD_SUBSTEPS` per step of each
    vector env (at least ``ceil(episodes / max_envs)`` of them run one after the other), so
    that a control period far below the integrator step, whose steps are one substep each but
    many, is counted at what it costs.
    """
    episodes = float(n_points) * float(n_controllers)
    envs = min(float(max_envs), episodes)
    mem = envs * (_ENV_BYTES + n_blocks * _F8) + episodes * _ROW_BYTES
    rollouts = max(1.0, math.ceil(episodes / max(1.0, float(max_envs))))
    work = episodes * n_steps * (n_sub + 1) + rollouts * n_steps * STEP_OVERHEAD_SUBSTEPS
    return Cost(memory_bytes=mem, work=work, what=what)


def train_cost(*, n_envs: int, obs_size: int, frame_stack: int = 1, action_size: int = 1, on_policy: bool = True,
               n_steps: int = 2048, batch_size: int = 64, buffer_size: int = 1_000_000, lstm_hidden: int = 0,
               demo_env_steps: int = 0, sec: str = "config", what: str = "the training config") -> Cost:
    """Memory of the arrays a training config allocates (float32 observations, as SB3 stores them).

    The parts: the envs (``n_envs`` x (:data:`_ENV_BYTES` + stacked and normalised
    observations)); the on-policy rollout buffer (``n_steps`` x ``n_envs`` samples of the
    stacked observation, the action and six scalars, twice: SB3 flattens a copy for the
    minibatches; ``lstm_hidden`` > 0 adds the four LSTM states per sample) or the
    off-policy replay buffer (``buffer_size`` transitions: two observations, the action
    and three scalars); a minibatch (``batch_size`` samples of :data:`_SAMPLE_BYTES`
    activations); the imitation warm start's demonstrations (``demo_env_steps`` samples).

    ``what`` of the result names the config and its largest part with its keys (``sec`` is
    the config section, e.g. ``"NLGShimmy-v0"``), for the message of :func:`check`.
    """
    obs = float(obs_size) * float(frame_stack) * _F4
    per_sample = obs + _F4 * (action_size + 6)
    parts = [(f"{sec}.n_envs = {n_envs} envs", float(n_envs) * (_ENV_BYTES + 3.0 * obs))]
    if on_policy:
        lstm = 4.0 * _F4 * lstm_hidden
        parts.append((f"{sec}.n_steps = {n_steps} x n_envs = {n_envs}: the rollout buffer",
                      2.0 * float(n_steps) * float(n_envs) * (per_sample + lstm)))
    else:
        parts.append((f"{sec}.buffer_size = {buffer_size}: the replay buffer",
                      float(max(buffer_size, n_envs)) * (2.0 * obs + _F4 * (action_size + 3))))
    parts.append((f"{sec}.batch_size = {batch_size}: a minibatch", float(batch_size) * (obs + _SAMPLE_BYTES)))
    if demo_env_steps:
        parts.append((f"shimmy_env.pretrain.env_steps = {demo_env_steps}: the demonstrations",
                      2.0 * float(demo_env_steps) * per_sample))
    if frame_stack > 1:
        parts = [(f"{label} (frame_stack = {frame_stack})", b) for label, b in parts]
    label, _ = max(parts, key=lambda p: p[1])
    return Cost(memory_bytes=sum(b for _, b in parts), work=0.0, what=f"{what} ({label})")


def check_total_training(n_trials: int, total: int, what: str, *, limit: int = MAX_TRAIN_TIMESTEPS) -> None:
    """Refuse a study or tuning run whose trials together train more than one run may
    (:data:`MAX_TRAIN_TIMESTEPS` env-steps), before anything is trained.

    Parameters
    ----------
    n_trials : int
        Trials of the command (variants x seeds, or tuning trials) [-].
    total : int
        Their training budgets summed [env-steps].
    what : str
        The command, for the message.
    limit : int
        Most env-steps of the whole command [-].

    Raises
    ------
    LimitError
        Over the limit (and the limits enabled).
    """
    if enabled() and int(total) > limit:
        raise LimitError(f"{what}: {int(n_trials):,} trials training {int(total):.3g} env-steps in all, more than "
                         f"one command may ask ({limit:.0e}); use fewer trials or a smaller budget")


def check_nesting(text: str, what: str, limit: int = MAX_NESTING) -> None:
    """Raise :class:`LimitError` when ``text`` (JSON, or a YAML flow value) nests brackets
    ``[`` / ``{`` deeper than ``limit``, before a parser recurses into it.

    Brackets inside single- or double-quoted strings (backslash escapes in double quotes)
    do not count.

    Parameters
    ----------
    text : str
        The input.
    what : str
        Its name for the message (e.g. ``"--env-kwargs"``).
    limit : int
        Deepest nesting allowed [-] (default :data:`MAX_NESTING`).
    """
    depth = deepest = 0
    quote = ""
    escaped = False
    for ch in text:
        if quote:
            if escaped:
                escaped = False
            elif ch == "\\" and quote == '"':
                escaped = True
            elif ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
            if deepest > limit:
                raise LimitError(f"{what} nests brackets more than {limit} deep")
        elif ch in "]}":
            depth -= 1
