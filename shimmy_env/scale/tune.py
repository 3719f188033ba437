"""Hyperparameter search on the project's objective: Optuna TPE with pruning, trials run by
Optuna storage workers (``shimmy-env tune``).

Objective
---------
Not the episode return: the trained policy's ``suppression_rate - effort_weight x
mean_effort`` (default weight 0.25: one point of suppression is worth four of effort) on a
small *validation* grid - the training config's own validation points (``shimmy_env.eval``:
speeds x free plays x ICs, for ``ppo`` 3 x 2 x 2), which share no speed, free play or seed
with the held-out grid that ``shimmy-env study`` reports on.  Each trial trains in
``n_stages`` stages (default 3; the run resumes from its checkpoint) and reports the
objective after each one; Optuna's MedianPruner stops trials below the median of earlier
trials at the same stage.

Why storage workers, not Ray Tune
---------------------------------
Each worker is one Ray task (1 CPU, one thread) running ``study.optimize`` against the
shared Optuna storage; Ray only places the workers.  The storage is the single source of
truth, so (1) a study interrupted or crashed continues where it stopped (same ``--storage``
and study name; a trial stopped by Ctrl-C is marked ``interrupted``, is not counted, and
runs again with the same parameters; so is a trial left ``RUNNING`` by a process that was
killed, found by the next run from the trial's recorded PID, host and output folder), and
workers can be added at any time from any machine; (2) pruning is Optuna's own
(``trial.report`` / ``should_prune``, seen by every worker through the storage) instead of
a Tune scheduler beside an ``OptunaSearch`` searcher, whose reporting API
(``tune.report`` / ``ray.train.report``) moved between Ray releases; (3) the same code runs
without Ray (``--executor local``: one worker in this process).  The trials are minutes
long, so the storage round trip per trial costs nothing.

Storage
-------
A file path: ``optuna.storages.JournalStorage(JournalFileBackend(path))``, for workers on
ONE machine (file locks; on a cluster the file would need a shared file system with working
locks).  A URL (``postgresql://...``, ``mysql://...``): an RDB storage, for a cluster.
SQLite is refused: concurrent workers lock it and fail.

Search space
------------
:data:`DEFAULT_SPACES` per algorithm, or a YAML file (``--space``) of the same form::

    learning_rate: {type: float, low: 1.0e-5, high: 1.0e-3, log: true}
    n_epochs: {type: int, low: 3, high: 20}
    env_kwargs.reward.effort: {type: float, low: 0.1, high: 1.0}
    policy_kwargs: {type: categorical, choices: ["dict(net_arch=[64, 64])", "dict(net_arch=[128, 128])"]}

Keys are config overrides as in ``shimmy-env study --set`` (the hyperparameter section by
default, ``shimmy_env.KEY`` for the other).  The output: ``OUT/best_config.yaml`` (the
config with the best trial's values and the config's own training budget; ``shimmy-env
train --config OUT/best_config.yaml``), ``OUT/tune_trials.csv`` and ``OUT/tune_summary.json``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import math
import os
import socket
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from ..common import ENV_ID, to_jsonable
from ..outlock import output_lock
from .cluster import ScaleError, require_ray, restored_threads, single_thread, task_options
from .study import apply_overrides, parse_overrides, yaml_value

__all__ = ["DEFAULT_SPACES", "TuneSettings", "load_space", "make_storage", "run_tune"]

#: Default search spaces: override key -> distribution (``type`` float / int / categorical).
DEFAULT_SPACES: dict[str, dict[str, dict[str, Any]]] = {
    "ppo": {
        "learning_rate": {"type": "float", "low": 3.0e-5, "high": 1.0e-3, "log": True},
        "n_epochs": {"type": "int", "low": 3, "high": 15},
        "gamma": {"type": "float", "low": 0.95, "high": 0.995},
        "clip_range": {"type": "float", "low": 0.1, "high": 0.3},
        "env_kwargs.reward.effort": {"type": "float", "low": 0.1, "high": 1.0},
    },
    "sac": {
        "learning_rate": {"type": "float", "low": 3.0e-5, "high": 1.0e-3, "log": True},
        "gamma": {"type": "float", "low": 0.95, "high": 0.995},
        "tau": {"type": "float", "low": 0.002, "high": 0.05, "log": True},
        "env_kwargs.reward.effort": {"type": "float", "low": 0.1, "high": 1.0},
    },
}
DEFAULT_SPACES["td3"] = dict(DEFAULT_SPACES["sac"])

_TYPES = ("float", "int", "categorical")

#: User attribute of a trial stopped by Ctrl-C (Optuna state FAIL): not counted as finished,
#: run again (same parameters) by the next :func:`run_tune` of the study.
INTERRUPTED = "interrupted"
#: User attribute of such a re-run: the number of the interrupted trial.
RERUN_OF = "rerun_of"
#: User attribute of a trial, set when it starts: who runs it, ``{"pid", "host", "out"}`` (the
#: worker process, its host, the resolved output folder), so that the next :func:`run_tune`
#: can tell a trial left ``RUNNING`` by a process that died (``kill -9``, a crash, a lost
#: machine) from one that another process is still running (:func:`_fail_stale`).
OWNER = "owner"


def _interrupted(trial: Any) -> bool:
    return bool(trial.user_attrs.get(INTERRUPTED))


def _state_name(trial: Any) -> str:
    """The trial's state as ``tune_trials.csv`` shows it (``INTERRUPTED`` for a Ctrl-C'd FAIL)."""
    return "INTERRUPTED" if _interrupted(trial) else str(trial.state.name)


def _n_finished(study: Any) -> int:
    """Trials that count towards ``n_trials``: complete, pruned or failed, not interrupted."""
    from optuna.trial import TrialState

    states = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL)
    return sum(not _interrupted(t) for t in study.get_trials(deepcopy=False, states=states))


def _owner(out_dir: str | Path) -> dict[str, Any]:
    """The :data:`OWNER` record of a trial started by this process for ``out_dir``."""
    return {"pid": os.getpid(), "host": socket.gethostname(), "out": str(Path(out_dir).resolve())}


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this host (signal 0: nothing is sent)."""
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):  # no such process (or no such PID at all)
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _stale(owner: Any, out: str, host: str) -> bool:
    """Whether a ``RUNNING`` trial of this :data:`OWNER` record has no live process.

    Either it ran for the output folder ``out``, whose lock the caller holds (so the process
    that wrote there has ended: a kernel lock is released when its holder dies), or it ran on
    this host in a process that no longer exists.  A trial without the record (started by
    an older release) or run by a live process elsewhere is left alone.
    """
    if not isinstance(owner, dict):
        return False
    pid = owner.get("pid")
    dead_here = (owner.get("host") == host and isinstance(pid, int) and not isinstance(pid, bool) and pid > 0
                 and not _alive(pid))
    return owner.get("out") == out or dead_here


def _fail_stale(study: Any, storage: Any, out_dir: str | Path) -> int:
    """Mark every ``RUNNING`` trial whose process is gone (:func:`_stale`) as interrupted
    (Optuna ``FAIL`` with the :data:`INTERRUPTED` attribute), so that it is not counted and
    :func:`_requeue_interrupted` runs its parameters again; their number.

    Optuna itself would leave such a trial ``RUNNING`` for ever in a journal file (its
    heartbeat, which fails stale trials, exists for RDB storages only).  Call it holding the
    lock of ``out_dir`` (:func:`shimmy_env.outlock.output_lock`).
    """
    from optuna.trial import TrialState

    out, host = str(Path(out_dir).resolve()), socket.gethostname()
    n = 0
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if _stale(t.user_attrs.get(OWNER), out, host):
            storage.set_trial_user_attr(t._trial_id, INTERRUPTED, True)
            storage.set_trial_state_values(t._trial_id, TrialState.FAIL)
            n += 1
    return n


def _requeue_interrupted(study: Any) -> int:
    """Enqueue the parameters of every interrupted trial not yet re-run; their number."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    done = {t.user_attrs.get(RERUN_OF) for t in trials}
    todo = [t for t in trials if t.state == TrialState.FAIL and _interrupted(t) and t.number not in done]
    for t in todo:
        study.enqueue_trial(t.params, user_attrs={RERUN_OF: t.number})
    return len(todo)


def load_space(source: str | Path | Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """A search space from a YAML file or a mapping, checked (ValueError naming the key)."""
    if isinstance(source, Mapping):
        raw: Any = dict(source)
        name = "<space>"
    else:
        name = str(source)
        try:
            text = Path(source).read_text()
        except OSError as e:
            raise ValueError(f"--space {name!r}: {e.strerror or e}") from None
        raw = yaml_value(text, f"--space {name!r}")
    if not isinstance(raw, dict) or not raw:
        raise ValueError(f"--space {name!r}: expected a mapping KEY: {{type, low, high}} or {{type, choices}}")
    for key, d in raw.items():
        if not isinstance(d, dict) or d.get("type") not in _TYPES:
            raise ValueError(f"--space {name!r}: {key}: needs type {' / '.join(_TYPES)}")
        allowed = {"type", "choices"} if d["type"] == "categorical" else {"type", "low", "high", "log"}
        bad = sorted(set(d) - allowed)
        if bad:
            raise ValueError(f"--space {name!r}: {key}: unknown field {bad[0]!r}; allowed {sorted(allowed)}")
        if d["type"] == "categorical":
            if not isinstance(d.get("choices"), list) or not d["choices"]:
                raise ValueError(f"--space {name!r}: {key}: categorical needs a non-empty list of choices")
        else:
            lo: Any = d.get("low")
            hi: Any = d.get("high")
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (lo, hi)) or not lo < hi:
                raise ValueError(f"--space {name!r}: {key}: needs numbers low < high (got {lo!r}, {hi!r})")
            if d.get("log") and lo <= 0:
                raise ValueError(f"--space {name!r}: {key}: a log range needs low > 0 (got {lo!r})")
    return raw


def make_storage(storage: str, *, parallel: bool) -> Any:
    """The Optuna storage of ``storage``: an RDB URL, or a journal file path.

    Raises ValueError for SQLite with parallel workers (it locks and fails).
    """
    import optuna
    from optuna.storages.journal import JournalFileBackend

    text = str(storage)
    if text.startswith("sqlite"):
        if parallel:
            raise ScaleError(f"--storage {text!r}: SQLite cannot take parallel workers (database locks); use a "
                             "journal file path (one machine) or a PostgreSQL / MySQL URL (a cluster)")
        return optuna.storages.RDBStorage(text)
    if "://" in text:
        return optuna.storages.RDBStorage(text, heartbeat_interval=60)
    path = Path(text)
    if not text.strip() or path.is_dir():
        raise ScaleError(f"--storage {text!r} is a directory; give a journal file path (e.g. DIR/tune.log) or an "
                         "RDB URL")
    path.parent.mkdir(parents=True, exist_ok=True)
    return optuna.storages.JournalStorage(JournalFileBackend(str(path)))


@dataclasses.dataclass(frozen=True)
class TuneSettings:
    """Everything a worker needs (picklable: the storage travels as its URL / path).

    Attributes
    ----------
    base : dict
        The config in file layout, fixed overrides applied.
    config_name : str or None
    space : dict
        The search space (:func:`load_space`).
    storage : str
        URL or journal path.
    study_name : str
    n_trials : int
        Trials of the study in total (finished, pruned or failed; running workers may add
        a few more).
    n_timesteps : int
        Training budget of a trial [env-steps].
    n_stages : int
        Intermediate evaluations per trial (pruning points).
    grid : dict
        Validation :class:`~shimmy_env.evaluation.EvalGrid` arguments.
    effort_weight : float
        Objective = suppression rate - effort_weight x mean effort.
    out_dir : str
    seed : int
        Seed of the samplers (worker k: seed + k) and of the trials' training.
    parallel : bool
        More than one worker (SQLite refused).
    """

    base: dict[str, Any]
    config_name: str | None
    space: dict[str, dict[str, Any]]
    storage: str
    study_name: str
    n_trials: int
    n_timesteps: int
    n_stages: int
    grid: dict[str, Any]
    effort_weight: float
    out_dir: str
    seed: int
    parallel: bool


def _suggest(trial: Any, space: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    out = {}
    for key, d in space.items():
        if d["type"] == "categorical":
            out[key] = trial.suggest_categorical(key, d["choices"])
        elif d["type"] == "int":
            out[key] = trial.suggest_int(key, int(d["low"]), int(d["high"]), log=bool(d.get("log", False)))
        else:
            out[key] = trial.suggest_float(key, float(d["low"]), float(d["high"]), log=bool(d.get("log", False)))
    return out


def _rollout_steps(raw: Mapping[str, Any]) -> int:
    """Env-steps of one learning round (PPO: n_envs x n_steps; off-policy: n_envs)."""
    hp = raw[ENV_ID]
    n_envs = int(hp.get("n_envs", 1))
    return n_envs * int(hp.get("n_steps", 2048)) if raw.get("shimmy_env", {}).get("algo", "ppo") == "ppo" else n_envs


def validation_grid(raw: Mapping[str, Any], **overrides: Any) -> Any:
    """The validation grid of a config (its ``shimmy_env.eval`` points, the tuning grid's seed,
    the policy's env settings, passive reference c_max)."""
    from ..evaluation import POLICY_ENV_KEYS, EvalGrid
    from ..evaluation.rollout import probe
    from ..train import validate

    cfg = validate(dict(raw), "<tune>")
    ev = cfg.settings.eval
    env_kwargs = dict(cfg.hyperparams.get("env_kwargs") or {})
    policy_env = {k: env_kwargs[k] for k in POLICY_ENV_KEYS if k in env_kwargs}
    c, _, _ = probe(policy_env)
    kw: dict[str, Any] = {"speeds_kmh": ev.speeds_kmh, "free_plays_rad": ev.free_plays_rad,
                          "ic_scales": ev.ic_scales, "env_kwargs": policy_env, "passive_sweep": (c.c_max,)}
    kw.update(overrides)
    return EvalGrid(**kw)


def _objective(s: TuneSettings) -> Any:
    """The Optuna objective: train in stages, evaluate after each, report, prune."""
    import optuna

    def objective(trial: Any) -> float:
        from ..evaluation import evaluate
        from ..train import train, validate

        trial.set_user_attr(OWNER, _owner(s.out_dir))  # for the next run, should this process die
        params = _suggest(trial, s.space)
        raw = apply_overrides(s.base, params)
        step = _rollout_steps(raw)
        stage = max(step, int(math.ceil(s.n_timesteps / s.n_stages / step)) * step)
        raw = apply_overrides(raw, {"shimmy_env.checkpoint_freq": stage})
        cfg = dataclasses.replace(validate(raw, f"tune trial {trial.number}"), name=s.config_name)
        run = Path(s.out_dir) / "trials" / f"trial_{trial.number:04d}" / "run"
        grid = validation_grid(raw, **s.grid)
        value = math.nan
        for k in range(1, s.n_stages + 1):
            t0 = time.perf_counter()
            try:
                if k == 1:
                    res = train(cfg, seed=s.seed, n_timesteps=stage, run_dir=run, progress_bar=False)
                else:
                    res = train(resume=run, n_timesteps=stage * k, progress_bar=False)
                if res.status == "interrupted":  # training caught the Ctrl-C: the trial is not finished
                    raise KeyboardInterrupt
                if res.status != "completed" or res.num_timesteps < stage * k:
                    raise RuntimeError(f"training stopped at {res.num_timesteps:,} of {stage * k:,} env-steps "
                                       f"(status {res.status})")
                model = str(res.model_path)
                ev = evaluate([model], grid, traces=False)
            except KeyboardInterrupt:  # FAIL in the storage, marked: the next run runs it again
                trial.set_user_attr(INTERRUPTED, True)
                raise
            summ = ev.summaries[model]
            value = summ.suppression_rate - s.effort_weight * summ.mean_effort
            trial.set_user_attr(f"stage{k}", {"num_timesteps": res.num_timesteps, "suppression_rate":
                                              summ.suppression_rate, "mean_effort": summ.mean_effort,
                                              "wall_s": time.perf_counter() - t0})
            trial.set_user_attr("suppression_rate", summ.suppression_rate)
            trial.set_user_attr("mean_effort", summ.mean_effort)
            trial.report(value, res.num_timesteps)
            if k < s.n_stages and trial.should_prune():
                raise optuna.TrialPruned()
        return value

    return objective


def run_worker(s: TuneSettings, worker: int = 0) -> int:
    """One storage worker: ``optimize`` until the study has ``n_trials`` finished trials;
    returns the number of trials this worker ran."""
    single_thread()
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name=s.study_name, storage=make_storage(s.storage, parallel=s.parallel),
                              sampler=optuna.samplers.TPESampler(seed=s.seed + worker, n_startup_trials=5),
                              pruner=optuna.pruners.MedianPruner(n_startup_trials=2, n_warmup_steps=0))
    ran = 0

    def count(study: Any, trial: Any) -> None:
        nonlocal ran
        ran += 1
        if _n_finished(study) >= s.n_trials:  # Optuna's MaxTrialsCallback, interrupted trials not counted
            study.stop()

    if _n_finished(study) < s.n_trials:
        log = logging.getLogger("optuna.study._optimize")  # where Optuna logs a failed trial
        quiet = _QuietInterrupt()
        log.addFilter(quiet)
        try:
            study.optimize(_objective(s), n_trials=s.n_trials, catch=(Exception,), callbacks=[count])
        finally:
            log.removeFilter(quiet)
    return ran


class _QuietInterrupt(logging.Filter):
    """Drop Optuna's report of a trial stopped by Ctrl-C (a warning with the whole traceback,
    then "Trial N failed with value None."): the command says "interrupted" in one line.
    A trial that failed by an exception is still reported."""

    def __init__(self) -> None:
        super().__init__()
        self.trials: set[str] = set()

    def filter(self, record: logging.LogRecord) -> bool:  # noqa: D102
        exc = record.exc_info[0] if record.exc_info else None
        msg = record.getMessage()
        if exc is not None and issubclass(exc, KeyboardInterrupt):
            self.trials.add(msg.split(" failed", 1)[0])  # "Trial N"
            return False
        return not any(msg.startswith(f"{t} failed with value") for t in self.trials)


def run_tune(config: str | Path, n_trials: int, storage: str, out_dir: str | Path, *,
             overrides: Sequence[str] = (), space: str | Path | Mapping[str, Any] | None = None,
             study_name: str | None = None, n_timesteps: int | None = None, n_stages: int = 3,
             grid: Mapping[str, Any] | None = None, effort_weight: float = 0.25, seed: int = 0,
             executor: str = "local", n_workers: int | None = None) -> dict[str, Any]:
    """Run (or continue) a search; write ``best_config.yaml``, ``tune_trials.csv`` and
    ``tune_summary.json`` to ``out_dir``; return the summary.

    Parameters
    ----------
    config : str or Path
        Packaged config name or YAML file.
    n_trials : int
        Trials in total (a re-run with the same storage counts the earlier ones).
    storage : str
        Journal file path or RDB URL (:func:`make_storage`).
    out_dir : str or Path
        Output folder (the trials' run directories go to ``out_dir/trials/``).
    overrides : sequence of str
        Fixed overrides (``KEY=VALUE;...``) applied before the search.
    space : path or mapping, optional
        Search space (default :data:`DEFAULT_SPACES` of the config's algorithm).
    study_name : str, optional
        Default ``tune-<config name>``.
    n_timesteps : int, optional
        Training budget per trial [env-steps] (default the config's).
    n_stages : int
        Intermediate evaluations (pruning points) per trial.
    grid : mapping, optional
        Overrides of the validation grid (e.g. ``t_end_s``).
    effort_weight : float
        Objective = suppression rate - effort_weight x mean effort.
    seed : int
    executor : str
        ``local`` (one worker here) or ``ray`` (``n_workers`` tasks; inside a Ray session).
    n_workers : int, optional
        Parallel workers with ``ray`` (default the cluster's CPU count, at most n_trials).

    Returns
    -------
    dict
    """
    import optuna

    from ..train import load, validate

    if n_trials < 1 or n_stages < 1:
        raise ValueError(f"n_trials = {n_trials}, n_stages = {n_stages}: both must be >= 1")
    if not math.isfinite(effort_weight) or effort_weight < 0:
        raise ValueError(f"effort_weight = {effort_weight} must be finite and >= 0")
    base_cfg = load(config)
    raw = base_cfg.to_dict()
    for text in overrides:
        raw = apply_overrides(raw, parse_overrides(text))
    try:
        cfg = validate(dict(raw), f"--set {list(overrides)!r}")
    except ValueError as e:
        raise ScaleError(str(e)) from None
    algo = cfg.settings.algo
    sp = load_space(space) if space is not None else DEFAULT_SPACES[algo]
    for key in sp:  # every key must be a valid override of this config
        d = sp[key]
        probe_value = d["choices"][0] if d["type"] == "categorical" else d["low"]
        try:
            validate(apply_overrides(raw, {key: probe_value}), f"--space key {key!r}")
        except ValueError as e:
            raise ScaleError(str(e)) from None
    if executor not in ("local", "ray"):
        raise ValueError(f"executor = {executor!r}; choose local or ray")
    if executor == "ray":
        from .cluster import cluster_cpus

        workers = max(1, min(n_trials, n_workers or cluster_cpus()))
    else:
        workers = 1
    name = study_name or f"tune-{base_cfg.name}"
    budget = int(n_timesteps or cfg.hyperparams["n_timesteps"])
    from ..limits import check_total_training

    check_total_training(int(n_trials), int(n_trials) * budget, "tune")  # trials x budget, before anything trains
    settings = TuneSettings(base=raw, config_name=base_cfg.name, space=sp, storage=str(storage), study_name=name,
                            n_trials=int(n_trials), n_timesteps=budget, n_stages=int(n_stages),
                            grid=dict(grid or {}), effort_weight=float(effort_weight), out_dir=str(out_dir),
                            seed=int(seed), parallel=workers > 1)
    store = make_storage(settings.storage, parallel=settings.parallel)
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # no INFO lines (the study's creation) on stderr
    with output_lock(out_dir, "shimmy-env tune"):  # taken once with the command's own lock
        study0 = optuna.create_study(study_name=name, storage=store, direction="maximize", load_if_exists=True)
        _fail_stale(study0, store, out_dir)  # left RUNNING by a process that died: interrupted
        _requeue_interrupted(study0)
        t0 = time.perf_counter()
        if executor == "ray":
            ray = require_ray()
            task = ray.remote(run_worker).options(**task_options())
            ray.get([task.remote(settings, k) for k in range(workers)])
        else:
            with restored_threads():
                run_worker(settings, 0)
        study = optuna.load_study(study_name=name, storage=store)
        return _write_outputs(study, settings, raw, base_cfg, Path(out_dir), time.perf_counter() - t0, workers)


def _write_outputs(study: Any, s: TuneSettings, raw: dict[str, Any], base_cfg: Any, out: Path, wall: float,
                   workers: int) -> dict[str, Any]:
    """Write ``tune_trials.csv``, ``best_config.yaml`` and ``tune_summary.json``; return the summary."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    keys = list(s.space)
    with open(out / "tune_trials.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["number", "state", "value", "suppression_rate", "mean_effort", "last_step", *keys])
        for t in trials:
            last = max(t.intermediate_values) if t.intermediate_values else ""
            w.writerow([t.number, _state_name(t), "" if t.value is None else t.value,
                        t.user_attrs.get("suppression_rate", ""), t.user_attrs.get("mean_effort", ""), last,
                        *[t.params.get(k, "") for k in keys]])
    done = [t for t in trials if t.state == TrialState.COMPLETE]
    summary: dict[str, Any] = {
        "study_name": s.study_name, "storage": s.storage, "n_trials": len(trials), "workers": workers,
        "states": {st: sum(_state_name(t) == st for t in trials) for st in [*(x.name for x in TrialState),
                                                                              "INTERRUPTED"]},
        "objective": f"suppression_rate - {s.effort_weight:g} x mean_effort on the validation grid",
        "validation_grid": validation_grid(raw, **s.grid).to_dict(), "space": s.space,
        "n_timesteps_per_trial": s.n_timesteps, "n_stages": s.n_stages, "wall_time_s": wall, "best": None,
    }
    if done:
        best = study.best_trial
        best_raw = apply_overrides(raw, best.params)
        best_raw[ENV_ID]["n_timesteps"] = base_cfg.hyperparams["n_timesteps"]
        header = (f"# best of Optuna study {s.study_name!r} (trial {best.number}, objective {best.value:.6g}: "
                  f"suppression {best.user_attrs.get('suppression_rate')}, effort "
                  f"{best.user_attrs.get('mean_effort')} on the validation grid)\n"
                  f"# tuned values: {json.dumps(best.params)}\n")
        (out / "best_config.yaml").write_text(header + yaml.safe_dump(best_raw, sort_keys=False))
        summary["best"] = {"number": best.number, "value": best.value, "params": best.params,
                           "suppression_rate": best.user_attrs.get("suppression_rate"),
                           "mean_effort": best.user_attrs.get("mean_effort"),
                           "config": str(out / "best_config.yaml")}
    (out / "tune_summary.json").write_text(json.dumps(to_jsonable(summary), indent=2) + "\n")
    return summary
