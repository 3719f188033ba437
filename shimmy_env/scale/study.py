"""Training studies: a config trained over seeds x overrides, every trial evaluated on the
held-out grid (``shimmy-env study``).

A *variant* is the config with one set of overrides (``KEY=VALUE;KEY=VALUE``, see
:func:`parse_overrides`; no overrides: the config as is); a *trial* is a variant x a seed.
Each trial runs as one task (on Ray: 1 CPU, one numba / OpenMP / torch thread; locally: in
this process, one after the other): :func:`shimmy_env.train.train` into
``OUT/trials/<trial id>/run/``, then :func:`shimmy_env.evaluation.evaluate` of its
``model.zip`` on the held-out grid (``named_grid("heldout")``, with the policy's env
settings) into ``OUT/trials/<trial id>/eval/``; the trial's result goes to
``OUT/trials/<trial id>/trial.json``.  The evaluation's passive reference is the one damper
c_max (the same for every trial; run ``shimmy-env evaluate --grid heldout`` on the chosen
models for the full passive comparison).

The driver writes ``OUT/study.csv`` (one row per trial, rewritten as trials finish),
``OUT/study_summary.json`` (per variant over its seeds: mean, min and max of suppression
rate and mean effort, mean wall time) and ``OUT/study.png``.  A trial is ``ok`` only once its
training reached the budget and its evaluation completed.  A re-run skips the trials with a
``trial.json`` of status ``ok``; the others (``failed``, ``interrupted``) run again from the
start, in a clean trial folder.  A failed trial is recorded with its error and the study goes
on; Ctrl-C records the running trial as ``interrupted`` and stops the study (the command
exits 130).  On Ray, the driver's Ctrl-C cancels the running trials, which record themselves
``interrupted``; a trial whose worker is interrupted (a SIGTERM after Ray's retries, a
cancel) is recorded ``interrupted`` too and the study goes on (a Ray worker ignores SIGINT).
On a cluster ``OUT`` must be on storage every node shares (the tasks write the run
directories).
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import hashlib
import json
import math
import shutil
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..common import ENV_ID, to_jsonable
from .cluster import NODE_RETRIES, ScaleError, require_ray, restored_threads, single_thread, task_options

__all__ = ["STUDY_COLUMNS", "Trial", "apply_overrides", "parse_overrides", "run_study", "run_trial",
           "summarize_study", "yaml_value"]

#: Columns of ``study.csv``.
STUDY_COLUMNS: tuple[str, ...] = ("trial", "variant", "overrides", "seed", "status", "suppression_rate",
                                  "mean_effort", "failure_rate", "n_episodes", "num_timesteps", "train_wall_s",
                                  "eval_wall_s", "wall_time_s", "run_dir", "error")


def yaml_value(text: str, what: str) -> Any:
    """``text`` read as YAML (``safe_load``: plain data only), its bracket nesting limited
    first (:func:`shimmy_env.limits.check_nesting`); ValueError naming ``what`` otherwise."""
    from ..limits import check_nesting

    check_nesting(text, what)
    try:
        return yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError) as e:
        raise ValueError(f"{what}: invalid YAML ({' '.join(str(e).split())[:200]})") from None


def _value(text: str, what: str) -> Any:
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return yaml_value(text, what)


def parse_overrides(text: str) -> dict[str, Any]:
    """One variant's overrides from ``KEY=VALUE;KEY=VALUE`` (values are YAML: numbers, lists,
    ``true``, ...).

    A KEY is a dotted path in the config file's layout; without a section prefix
    (``NLGShimmy-v0.`` or ``shimmy_env.``) it is in the hyperparameter section
    (``learning_rate``, ``env_kwargs.reward.effort``).  Raises ValueError naming the value.
    """
    out: dict[str, Any] = {}
    for part in str(text).split(";"):
        part = part.strip()
        if not part:
            continue
        key, sep, val = part.partition("=")
        key = key.strip()
        if not sep or not key or any(not k for k in key.split(".")):
            raise ValueError(f"--set {part!r}: expected KEY=VALUE (KEY a dotted config path)")
        out[key] = _value(val.strip(), f"--set {key}")
    if not out:
        raise ValueError(f"--set {text!r}: no KEY=VALUE")
    return out


def apply_overrides(raw: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of the config mapping ``raw`` (file layout) with the overrides set."""
    out = copy.deepcopy(dict(raw))
    for key, value in overrides.items():
        parts = key.split(".")
        if parts[0] not in (ENV_ID, "shimmy_env"):
            parts = [ENV_ID, *parts]
        node = out
        for p in parts[:-1]:
            nxt = node.get(p)
            if nxt is None:
                nxt = node[p] = {}
            if not isinstance(nxt, dict):
                raise ValueError(f"--set {key}: {p!r} is not a section of the config")
            node = nxt
        node[parts[-1]] = value
    return out


@dataclass(frozen=True)
class Trial:
    """One trial of a study.

    Attributes
    ----------
    trial_id : str
        ``<variant>__seed<seed>`` (the folder under ``OUT/trials``).
    variant : str
        ``base`` or ``v<i>-<hash>`` of the overrides.
    overrides : str
        The overrides as given (``KEY=VALUE;...``; empty for ``base``).
    seed : int
    config : dict
        The resolved config in file layout (overrides applied, validated).
    config_name : str or None
        The packaged config's name or the file's stem (for the model card).
    n_timesteps : int or None
        Training budget override [env-steps].
    grid : dict
        :func:`~shimmy_env.evaluation.named_grid` arguments: ``name`` and overrides
        (``t_end_s``, ...).
    trial_dir : str
    """

    trial_id: str
    variant: str
    overrides: str
    seed: int
    config: dict[str, Any]
    config_name: str | None
    n_timesteps: int | None
    grid: dict[str, Any]
    trial_dir: str


def _variant_name(i: int, text: str) -> str:
    return "base" if not text else f"v{i}-{hashlib.sha1(text.encode()).hexdigest()[:8]}"


def _eval_grid(trial: Trial) -> Any:
    """The trial's evaluation grid (with the policy's env settings; passive reference c_max)."""
    from ..evaluation import POLICY_ENV_KEYS, named_grid
    from ..evaluation.rollout import probe

    env_kwargs = dict(trial.config[ENV_ID].get("env_kwargs") or {})
    policy_env = {k: env_kwargs[k] for k in POLICY_ENV_KEYS if k in env_kwargs}
    kw = {k: v for k, v in trial.grid.items() if k != "name"}
    cfg, _, _ = probe(policy_env)
    return named_grid(trial.grid.get("name", "heldout"), env_kwargs=policy_env, passive_sweep=(cfg.c_max,), **kw)


def run_trial(trial: Trial) -> dict[str, Any]:
    """Train and evaluate one trial (single-threaded, in a clean ``run/`` and ``eval/``); the
    row of ``study.csv`` (also written to ``trial_dir/trial.json``).

    Status ``ok`` only once training reached its budget and the evaluation completed.
    Failures are caught: status ``failed`` and the error (training that stopped short of its
    budget included).  An interrupt (Ctrl-C: training stops and returns ``interrupted``, or a
    KeyboardInterrupt / SystemExit anywhere in the trial) is recorded as ``interrupted`` in
    ``trial.json`` and raised again."""
    single_thread()
    t0 = time.perf_counter()
    row: dict[str, Any] = {"trial": trial.trial_id, "variant": trial.variant, "overrides": trial.overrides,
                           "seed": trial.seed, "run_dir": str(Path(trial.trial_dir) / "run")}
    stop: BaseException | None = None
    try:
        from ..evaluation import evaluate, write_outputs
        from ..train import train, validate

        cfg = dataclasses.replace(validate(copy.deepcopy(trial.config), f"study trial {trial.trial_id}"),
                                  name=trial.config_name)
        for sub in ("run", "eval"):  # what an unfinished earlier attempt left is not this run's
            shutil.rmtree(Path(trial.trial_dir) / sub, ignore_errors=True)
        res = train(cfg, seed=trial.seed, n_timesteps=trial.n_timesteps, run_dir=row["run_dir"],
                    progress_bar=False)
        budget = int(res.config.hyperparams["n_timesteps"])
        if res.status == "interrupted":
            raise _Interrupted(f"interrupted at {res.num_timesteps:,} of {budget:,} env-steps")
        if res.status != "completed" or res.num_timesteps < budget:
            raise RuntimeError(f"training stopped at {res.num_timesteps:,} of {budget:,} env-steps "
                               f"(status {res.status})")
        t1 = time.perf_counter()
        model = str(res.model_path)
        grid = _eval_grid(trial)
        out = Path(trial.trial_dir) / "eval"
        ev = evaluate([model], grid, out_dir=out, traces=False, command=f"shimmy-env study (trial {trial.trial_id})")
        write_outputs(ev, out, plots=False)
        s = ev.summaries[model]
        row.update(status="ok", suppression_rate=s.suppression_rate, mean_effort=s.mean_effort,
                   failure_rate=s.failure_rate, n_episodes=s.n_episodes, num_timesteps=res.num_timesteps,
                   train_wall_s=t1 - t0, eval_wall_s=time.perf_counter() - t1, error="")
    except (KeyboardInterrupt, SystemExit) as e:  # Ctrl-C, SIGTERM: recorded, then raised again
        row.update(status="interrupted", error=str(e) if isinstance(e, _Interrupted) else
                   f"interrupted ({type(e).__name__})")
        stop = e
    except Exception as e:  # noqa: BLE001 - a failed trial is recorded, the study goes on
        row.update(status="failed", error=f"{type(e).__name__}: {e}".splitlines()[0][:500],
                   traceback=traceback.format_exc())
    row["wall_time_s"] = time.perf_counter() - t0
    path = Path(trial.trial_dir) / "trial.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_jsonable(row), indent=2) + "\n")
    if stop is not None:
        raise stop
    return row


#: A trial's attempt marker on Ray (in its trial folder while a task runs it).
ATTEMPT_FILE = ".attempt.json"


def _ray_trial(trial: Trial, token: str) -> dict[str, Any]:
    """:func:`run_trial` in a Ray task that Ray re-runs after a lost node.

    ``token`` names the driver's submission.  Each attempt first reads the trial folder's
    :data:`ATTEMPT_FILE`: if an earlier attempt of the same submission wrote it, that attempt
    died with its node (or worker) mid-trial and may have left a half-written run directory,
    checkpoint, evaluation or ``trial.json`` (the nodes share the study folder), so the folder
    is removed and the trial starts clean.  The marker (token, attempt, host, pid) is then
    written atomically, and removed once :func:`run_trial` has returned.  The trial's
    ``trial.json`` of an earlier run is removed too (the driver submits only trials that are
    not ``ok``), so the one the driver reads after a failed task is this submission's: an
    attempt stopped by an interrupt (the driver's cancel: KeyboardInterrupt; SIGTERM:
    SystemExit) records ``interrupted`` there, and the driver keeps that status
    (:func:`_ray_row`).
    """
    import os
    import socket

    folder = Path(trial.trial_dir)
    marker = folder / ATTEMPT_FILE
    try:
        prev = json.loads(marker.read_text())
    except (OSError, ValueError):
        prev = None
    attempt = 1
    if isinstance(prev, dict) and prev.get("token") == token:
        attempt = int(prev.get("attempt", 1)) + 1
        shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True, exist_ok=True)
    tmp = marker.with_name(f"{ATTEMPT_FILE}.tmp{os.getpid()}")
    tmp.write_text(json.dumps({"token": token, "attempt": attempt, "host": socket.gethostname(),
                               "pid": os.getpid()}) + "\n")
    os.replace(tmp, marker)
    (folder / "trial.json").unlink(missing_ok=True)
    try:
        return run_trial(trial)
    finally:  # not reached when the node dies: the marker tells the retry
        marker.unlink(missing_ok=True)


#: How long the driver waits for a cancelled trial to record itself [s] (training saves the
#: model so far first).
CANCEL_WAIT_S = 120.0


def _ray_row(ray: Any, ref: Any, trial: Trial, *, cancelled: bool = False) -> dict[str, Any]:
    """The row of a trial's Ray task ``ref``: its result, or the record of a task that raised.

    A task stopped by an interrupt is ``interrupted`` (the next run trains it again), not
    ``failed``: the driver cancelled it (``cancelled``, Ctrl-C of the driver; Ray raises
    ``TaskCancelledError``), a KeyboardInterrupt ended it, or its last attempt recorded
    ``interrupted`` in ``trial.json`` (a SIGTERM in the worker: Ray's handler raises
    SystemExit, the worker exits, and Ray retries the task up to :data:`NODE_RETRIES` times
    before reporting ``WorkerCrashedError``).  Any other exception (retries used up after a
    lost node, ...) is ``failed``.
    """
    try:
        return dict(ray.get(ref, timeout=CANCEL_WAIT_S if cancelled else None))
    except Exception as e:  # noqa: BLE001 - recorded, the study goes on
        last = _recorded(trial)  # _ray_trial removed an older one: this is the last attempt's
        if last is not None and last.get("status") == "interrupted":
            return last
        row: dict[str, Any] = {"trial": trial.trial_id, "variant": trial.variant, "overrides": trial.overrides,
                               "seed": trial.seed, "run_dir": str(Path(trial.trial_dir) / "run")}
        if cancelled or isinstance(e, ray.exceptions.TaskCancelledError):
            row.update(status="interrupted", error=f"interrupted ({type(e).__name__})")
        else:
            row.update(status="failed", error=f"{type(e).__name__}: {e}".splitlines()[0][:500])
        return row


class _Interrupted(KeyboardInterrupt):
    """Training returned ``interrupted`` (it caught the Ctrl-C and saved the model so far)."""


def _prepare(config: str | Path, seeds: Sequence[int], overrides: Sequence[str], out: Path,
             n_timesteps: int | None, grid: Mapping[str, Any]) -> list[Trial]:
    """The trials (variants x seeds), every variant's config validated (ScaleError naming it)."""
    from ..limits import check_total_training
    from ..train import load, validate

    base = load(config)
    raw0 = base.to_dict()
    trials = []
    total = 0
    texts = list(overrides) or [""]
    if len(set(texts)) != len(texts):
        raise ValueError(f"--set {texts!r}: the same variant is given twice")
    for i, text in enumerate(texts):
        raw = apply_overrides(raw0, parse_overrides(text)) if text else raw0
        try:
            cfg = validate(copy.deepcopy(raw), f"--set {text!r}")
        except ValueError as e:
            raise ScaleError(str(e)) from None
        total += int(n_timesteps or cfg.hyperparams["n_timesteps"]) * len(seeds)
        name = _variant_name(i, text)
        for seed in seeds:
            tid = f"{name}__seed{seed}"
            trials.append(Trial(tid, name, text, int(seed), raw, base.name, n_timesteps, dict(grid),
                                str(out / "trials" / tid)))
    check_total_training(len(trials), total, "study")  # trials x budget, before anything trains
    return trials


def _recorded(trial: Trial) -> dict[str, Any] | None:
    """The row in the trial's ``trial.json``, or None."""
    path = Path(trial.trial_dir) / "trial.json"
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) else None


def _finished(trial: Trial) -> dict[str, Any] | None:
    """The row of a trial finished by an earlier run (``trial.json`` of status ok), or None."""
    row = _recorded(trial)
    return row if row is not None and row.get("status") == "ok" else None


def _write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(STUDY_COLUMNS), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in STUDY_COLUMNS})
    tmp.replace(path)


def _stats(values: Sequence[float]) -> dict[str, float | None]:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    if not v:
        return {"mean": None, "min": None, "max": None}
    return {"mean": sum(v) / len(v), "min": min(v), "max": max(v)}


def summarize_study(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Per variant over its seeds: trials ok / failed, mean and min-max of suppression rate
    and mean effort [-], mean wall time [s]."""
    out: dict[str, Any] = {}
    for r in rows:
        v = out.setdefault(r["variant"], {"overrides": r["overrides"], "seeds": [], "failed_seeds": [], "_rows": []})
        (v["seeds"] if r["status"] == "ok" else v["failed_seeds"]).append(r["seed"])
        if r["status"] == "ok":
            v["_rows"].append(r)
    for v in out.values():
        ok = v.pop("_rows")
        v["n_ok"], v["n_failed"] = len(v["seeds"]), len(v["failed_seeds"])
        v["suppression_rate"] = _stats([r["suppression_rate"] for r in ok])
        v["mean_effort"] = _stats([r["mean_effort"] for r in ok])
        v["wall_time_s"] = _stats([r["wall_time_s"] for r in ok])
    return out


def _plot(summary: Mapping[str, Any], rows: Sequence[Mapping[str, Any]], path: Path, grid_name: str) -> None:
    """``study.png``: suppression vs effort per trial, mean and min-max per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for k, (name, v) in enumerate(summary.items()):
        ok = [r for r in rows if r["variant"] == name and r["status"] == "ok"]
        if not ok:
            continue
        color = f"C{k % 10}"
        ax.scatter([r["mean_effort"] for r in ok], [100 * r["suppression_rate"] for r in ok], s=16, alpha=0.5,
                   color=color)
        e, s = v["mean_effort"], v["suppression_rate"]
        ax.errorbar([e["mean"]], [100 * s["mean"]], xerr=[[e["mean"] - e["min"]], [e["max"] - e["mean"]]],
                    yerr=[[100 * (s["mean"] - s["min"])], [100 * (s["max"] - s["mean"])]], fmt="o", color=color,
                    capsize=3, label=f"{name} ({v['n_ok']} seeds) {v['overrides']}"[:60])
    ax.set_xlabel("mean effort (mean C_Sh / c_max) [-]")
    ax.set_ylabel(f"suppression rate, {grid_name} grid [%]")
    ax.set_title("study: mean and min-max over seeds")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_study(config: str | Path, seeds: Sequence[int], out_dir: str | Path, *, overrides: Sequence[str] = (),
              n_timesteps: int | None = None, grid: Mapping[str, Any] | None = None, executor: str = "local",
              on_result: Callable[[Mapping[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run (or continue) a study; returns the rows of ``study.csv`` (variant, then seed order).

    Parameters
    ----------
    config : str or Path
        A packaged config name (``ppo``) or a YAML file.
    seeds : sequence of int
    out_dir : str or Path
        The study folder (on shared storage for a cluster).
    overrides : sequence of str
        One ``KEY=VALUE;...`` string per variant (:func:`parse_overrides`); none: the config.
    n_timesteps : int, optional
        Training budget of every trial [env-steps] (default the config's).
    grid : mapping, optional
        The evaluation grid: ``{"name": "heldout", **EvalGrid overrides}`` (default the
        held-out grid).
    executor : str
        ``local`` (trials one after the other in this process) or ``ray`` (one task per
        trial; call inside :func:`~shimmy_env.scale.cluster.ray_session`).
    on_result : callable, optional
        Called with each trial's row as it finishes (progress).

    Returns
    -------
    list of dict
    """
    out = Path(out_dir)
    trials = _prepare(config, seeds, overrides, out, n_timesteps, dict(grid or {"name": "heldout"}))
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, dict[str, Any]] = {}
    todo = []
    for t in trials:
        done = _finished(t)
        if done is not None:
            rows[t.trial_id] = done
        else:
            todo.append(t)
    order = [t.trial_id for t in trials]

    def record(row: dict[str, Any]) -> None:
        rows[row["trial"]] = row
        _write_csv(out / "study.csv", [rows[k] for k in order if k in rows])
        if on_result is not None:
            on_result(row)

    if executor == "ray":
        ray = require_ray()
        import uuid

        # a trial whose node dies is re-run on a live node, from a clean trial folder (_ray_trial)
        task = ray.remote(_ray_trial).options(**task_options(max_retries=NODE_RETRIES))
        token = uuid.uuid4().hex
        refs = {task.remote(t, token): t for t in todo}
        try:
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                for ref in ready:
                    t = refs.pop(ref)
                    record(_ray_row(ray, ref, t))
        except (KeyboardInterrupt, SystemExit):  # Ctrl-C: the running trials record themselves interrupted
            for ref in refs:
                ray.cancel(ref)  # a KeyboardInterrupt inside each running trial
            for ref, t in refs.items():
                record(_ray_row(ray, ref, t, cancelled=True))
            raise
    elif executor == "local":
        for t in todo:
            try:
                with restored_threads():
                    row = run_trial(t)
            except (KeyboardInterrupt, SystemExit):  # the trial is recorded as interrupted: stop here
                last = _recorded(t)
                if last is not None and last.get("status") == "interrupted":
                    rows[t.trial_id] = last
                    _write_csv(out / "study.csv", [rows[k] for k in order if k in rows])
                raise
            record(row)
    else:
        raise ValueError(f"executor = {executor!r}; choose local or ray")
    final = [rows[k] for k in order]
    _write_csv(out / "study.csv", final)
    summary = summarize_study(final)
    (out / "study_summary.json").write_text(json.dumps(to_jsonable({"config": str(config), "seeds": list(seeds),
                                                                    "variants": summary}), indent=2) + "\n")
    _plot(summary, final, out / "study.png", str((grid or {}).get("name", "heldout")))
    return final
