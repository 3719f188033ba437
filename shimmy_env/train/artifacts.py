"""The files of a training run directory.

A run directory holds ``model.zip`` and beside it

* ``model_card.json`` and, when the config normalises, ``vecnormalize.npz``: the policy's
  model card and observation (and return) normalisation statistics, in the format of
  :mod:`shimmy_env.control.model_card` (which writes and reads them; no pickle).
  :func:`write_model_card` fills the card in from the training config;
* ``config.yaml`` (the resolved config), ``meta.json`` (git SHA, package versions, sessions
  with timings), ``learning_curve.png``, ``checkpoints/`` (SB3's checkpoints, each with its
  own ``ckpt_vecnormalize_<N>_steps.pkl`` from which a resumed run continues), ``eval/``,
  ``best/``, ``tb/``.

No top-level ``vecnormalize.pkl`` is written.  :func:`export_model_card` writes the card and
the npz for an existing run directory trained before the cards existed: it reads that run's
``vecnormalize.pkl``, so use it on your own runs only.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata as md
import json
import platform
import re
import subprocess
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

import shimmy_env
from shimmy_env import ENV_ID
from shimmy_env.control.model_card import MODEL_CARD_FILE, NORMALIZATION_FILE, ModelCard, NormalizationStats
from shimmy_env.control.sb3 import saved_num_timesteps

from .config import TrainConfig, frame_stack, normalize_kwargs
from .residual import residual_spec

__all__ = ["LEGACY_VECNORMALIZE_PKL", "checkpoints", "demo_env_steps", "export_model_card", "git_sha",
           "latest_checkpoint", "learning_curve_band", "learning_curve_title", "plot_learning_curve", "update_meta",
           "versions", "write_model_card"]

#: SB3's VecNormalize pickle that run directories held beside ``model.zip`` before the model
#: card (only :func:`export_model_card` reads it; the checkpoints keep their own pickles).
LEGACY_VECNORMALIZE_PKL = "vecnormalize.pkl"
#: The project name in pyproject.toml that marks the package's own checkout.
PROJECT_NAME = "shimmy-damper-env"
#: Distributions whose versions meta.json records.
VERSIONED = ("shimmy-damper-env", "numpy", "scipy", "numba", "gymnasium", "stable-baselines3", "torch", "PyYAML")


# ----------------------------------------------------------------------------- provenance
def _checkout_root() -> Path | None:
    """The repository that holds this package's source, if it is the package's own checkout
    (its pyproject.toml names ``shimmy-damper-env``); None for an installed package."""
    root = Path(shimmy_env.__file__).resolve().parent.parent
    try:
        project = tomllib.loads((root / "pyproject.toml").read_text()).get("project", {})
    except (OSError, tomllib.TOMLDecodeError):
        return None
    return root if isinstance(project, dict) and project.get("name") == PROJECT_NAME else None


def _git(root: Path, *args: str) -> str | None:
    try:
        proc = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() if proc.returncode == 0 else None


def git_sha() -> str | None:
    """HEAD of the package's own git checkout (suffix ``-dirty`` with uncommitted changes).

    Returns
    -------
    str or None
        None when the package does not sit in its own checkout (a pip install, or a
        checkout of some other repository that vendors it) or git is unavailable.
    """
    root = _checkout_root()
    if root is None:
        return None
    top = _git(root, "rev-parse", "--show-toplevel")
    if not top or Path(top).resolve() != root:
        return None
    sha = _git(root, "rev-parse", "HEAD")
    if not sha:
        return None
    dirty = _git(root, "status", "--porcelain")
    return sha + ("-dirty" if dirty else "")


def versions() -> dict[str, str]:
    """Python and the installed versions of the packages training depends on."""
    out = {"python": platform.python_version()}
    for pkg in VERSIONED:
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


# ----------------------------------------------------------------------------- checkpoints
def checkpoints(run_dir: Path) -> list[tuple[Path, int]]:
    """Every ``checkpoints/ckpt_<N>_steps.zip`` of a run with its step count N, newest first."""
    found = []
    for p in (Path(run_dir) / "checkpoints").glob("ckpt_*_steps.zip"):
        m = re.fullmatch(r"ckpt_(\d+)_steps\.zip", p.name)
        if m:
            found.append((p, int(m.group(1))))
    return sorted(found, key=lambda c: c[1], reverse=True)


def latest_checkpoint(run_dir: Path) -> tuple[Path, int] | None:
    """The newest ``checkpoints/ckpt_<N>_steps.zip`` of a run and its step count N (or None)."""
    found = checkpoints(run_dir)
    return found[0] if found else None


def checkpoint_vecnormalize(ckpt: tuple[Path, int]) -> Path | None:
    """The VecNormalize pickle SB3's CheckpointCallback saved with a checkpoint (or None)."""
    path = ckpt[0].with_name(f"ckpt_vecnormalize_{ckpt[1]}_steps.pkl")
    return path if path.exists() else None


def checkpoint_replay_buffer(ckpt: tuple[Path, int]) -> Path | None:
    """The replay buffer saved with an off-policy checkpoint (or None)."""
    path = ckpt[0].with_name(f"ckpt_replay_buffer_{ckpt[1]}_steps.pkl")
    return path if path.exists() else None


# ----------------------------------------------------------------------------- model card
def write_model_card(run_dir: Path, cfg: TrainConfig, vecnormalize: Any, *, sha: str | None,
                     env_steps: int | None = None, demo_env_steps: int | None = None) -> Path:
    """Write ``model_card.json`` (and ``vecnormalize.npz`` when normalising) into a run directory.

    The files are written by :mod:`shimmy_env.control.model_card` (:meth:`ModelCard.write`,
    :meth:`NormalizationStats.save`), the module that also reads them; this function only fills
    the card in from the training config.

    Parameters
    ----------
    run_dir : Path
        The folder holding ``model.zip``.
    cfg : TrainConfig
        The resolved training config.
    vecnormalize : VecNormalize, NormalizationStats or None
        The training env's normaliser (or its statistics); None when the config does not
        normalise.
    sha : str or None
        The git SHA to record (:func:`git_sha` at training time).
    env_steps : int, optional
        RL env steps actually run (the model's ``num_timesteps``) [env steps]; the card's
        ``n_timesteps`` is the config's budget.
    demo_env_steps : int, optional
        Demonstration env steps of the imitation warm start (0: none) [env steps].

    Returns
    -------
    Path
        The card's path.
    """
    run_dir = Path(run_dir)
    if (vecnormalize is None) != (normalize_kwargs(cfg) is None):
        raise ValueError(f"{cfg.source}: the config's normalize setting and the VecNormalize given disagree")
    normalization = None
    if vecnormalize is not None:
        stats = (vecnormalize if isinstance(vecnormalize, NormalizationStats)
                 else NormalizationStats.from_vecnormalize(vecnormalize))
        normalization = stats.spec(NORMALIZATION_FILE)
        stats.save(run_dir / normalization.file)
    card = ModelCard(
        algo=cfg.settings.algo, policy=str(cfg.hyperparams.get("policy", "MlpPolicy")), env_id=ENV_ID,
        env_kwargs=dict(cfg.hyperparams.get("env_kwargs") or {}), frame_stack=frame_stack(cfg),
        normalization=normalization, n_timesteps=int(cfg.hyperparams["n_timesteps"]), seed=int(cfg.settings.seed),
        package_version=shimmy_env.__version__, git_sha=sha, config_name=cfg.name,
        env_steps=None if env_steps is None else int(env_steps),
        demo_env_steps=None if demo_env_steps is None else int(demo_env_steps),
        residual=residual_spec(cfg.settings, dict(cfg.hyperparams.get("env_kwargs") or {})))
    return card.write(run_dir / MODEL_CARD_FILE)


def demo_env_steps(meta: dict[str, Any]) -> int:
    """Demonstration env steps recorded in a run's ``meta.json`` content (``pretrain.demo_env_steps``
    plus DAgger's labelled ``dagger.demo_env_steps``; 0 without an imitation warm start)."""
    recs = (meta.get("pretrain"), meta.get("dagger"))
    return sum(int(r.get("demo_env_steps", 0)) for r in recs if isinstance(r, dict))


def export_model_card(run_dir: str | Path, config_name: str | None = None) -> Path:
    """Write the card and ``vecnormalize.npz`` of a run directory trained without them.

    Reads the run's ``config.yaml``, ``meta.json`` (git SHA, seed) and, when the config
    normalises, the run's legacy ``vecnormalize.pkl`` (SB3's pickle, through
    :meth:`NormalizationStats.from_pickle`: unpickling runs code stored in the file, so only
    for run directories you trust); then writes them as :func:`write_model_card` does.

    Parameters
    ----------
    run_dir : str or Path
        A training run directory (``model.zip``, ``config.yaml``, ...).
    config_name : str, optional
        Recorded as ``config_name`` (default: meta.json's, else None).

    Returns
    -------
    Path
        The card's path.
    """
    from .config import load

    run_dir = Path(run_dir)
    cfg = load(run_dir / "config.yaml")
    meta_path = run_dir / "meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    stats = None
    if normalize_kwargs(cfg) is not None:
        stats = NormalizationStats.from_pickle(run_dir / LEGACY_VECNORMALIZE_PKL)
    name = config_name if config_name is not None else meta.get("config_name")
    return write_model_card(run_dir, dataclasses.replace(cfg, name=name), stats, sha=meta.get("git_sha"),
                            env_steps=saved_num_timesteps(run_dir / "model.zip"), demo_env_steps=demo_env_steps(meta))


# ----------------------------------------------------------------------------- learning curve
def learning_curve_title(run_dir: Path) -> str:
    """``"Learning curve: <config name> (<run folder>)"``: the config name from the run's
    ``meta.json`` (when recorded) and the folder's own name, never a name from elsewhere."""
    run_dir = Path(run_dir)
    try:
        name = json.loads((run_dir / "meta.json").read_text()).get("config_name")
    except (OSError, ValueError, AttributeError):
        name = None
    return f"Learning curve: {name} ({run_dir.name})" if name else f"Learning curve: {run_dir.name}"


def learning_curve_band(results: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean return of each evaluation and its ±1 std band clipped to the returns observed at
    that evaluation and to <= 0 (the attainable range).

    Parameters
    ----------
    results : array_like (n_evaluations, n_episodes)
        Episode returns [-] of each evaluation.

    Returns
    -------
    mean, lo, hi : ndarray (n_evaluations,)
    """
    res = np.asarray(results, dtype=float)
    res = res.reshape(res.shape[0], -1)
    mean, std = res.mean(axis=1), res.std(axis=1)
    lo = np.maximum(mean - std, res.min(axis=1))
    hi = np.minimum(np.minimum(mean + std, res.max(axis=1)), 0.0)
    return mean, np.minimum(lo, hi), hi


def plot_learning_curve(run_dir: Path) -> Path | None:
    """``learning_curve.png`` from the EvalCallback's ``eval/evaluations.npz`` (None if absent).

    The mean return of the validation episodes against env-steps, with a ±1 std band clipped
    to the returns observed at that evaluation (returns are <= 0, and a band past the worst or
    best episode shows returns no episode had).  One evaluation (a run shorter than the
    evaluation interval: its end-of-run point) is drawn as a point with its range.
    """
    path = Path(run_dir) / "eval" / "evaluations.npz"
    if not path.exists():
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = np.load(path)
    t, res = np.asarray(data["timesteps"]), np.asarray(data["results"], dtype=float)
    if t.size == 0:
        return None
    res = res.reshape(t.size, -1)
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    mean, lo, hi = learning_curve_band(res)
    ax.plot(t, mean, "o-", label=f"validation set ({res.shape[1]} episodes), deterministic")
    if t.size > 1:
        ax.fill_between(t, lo, hi, alpha=0.2, label="±1 std, within the returns observed")
    else:
        ax.errorbar(t, mean, yerr=[np.maximum(mean - lo, 0.0), np.maximum(hi - mean, 0.0)], fmt="none", capsize=4,
                    label="±1 std, within the returns observed")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return (<= 0)")
    ax.set_title(learning_curve_title(Path(run_dir)))
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    out = Path(run_dir) / "learning_curve.png"
    fig.savefig(out)
    plt.close(fig)
    return out


# ----------------------------------------------------------------------------- meta.json
def update_meta(run_dir: Path, fields: dict[str, Any], session: dict[str, Any]) -> dict[str, Any]:
    """Update ``meta.json`` of a run: set ``fields``, append ``session`` (one training call:
    ``started_from_steps``, ``env_steps``, ``wall_time_s`` [s], ...) and total the wall time.

    Returns
    -------
    dict
        The written content.
    """
    path = Path(run_dir) / "meta.json"
    meta = json.loads(path.read_text()) if path.exists() else {"sessions": []}
    meta.update(fields)
    meta["sessions"].append(session)
    meta["wall_time_s_total"] = sum(s["wall_time_s"] for s in meta["sessions"])
    path.write_text(json.dumps(meta, indent=2))
    return meta
