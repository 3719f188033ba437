"""Resuming a run: where to continue from, what a completed run refuses, and what survives.

A run directory is ours when it holds ``meta.json`` (written when a run starts and updated
when it ends) and ``config.yaml``.  Resuming reads the run's own files, SB3's checkpoint
pickles (``checkpoints/ckpt_vecnormalize_<N>_steps.pkl``, the replay buffer) among them:
**resume only run directories you wrote yourself** (unpickling a file runs its code).

* :func:`resume_point`: the newer of the last checkpoint and the ``model.zip`` saved when the
  run stopped (at its true step count; the checkpoint on a tie); refuses a completed run unless more steps are asked
  for, and a directory with nothing to resume;
* :func:`checkpoint_interval`: ``checkpoint_freq`` with ``"auto"`` resolved (a tenth of the
  run, at most 1e6 env-steps) and ``None`` kept (no checkpoints);
* :func:`restore_eval_history`: the EvalCallback of a resumed run starts from the earlier
  ``eval/evaluations.npz`` (and ``eval/domain.npz``) points and best mean reward, so the history is merged and
  ``best/best_model.zip`` is only replaced by a better model;
* :func:`load_npz_normalization`: VecNormalize statistics from the run's ``vecnormalize.npz``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .config import ConfigError

__all__ = ["ResumePoint", "checkpoint_interval", "load_npz_normalization", "mark_started", "resume_point",
           "restore_eval_history"]

AUTO_CHECKPOINT_MAX = 1_000_000


@dataclass(frozen=True)
class ResumePoint:
    """Where a resumed run continues.

    Attributes
    ----------
    path : Path
        The model zip to load (a checkpoint or the run's ``model.zip``).
    steps : int
        Its env-steps.
    vecnormalize_pkl : Path or None
        The checkpoint's VecNormalize pickle (None when resuming from ``model.zip``).
    replay_buffer : Path or None
        The checkpoint's replay buffer (off-policy; None from ``model.zip``).
    from_final_model : bool
        True when continuing from ``model.zip``.
    """

    path: Path
    steps: int
    vecnormalize_pkl: Path | None
    replay_buffer: Path | None
    from_final_model: bool


def read_meta(run_path: Path) -> dict[str, Any]:
    """``meta.json`` of a run directory; ConfigError when it is not one of ours."""
    meta_path = run_path / "meta.json"
    if not meta_path.is_file():
        raise ConfigError(f"--resume {str(run_path)!r}: no meta.json, so not a shimmy_env run directory "
                          "(resume reads the run's own pickles: only resume runs you wrote)")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise ConfigError(f"--resume {str(run_path)!r}: unreadable meta.json ({e})") from None
    if not isinstance(meta, dict):
        raise ConfigError(f"--resume {str(run_path)!r}: meta.json is not a JSON object")
    return meta


def mark_started(run_path: Path, fields: dict[str, Any]) -> None:
    """Write ``meta.json`` at the start of a new run (status ``running``), so that a run that
    dies before it ends is still recognised as ours by ``--resume``."""
    meta_path = run_path / "meta.json"
    if meta_path.exists():
        return
    meta = {"sessions": [], **fields, "status": "running", "num_timesteps": 0,
            "started": time.strftime("%Y-%m-%dT%H:%M:%S")}
    meta_path.write_text(json.dumps(meta, indent=2), encoding="utf-8")


def resume_point(run_path: Path, meta: dict[str, Any], latest_ckpt: tuple[Path, int] | None,
                 ckpt_vecnormalize: Any, ckpt_replay_buffer: Any, target: int) -> ResumePoint:
    """The newer of the last checkpoint and the final ``model.zip`` (see the module docstring).

    Parameters
    ----------
    run_path : Path
    meta : dict
        The run's ``meta.json``.
    latest_ckpt : (Path, int) or None
        :func:`shimmy_env.train.artifacts.latest_checkpoint`.
    ckpt_vecnormalize, ckpt_replay_buffer : callable
        ``(ckpt) -> Path | None`` of :mod:`shimmy_env.train.artifacts`.
    target : int
        The total env-steps asked for.

    Raises
    ------
    ConfigError
        A completed run without more steps asked for, or nothing to resume from.
    """
    done = int(meta.get("num_timesteps") or 0)
    model = run_path / "model.zip"
    if meta.get("status") == "completed" and done >= target:
        raise ConfigError(f"--resume {str(run_path)!r}: the run is complete at {done} env-steps; ask for more with "
                          f"--n-timesteps N (N > {done})")
    final_ok = model.is_file() and meta.get("status") in ("interrupted", "completed")
    if latest_ckpt is not None and not (final_ok and done > latest_ckpt[1]):  # a tie: the checkpoint (its pickles)
        return ResumePoint(latest_ckpt[0], latest_ckpt[1], ckpt_vecnormalize(latest_ckpt),
                           ckpt_replay_buffer(latest_ckpt), False)
    if final_ok:
        return ResumePoint(model, done, None, None, True)
    raise ConfigError(f"--resume {str(run_path)!r}: nothing to resume (no checkpoint and no model.zip); "
                      "start a new run with --config")


def checkpoint_interval(freq: int | str | None, n_timesteps: int) -> int | None:
    """Checkpoint interval [env-steps]: ``freq``, ``"auto"`` -> n_timesteps // 10 (1 .. 1e6), None -> None."""
    if freq is None:
        return None
    if freq == "auto":
        return int(min(AUTO_CHECKPOINT_MAX, max(1, int(n_timesteps) // 10)))
    return int(freq)


def restore_eval_history(eval_cb: Any, run_path: Path, start_steps: int) -> None:
    """Preload ``eval_cb`` (an EvalCallback) with the points of ``eval/evaluations.npz`` up to
    ``start_steps`` and their best mean reward (when ``best/best_model.zip`` exists)."""
    path = run_path / "eval" / "evaluations.npz"
    if not path.is_file():
        return
    try:
        with np.load(path, allow_pickle=False) as z:
            ts, res, lens = z["timesteps"], z["results"], z["ep_lengths"]
    except (OSError, ValueError, KeyError):
        return
    keep = [i for i, t in enumerate(ts) if int(t) <= start_steps]
    eval_cb.evaluations_timesteps = [int(ts[i]) for i in keep]
    eval_cb.evaluations_results = [list(map(float, res[i])) for i in keep]
    eval_cb.evaluations_length = [list(map(int, lens[i])) for i in keep]
    if keep and (run_path / "best" / "best_model.zip").is_file():
        eval_cb.best_mean_reward = float(max(np.mean(res[i]) for i in keep))
    history = getattr(eval_cb, "domain_history", None)  # DomainEvalCallback's eval/domain.npz
    dom = run_path / "eval" / "domain.npz"
    if isinstance(history, dict) and dom.is_file():
        try:
            with np.load(dom, allow_pickle=False) as z:
                cols = {k: np.asarray(z[k], dtype=float) for k in history if k in z.files}
        except (OSError, ValueError):
            return
        if set(cols) == set(history):
            rows = [i for i, t in enumerate(cols["timesteps"]) if t <= start_steps]
            for k in history:
                history[k] = [float(cols[k][i]) for i in rows]


def load_npz_normalization(venv: Any, run_path: Path) -> None:
    """Set the VecNormalize statistics of ``venv`` from the run's ``vecnormalize.npz`` (written
    with ``model.zip``), when both exist."""
    from stable_baselines3.common.vec_env import unwrap_vec_normalize

    from shimmy_env.control.model_card import NormalizationStats

    vn: Any = unwrap_vec_normalize(venv)
    f = run_path / "vecnormalize.npz"
    if vn is None or not f.is_file():
        return
    st = NormalizationStats.load(f)
    vn.obs_rms.mean = np.asarray(st.obs_mean, dtype=np.float64).reshape(vn.obs_rms.mean.shape)
    vn.obs_rms.var = np.asarray(st.obs_var, dtype=np.float64).reshape(vn.obs_rms.var.shape)
    vn.obs_rms.count = float(st.obs_count)
    vn.ret_rms.mean = np.asarray(st.ret_mean, dtype=np.float64).reshape(vn.ret_rms.mean.shape)
    vn.ret_rms.var = np.asarray(st.ret_var, dtype=np.float64).reshape(vn.ret_rms.var.shape)
    vn.ret_rms.count = float(st.ret_count)
