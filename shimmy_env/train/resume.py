"""Resuming a run: where to continue from, what a completed run refuses, and what survives.

A run directory is ours when it holds ``meta.json`` (written when a run starts and updated
when it ends) and ``config.yaml``.  Resuming reads the run's own files, SB3's checkpoint
pickles (``checkpoints/ckpt_vecnormalize_<N>_steps.pkl``, the replay buffer) among them:
**resume only run directories you wrote yourself** (unpickling a file runs its code).

* :func:`resume_point`: the newer of the last checkpoint and the ``model.zip`` saved when the
  run stopped; refuses a completed run unless more steps are asked for, and a directory with
  nothing to resume.  It continues from the last *finished* update.  An on-policy checkpoint
  is taken on an env step inside a rollout, with the policy of the update before, so it
  continues from that update's step count and the rollout is collected again (the
  ``model.zip`` of an interrupted run is saved at its last finished update already,
  :class:`~shimmy_env.train.callbacks.UpdateBoundary`, and wins a tie).  An off-policy run
  (SAC, TD3) continues only from a checkpoint, with its replay buffer, one vector step back
  (the step the checkpoint was taken on is neither stored nor trained on): its ``model.zip``
  holds no replay buffer.  A checkpoint torn by a kill while it was written (:func:`torn_file`:
  a zip without its directory or whose CRCs fail, a pickle without its end) is passed over for
  the one before it; a checkpoint (or ``model.zip``) of a normalising run whose normalisation
  file (or, off-policy, replay buffer) is missing is refused (resuming would restart the
  statistics the model was trained with);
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
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .config import ConfigError

__all__ = ["ResumePoint", "checkpoint_interval", "load_npz_normalization", "mark_started", "resume_point",
           "restore_eval_history", "torn_file"]

AUTO_CHECKPOINT_MAX = 1_000_000


@dataclass(frozen=True)
class ResumePoint:
    """Where a resumed run continues.

    Attributes
    ----------
    path : Path
        The model zip to load (a checkpoint or the run's ``model.zip``).
    steps : int
        The env-steps to continue from: those of its last finished update (see the module).
    vecnormalize_pkl : Path or None
        The checkpoint's VecNormalize pickle (None when resuming from ``model.zip``).
    replay_buffer : Path or None
        The checkpoint's replay buffer (off-policy; None from ``model.zip``).
    from_final_model : bool
        True when continuing from ``model.zip``.
    skipped : tuple of (Path, str)
        Newer checkpoints passed over as torn, with the reason.
    saved_steps : int or None
        The env-steps the file itself counts, when they differ from ``steps`` (None: the same).
    """

    path: Path
    steps: int
    vecnormalize_pkl: Path | None
    replay_buffer: Path | None
    from_final_model: bool
    skipped: tuple[tuple[Path, str], ...] = ()
    saved_steps: int | None = None


#: Entries every SB3 model zip holds.
_ZIP_ENTRIES = ("data", "policy.pth")


def torn_file(path: Path) -> str | None:
    """Why ``path`` (an SB3 model zip or a pickle a checkpoint wrote) is torn, or None when it
    is whole.  Nothing is deserialised: a zip must open, hold ``data`` and ``policy.pth``, and
    pass its CRC checks; a pickle must be non-empty and end with the STOP opcode."""
    try:
        if path.suffix == ".zip":
            with zipfile.ZipFile(path) as z:
                missing = [n for n in _ZIP_ENTRIES if n not in z.namelist()]
                if missing:
                    return f"no {', '.join(missing)} in the zip"
                bad = z.testzip()
                return None if bad is None else f"entry {bad} fails its CRC check"
        size = path.stat().st_size
        if size == 0:
            return "empty file"
        with path.open("rb") as f:
            f.seek(size - 1)
            return None if f.read(1) == b"." else "the pickle is cut short (no STOP opcode at its end)"
    except (OSError, zipfile.BadZipFile, EOFError, ValueError) as e:
        return f"{type(e).__name__}: {e}"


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


def resume_point(run_path: Path, meta: dict[str, Any], checkpoints: list[tuple[Path, int]],
                 ckpt_vecnormalize: Any, ckpt_replay_buffer: Any, target: int, *,
                 normalizes: bool = False, rollout: int | None = None, replay: int | None = None) -> ResumePoint:
    """The newer of the last whole checkpoint and the final ``model.zip`` (see the module docstring).

    Parameters
    ----------
    run_path : Path
    meta : dict
        The run's ``meta.json``.
    checkpoints : list of (Path, int)
        The run's checkpoints, newest first (:func:`shimmy_env.train.artifacts.checkpoints`).
    ckpt_vecnormalize, ckpt_replay_buffer : callable
        ``(ckpt) -> Path | None`` of :mod:`shimmy_env.train.artifacts`.
    target : int
        The total env-steps asked for.
    normalizes : bool
        The run's config normalises observations: a checkpoint needs its VecNormalize file,
        ``model.zip`` its ``vecnormalize.npz``.
    rollout : int, optional
        An on-policy run's env-steps per rollout (``n_envs * n_steps``): a checkpoint at N
        continues from ``((N - 1) // rollout) * rollout``, ``model.zip`` at N from
        ``(N // rollout) * rollout``, and ``model.zip`` wins a tie.
    replay : int, optional
        An off-policy run's env-steps per vector step (``n_envs``): only a checkpoint with its
        replay buffer is a resume point, at N - ``replay``.

    Raises
    ------
    ConfigError
        A completed run without more steps asked for, nothing (whole) to resume from, or a
        resume point without its normalisation file (or, off-policy, its replay buffer).
    """
    done = int(meta.get("num_timesteps") or 0)
    model = run_path / "model.zip"
    if meta.get("status") == "completed" and done >= target:
        raise ConfigError(f"--resume {str(run_path)!r}: the run is complete at {done} env-steps; ask for more with "
                          f"--n-timesteps N (N > {done})")
    final_ok = model.is_file() and meta.get("status") in ("interrupted", "completed") and replay is None

    def ckpt_start(n: int) -> int:
        if rollout is not None:
            return max(0, (n - 1) // rollout * rollout)
        return max(0, n - replay) if replay is not None else n

    final_start = done // rollout * rollout if rollout is not None else done
    skipped: list[tuple[Path, str]] = []
    for ckpt in checkpoints:
        start = ckpt_start(ckpt[1])
        if final_ok and (final_start >= start if rollout is not None else final_start > start):
            break  # model.zip is newer (a tie: on-policy model.zip, saved at the update; else the checkpoint)
        vn, rb = ckpt_vecnormalize(ckpt), ckpt_replay_buffer(ckpt)
        why = next((w for w in (torn_file(f) for f in (ckpt[0], vn, rb) if f is not None) if w is not None), None)
        if why is not None:
            skipped.append((ckpt[0], why))
            continue
        if normalizes and vn is None:
            raise ConfigError(f"--resume {str(run_path)!r}: checkpoint {ckpt[0].name} has no normalisation file "
                              f"(ckpt_vecnormalize_{ckpt[1]}_steps.pkl); resuming would restart the statistics the "
                              "model was trained with. Restore the file, or move the checkpoint away to resume "
                              "from an earlier one")
        if replay is not None and rb is None:
            raise ConfigError(f"--resume {str(run_path)!r}: checkpoint {ckpt[0].name} has no replay buffer "
                              f"(ckpt_replay_buffer_{ckpt[1]}_steps.pkl); resuming would restart it. Restore the "
                              "file, or move the checkpoint away to resume from an earlier one")
        return ResumePoint(ckpt[0], start, vn, rb, False, tuple(skipped), None if start == ckpt[1] else ckpt[1])
    passed = "".join(f"; passed over {p.name} ({why})" for p, why in skipped)
    if final_ok:
        why = torn_file(model)
        if why is not None:
            raise ConfigError(f"--resume {str(run_path)!r}: model.zip is torn ({why}) and no earlier whole "
                              f"checkpoint is newer{passed}")
        if normalizes and not (run_path / "vecnormalize.npz").is_file():
            raise ConfigError(f"--resume {str(run_path)!r}: model.zip has no vecnormalize.npz beside it; resuming "
                              "would restart the statistics the model was trained with. Restore the file")
        return ResumePoint(model, final_start, None, None, True, tuple(skipped),
                           None if final_start == done else done)
    if replay is not None and model.is_file():
        raise ConfigError(f"--resume {str(run_path)!r}: an off-policy run continues from a checkpoint, which holds "
                          f"its replay buffer, and there is no whole one{passed}; model.zip holds no replay buffer "
                          "(resuming from it would restart the buffer). Start a new run with --config, with "
                          "checkpoint_freq set")
    raise ConfigError(f"--resume {str(run_path)!r}: nothing to resume (no whole checkpoint and no model.zip"
                      f"{passed}); start a new run with --config")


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
