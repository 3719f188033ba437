"""Convert an rl-zoo3 run of ``NLGShimmy-v0`` into a model card (``python -m shimmy_env.train.zoo``).

``python -m rl_zoo3.train --algo ppo --env NLGShimmy-v0 --gym-packages shimmy_env --conf-file
shimmy_env/configs/ppo.yaml`` writes ``<run>/NLGShimmy-v0.zip`` (and ``best_model.zip``) beside
``<run>/NLGShimmy-v0/`` holding ``config.yml``, ``args.yml`` and the VecNormalize pickle
``vecnormalize.pkl``.  :class:`~shimmy_env.control.SB3Controller` does not unpickle that file
by default; :func:`convert_zoo_run` reads it once, on an explicit ``trust_pickle=True``
(``--trust-pickle``), and writes ``model_card.json`` + ``vecnormalize.npz`` beside the model,
after which ``shimmy-env evaluate --controllers <run>/NLGShimmy-v0.zip`` loads the run without
any pickle.  The card is filled in by :func:`~shimmy_env.train.artifacts.write_model_card` from
the run's hyperparameters, validated as a ``shimmy-env train`` config would be.

``config.yml`` and ``args.yml`` are YAML dumps of ``OrderedDict`` objects
(``!!python/object/apply:collections.OrderedDict``); they are read with a safe loader that
turns that one tag into a plain dict and refuses every other python tag.
"""

from __future__ import annotations

import argparse
import dataclasses
import pickle
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from shimmy_env import ENV_ID
from shimmy_env.control.model_card import NormalizationStats
from shimmy_env.control.sb3 import ZOO_ARGS_FILE, ZOO_CONFIG_FILE, ZOO_STATS_FILE, detect_algo, saved_num_timesteps

from .artifacts import write_model_card
from .config import ALGOS, ConfigError, validate

__all__ = ["convert_zoo_run", "find_zoo_model", "main", "read_zoo_yaml"]

_ORDERED_DICT_TAG = "tag:yaml.org,2002:python/object/apply:collections.OrderedDict"


class _ZooLoader(yaml.SafeLoader):
    """SafeLoader plus rl-zoo3's ``OrderedDict`` tag (a list of ``[key, value]`` pairs)."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.SequenceNode) -> dict[Any, Any]:
    (pairs,) = loader.construct_sequence(node, deep=True)
    return {k: v for k, v in pairs}


_ZooLoader.add_constructor(_ORDERED_DICT_TAG, _ordered_dict)


def read_zoo_yaml(path: str | Path) -> dict[str, Any]:
    """An rl-zoo3 ``config.yml`` / ``args.yml`` as a plain dict (no python object is built)."""
    with open(path) as f:
        try:
            data = yaml.load(f, Loader=_ZooLoader)  # noqa: S506 - SafeLoader subclass with one data-only tag
        except yaml.YAMLError as exc:  # e.g. a python tag other than OrderedDict's: refused, never built
            first = " ".join(str(exc).split())[:300]
            raise ValueError(f"{path}: not an rl-zoo3 hyperparameter file this reader accepts ({first})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not an rl-zoo3 hyperparameter file (a mapping)")
    return data


def find_zoo_model(run_dir: str | Path, model: str = "") -> tuple[Path, Path]:
    """The model zip and the parameter folder of an rl-zoo3 run directory.

    Parameters
    ----------
    run_dir : str or Path
        The run folder (``logs/ppo/NLGShimmy-v0_1``) or its parameter folder
        (``.../NLGShimmy-v0``).
    model : str, optional
        The zip's file name in ``run_dir`` (default ``<env>.zip``, the final model).

    Returns
    -------
    tuple of Path
        ``(model zip, parameter folder)``.
    """
    run = Path(run_dir)
    if (run / ZOO_CONFIG_FILE).is_file():  # given the parameter folder
        run = run.parent
    params = run / ENV_ID
    if not (params / ZOO_CONFIG_FILE).is_file():
        raise FileNotFoundError(f"{run_dir}: not an rl-zoo3 run of {ENV_ID} (no {ENV_ID}/{ZOO_CONFIG_FILE})")
    zip_path = run / (model or f"{ENV_ID}.zip")
    if not zip_path.is_file():
        have = ", ".join(sorted(p.name for p in run.glob("*.zip"))) or "none"
        raise FileNotFoundError(f"{zip_path} does not exist (models in {run}: {have})")
    return zip_path, params


def convert_zoo_run(run_dir: str | Path, *, trust_pickle: bool = False, model: str = "") -> Path:
    """Write ``model_card.json`` (+ ``vecnormalize.npz``) beside an rl-zoo3 run's model.

    Parameters
    ----------
    run_dir : str or Path
        The rl-zoo3 run folder (see :func:`find_zoo_model`).
    trust_pickle : bool
        UNSAFE, default False.  Required when the run normalises: its statistics are SB3's
        ``vecnormalize.pkl``, and unpickling runs code stored in the file.  Only for runs you
        made or otherwise trust.
    model : str, optional
        The zip's file name (default ``<env>.zip``).

    Returns
    -------
    Path
        The card's path.

    Raises
    ------
    ValueError
        The run normalises and ``trust_pickle`` is False; or its hyperparameters are not a
        valid ``shimmy-env train`` config (:class:`~shimmy_env.train.ConfigError`).
    """
    zip_path, params = find_zoo_model(run_dir, model)
    hyper = read_zoo_yaml(params / ZOO_CONFIG_FILE)
    args = read_zoo_yaml(params / ZOO_ARGS_FILE) if (params / ZOO_ARGS_FILE).is_file() else {}
    algo = str(args.get("algo") or detect_algo(zip_path)).lower()
    if algo not in ALGOS:
        raise ValueError(f"{zip_path}: algorithm {algo!r}; the model card covers {', '.join(ALGOS)}")
    seed = args.get("seed")
    settings: dict[str, Any] = {"algo": algo}
    if isinstance(seed, int) and seed >= 0:
        settings["seed"] = seed
    cfg = validate({ENV_ID: hyper, "shimmy_env": settings}, str(params / ZOO_CONFIG_FILE))
    stats = None
    pkl = params / ZOO_STATS_FILE
    if hyper.get("normalize") not in (None, False, "False", "false"):
        if not pkl.is_file():
            raise FileNotFoundError(f"{params / ZOO_CONFIG_FILE} normalises, but {pkl} does not exist")
        if not trust_pickle:
            raise ValueError(f"{pkl} is a pickle (unpickling runs code stored in the file): pass --trust-pickle "
                             "(trust_pickle=True) to convert it, only for a run you made or otherwise trust")
        try:
            stats = NormalizationStats.from_pickle(pkl)
        except (pickle.UnpicklingError, EOFError, AttributeError, TypeError, ImportError, IndexError,
                KeyError) as exc:  # a torn file, or a pickle of something other than a VecNormalize
            raise ValueError(f"{pkl}: not a VecNormalize pickle ({type(exc).__name__}: "
                             f"{' '.join(str(exc).split())[:200]})") from None
    name = f"rl-zoo3:{zip_path.parent.name}"
    return write_model_card(zip_path.parent, dataclasses.replace(cfg, name=name), stats, sha=None,
                            env_steps=saved_num_timesteps(zip_path), demo_env_steps=0)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m shimmy_env.train.zoo RUN_DIR [--model NAME.zip] --trust-pickle``; exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m shimmy_env.train.zoo",
        description="Write model_card.json + vecnormalize.npz beside an rl-zoo3 run's model, so that "
                    "shimmy-env evaluate loads it without unpickling anything.")
    parser.add_argument("run_dir", help="the rl-zoo3 run folder (e.g. logs/ppo/NLGShimmy-v0_1)")
    parser.add_argument("--model", default="", help=f"the model zip in RUN_DIR (default {ENV_ID}.zip)")
    parser.add_argument("--trust-pickle", action="store_true",
                        help="UNSAFE: read the run's vecnormalize.pkl (only for runs you made or trust)")
    args = parser.parse_args(argv)
    try:
        card = convert_zoo_run(args.run_dir, trust_pickle=args.trust_pickle, model=args.model)
    except (ConfigError, ValueError, OSError) as exc:
        print(f"{parser.prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)  # one line
        return 2
    print(card)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
