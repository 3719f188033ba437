"""Training of stable-baselines3 agents on ``NLGShimmy-v0`` (needs the ``[train]`` extra).

* :func:`train` - config -> envs -> SB3 model -> callbacks -> run directory (model.zip,
  model_card.json, vecnormalize.npz, config.yaml, meta.json, learning_curve.png); returns a
  :class:`TrainResult`.
* :func:`main` - the command line (``python -m shimmy_env.train --config ppo``);
  :func:`add_arguments` / :func:`run` give the same options to ``shimmy-env train``.
* :mod:`shimmy_env.train.config` - the strict YAML config (rl-zoo3 layout + ``shimmy_env``
  section); packaged configs by name: ``ppo``, ``sac``, ``td3``.
* :mod:`shimmy_env.train.artifacts` - the run directory's files (git SHA, versions,
  checkpoints, meta.json, learning curve) and :func:`write_model_card`, which fills the model
  card in from the config.  The card format itself (:class:`ModelCard`,
  :data:`MODEL_CARD_FORMAT`, ``vecnormalize.npz``) is :mod:`shimmy_env.control.model_card`'s,
  re-exported here.

Importing this package does not import stable-baselines3 or torch; :func:`train` does.
"""

from __future__ import annotations

from shimmy_env.control.model_card import (
    MODEL_CARD_FILE,
    MODEL_CARD_FORMAT,
    NORMALIZATION_FILE,
    ModelCard,
    NormalizationStats,
)

from .artifacts import export_model_card, git_sha, latest_checkpoint, write_model_card
from .cli import add_arguments, main, run
from .config import ConfigError, EvalSettings, TrainConfig, TrainSettings, load, validate
from .core import TrainResult, train
from .envs import build_eval_env, build_train_env, validation_points

__all__ = [
    "MODEL_CARD_FILE", "MODEL_CARD_FORMAT", "NORMALIZATION_FILE", "ConfigError", "EvalSettings", "ModelCard",
    "NormalizationStats", "TrainConfig", "TrainResult", "TrainSettings", "add_arguments", "build_eval_env",
    "build_train_env", "export_model_card", "git_sha", "latest_checkpoint", "load", "main", "run", "train",
    "validate", "validation_points", "write_model_card",
]
