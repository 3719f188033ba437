"""Model card and observation-normalisation statistics of a saved policy (no pickle).

A trained policy is a folder with

* ``model.zip`` - the Stable-Baselines3 model;
* ``model_card.json`` - what the loader needs to know about it (:class:`ModelCard`)::

      {"format": "shimmy_env.model_card/1", "algo": "ppo", "policy": "MlpPolicy",
       "env_id": "NLGShimmy-v0", "env_kwargs": {...}, "frame_stack": 1,
       "normalization": null | {"file": "vecnormalize.npz", "norm_obs": true, "norm_reward": false,
                                "clip_obs": 10.0, "epsilon": 1e-08},
       "n_timesteps": 6000000, "seed": 0, "package_version": "0.1.0", "git_sha": "..." | null,
       "config_name": "ppo", "env_steps": 6004736, "demo_env_steps": 0}

  (``env_steps`` / ``demo_env_steps``: written since 0.2.0's step record; older cards lack them.)
  A residual policy's card (:mod:`shimmy_env.control.residual`) adds
  ``"residual": {"controller": "<law spec>", "scale": 0.3}`` and has the format
  ``shimmy_env.model_card/2`` (:data:`RESIDUAL_CARD_FORMAT`), so that a reader that does not
  know the key refuses the card instead of running the correction without its law.

* ``vecnormalize.npz`` (when normalising) - the frozen VecNormalize statistics
  (:class:`NormalizationStats`): ``obs_mean``, ``obs_var``, ``obs_count``, ``ret_mean``,
  ``ret_var``, ``ret_count``, ``clip_obs``, ``epsilon``.

Both are plain JSON / numpy data: reading them executes no code.  A card names no module:
its ``env_id`` must be one of the package's registered ids (:data:`ENV_IDS`), since
``gymnasium.make("mod:Env-v0")`` would import ``mod`` (:func:`check_env_id`); its
``env_kwargs`` are validated by the env's constructor (``EnvConfig.from_kwargs``).  This module is their only
writer and reader: the training (:func:`shimmy_env.train.write_model_card`) writes them with
:meth:`ModelCard.write` and :meth:`NormalizationStats.from_vecnormalize` +
:meth:`NormalizationStats.save`; :class:`shimmy_env.control.SB3Controller` reads them with
:meth:`ModelCard.read` and :meth:`NormalizationStats.load`.  :meth:`ModelCard.write` validates
the card as the reader does, so a card that cannot be read back is never written.  Only
:meth:`NormalizationStats.from_pickle` reads a legacy ``vecnormalize.pkl``, and it is unsafe
(see there).

Standard library, numpy and the package's env ids only (no stable-baselines3 import: a
VecNormalize is only read through its attributes).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import ENV_ID, REALISTIC_ENV_ID
from ..limits import MAX_FRAME_STACK

__all__ = [
    "ENV_IDS",
    "MODEL_CARD_FORMAT",
    "MODEL_CARD_FILE",
    "NORMALIZATION_FILE",
    "RESIDUAL_CARD_FORMAT",
    "ModelCardError",
    "NormalizationSpec",
    "ResidualSpec",
    "ModelCard",
    "NormalizationStats",
    "check_env_id",
]

#: Format tag of the model card (bumped on an incompatible change).
MODEL_CARD_FORMAT = "shimmy_env.model_card/1"
#: Format tag of a residual policy's card: format 1 plus the ``residual`` key.
RESIDUAL_CARD_FORMAT = "shimmy_env.model_card/2"
#: File name of the model card beside ``model.zip``.
MODEL_CARD_FILE = "model_card.json"
#: Default file name of the normalisation statistics beside ``model.zip``.
NORMALIZATION_FILE = "vecnormalize.npz"
#: Arrays of the statistics file (RunningMeanStd of the observations and of the returns).
_STAT_ARRAYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count")


#: The env ids a model card may name: the package's registered envs (``shimmy_env.ENV_ID``,
#: ``shimmy_env.REALISTIC_ENV_ID``), never with a ``module:`` prefix.
ENV_IDS: tuple[str, ...] = (ENV_ID, REALISTIC_ENV_ID)


class ModelCardError(ValueError):
    """A model card or a statistics file is malformed (the message names the file and key)."""


def check_env_id(env_id: object, source: str = "model card") -> str:
    """``env_id`` if it is one of :data:`ENV_IDS`, exactly.

    A Gymnasium id ``"module:Env-v0"`` makes ``gymnasium.make`` import ``module``: a model
    card (a data file) must not name code to import, so nothing but the package's own
    registered ids passes, and nothing is imported to check it.

    Raises
    ------
    ModelCardError
        Any other value; the message names ``source``.
    """
    if not isinstance(env_id, str) or env_id not in ENV_IDS:
        raise ModelCardError(f"{source}: env_id = {env_id!r} must be one of {', '.join(map(repr, ENV_IDS))} "
                             "(a registered shimmy_env id; a model card names no module to import)")
    return env_id


def _type_error(source: str, key: str, value: Any, expected: str) -> ModelCardError:
    return ModelCardError(f"{source}: {key} = {value!r} must be {expected}")


def _get_str(d: Mapping[str, Any], key: str, source: str, *, optional: bool = False) -> str | None:
    v = d.get(key)
    if v is None and optional:
        return None
    if not isinstance(v, str) or not v:
        raise _type_error(source, key, v, "a non-empty string" + (" or null" if optional else ""))
    return v


def _get_int(d: Mapping[str, Any], key: str, source: str, *, low: int, optional: bool = False) -> int | None:
    v = d.get(key)
    if v is None and optional:
        return None
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise _type_error(source, key, v, f"an integer >= {low}" + (" or null" if optional else ""))
    return v


def _get_float(d: Mapping[str, Any], key: str, source: str, *, positive: bool) -> float:
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (positive and v <= 0):
        raise _type_error(source, key, v, "a finite number" + (" > 0" if positive else ""))
    return float(v)


def _plain(value: Any) -> Any:
    """YAML / numpy values as plain JSON (tuples -> lists, numpy arrays and scalars -> Python values)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def _get_bool(d: Mapping[str, Any], key: str, source: str) -> bool:
    v = d.get(key)
    if not isinstance(v, bool):
        raise _type_error(source, key, v, "true or false")
    return v


@dataclass(frozen=True)
class NormalizationSpec:
    """The card's ``normalization`` entry: where the statistics are and how they are applied.

    Parameters
    ----------
    file : str
        Statistics file, relative to the model's folder (default ``vecnormalize.npz``).
    norm_obs, norm_reward : bool
        VecNormalize's switches (only ``norm_obs`` matters for prediction).
    clip_obs : float
        Normalised observations are clipped to ``[-clip_obs, clip_obs]`` [-].
    epsilon : float
        Added to the variance before the square root [-].
    """

    file: str = NORMALIZATION_FILE
    norm_obs: bool = True
    norm_reward: bool = False
    clip_obs: float = 10.0
    epsilon: float = 1e-8

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the card's ``normalization`` object)."""
        return {"file": self.file, "norm_obs": self.norm_obs, "norm_reward": self.norm_reward,
                "clip_obs": self.clip_obs, "epsilon": self.epsilon}

    @classmethod
    def from_dict(cls, d: Any, source: str = "model card") -> NormalizationSpec:
        """Validate a card's ``normalization`` object (errors name ``source`` and the key)."""
        if not isinstance(d, Mapping):
            raise _type_error(source, "normalization", d, "null or an object")
        src = f"{source}: normalization"
        file = _get_str(d, "file", src)
        assert file is not None
        if Path(file).name != file:
            raise _type_error(src, "file", file, "a file name in the model's folder (no directory)")
        return cls(file=file, norm_obs=_get_bool(d, "norm_obs", src), norm_reward=_get_bool(d, "norm_reward", src),
                   clip_obs=_get_float(d, "clip_obs", src, positive=True),
                   epsilon=_get_float(d, "epsilon", src, positive=True))


@dataclass(frozen=True)
class ResidualSpec:
    """The card's ``residual`` entry: the policy is a correction on a law
    (:mod:`shimmy_env.control.residual`).

    Parameters
    ----------
    controller : str
        Canonical spec of the base law (``"ramp:deadband=0.0175,saturation=0.0325,low=20,..."``;
        a law of the controller registry, checked when the law is built).
    scale : float
        Bound of the correction [-], in (0, 2]: env action = clip(law + scale * clip(policy, -1, 1), -1, 1).
    """

    controller: str
    scale: float

    def __post_init__(self) -> None:
        if not isinstance(self.controller, str) or not self.controller.strip():
            raise _type_error("ResidualSpec", "controller", self.controller, "a non-empty controller spec string")
        s = self.scale
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) or not 0.0 < s <= 2.0:
            raise _type_error("ResidualSpec", "scale", s, "a number in (0, 2]")
        object.__setattr__(self, "scale", float(s))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the card's ``residual`` object)."""
        return {"controller": self.controller, "scale": self.scale}

    @classmethod
    def from_dict(cls, d: Any, source: str = "model card") -> ResidualSpec:
        """Validate a card's ``residual`` object (errors name ``source`` and the key)."""
        if not isinstance(d, Mapping):
            raise _type_error(source, "residual", d, "null or an object")
        unknown = sorted(set(d) - {"controller", "scale"})
        if unknown:
            raise ModelCardError(f"{source}: unknown key residual.{unknown[0]} (allowed: controller, scale)")
        try:
            return cls(controller=d.get("controller"), scale=d.get("scale"))  # type: ignore[arg-type]
        except ModelCardError as e:
            raise ModelCardError(str(e).replace("ResidualSpec", f"{source}: residual")) from None


@dataclass(frozen=True)
class ModelCard:
    """What a saved policy's loader needs: algorithm, policy, env, frame stacking, normalisation.

    Parameters
    ----------
    algo : str
        SB3 algorithm, lower case (``ppo``, ``sac``, ``td3``, ``a2c``, ``ddpg``; ``ppo_lstm``:
        sb3-contrib's RecurrentPPO).
    policy : str
        SB3 policy alias (``MlpPolicy``).
    env_id : str
        Gymnasium id of the training env: one of :data:`ENV_IDS` (``NLGShimmy-v0``,
        ``NLGShimmyRealistic-v0``), no ``module:`` prefix.
    env_kwargs : dict
        Keyword arguments of the training env (``gymnasium.make(env_id, **env_kwargs)``).
    frame_stack : int
        Number of stacked observations, in [1, :data:`~shimmy_env.limits.MAX_FRAME_STACK`]
        (1: none; SB3's VecFrameStack over VecNormalize).
    normalization : NormalizationSpec or None
        Observation normalisation (None: the model sees raw observations).
    n_timesteps : int or None
        Training budget asked for (the config's ``n_timesteps``) [env steps].
    seed : int or None
        Training seed.
    package_version, git_sha, config_name : str or None
        Provenance: shimmy_env version, git commit, training config name.
    env_steps : int or None
        RL env steps actually run (the model's ``num_timesteps``, over every session; PPO
        rounds the budget up to whole rollouts of ``n_envs * n_steps``) [env steps]; None:
        not recorded (older cards).
    demo_env_steps : int or None
        Env steps of the demonstrations the imitation warm start cloned, run before and
        besides the RL steps (0: no warm start) [env steps]; None: not recorded.
    residual : ResidualSpec or None
        The policy is a correction on this law (None: the policy acts alone).
    extra : dict
        Keys of the card this version does not know (kept on a round trip).
    format : str
        :data:`MODEL_CARD_FORMAT`; :data:`RESIDUAL_CARD_FORMAT` with a ``residual`` (set so).
    """

    algo: str
    policy: str
    env_id: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    frame_stack: int = 1
    normalization: NormalizationSpec | None = None
    n_timesteps: int | None = None
    seed: int | None = None
    package_version: str | None = None
    git_sha: str | None = None
    config_name: str | None = None
    env_steps: int | None = None
    demo_env_steps: int | None = None
    residual: ResidualSpec | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)
    format: str = MODEL_CARD_FORMAT

    def __post_init__(self) -> None:
        check_env_id(self.env_id, "ModelCard")
        if self.residual is not None:
            if not isinstance(self.residual, ResidualSpec):
                raise _type_error("ModelCard", "residual", self.residual, "a ResidualSpec or None")
            object.__setattr__(self, "format", RESIDUAL_CARD_FORMAT)
        for name in ("env_steps", "demo_env_steps"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
                raise _type_error("ModelCard", name, v, "an integer >= 0 or None")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form, keys in the documented order (then ``extra``); tuples and numpy
        values of ``env_kwargs`` / ``extra`` become lists and Python numbers."""
        return {
            "format": self.format, "algo": self.algo, "policy": self.policy, "env_id": self.env_id,
            "env_kwargs": _plain(dict(self.env_kwargs)), "frame_stack": self.frame_stack,
            "normalization": None if self.normalization is None else self.normalization.to_dict(),
            "n_timesteps": self.n_timesteps, "seed": self.seed, "package_version": self.package_version,
            "git_sha": self.git_sha, "config_name": self.config_name,
            **{k: v for k, v in (("env_steps", self.env_steps), ("demo_env_steps", self.demo_env_steps))
               if v is not None},  # absent from older cards: a round trip keeps them as they were
            **({} if self.residual is None else {"residual": self.residual.to_dict()}),
            **_plain(dict(self.extra)),
        }

    @classmethod
    def from_dict(cls, d: Any, source: str = "model card") -> ModelCard:
        """Validate a decoded card (errors name ``source`` and the offending key).

        Raises
        ------
        ModelCardError
            Wrong format tag, missing or mistyped key.
        """
        if not isinstance(d, Mapping):
            raise ModelCardError(f"{source}: a model card is a JSON object, got {type(d).__name__}")
        fmt = d.get("format")
        if fmt not in (MODEL_CARD_FORMAT, RESIDUAL_CARD_FORMAT):
            raise ModelCardError(f"{source}: format = {fmt!r}; this version reads {MODEL_CARD_FORMAT!r} and "
                                 f"{RESIDUAL_CARD_FORMAT!r}")
        residual = d.get("residual")
        if (residual is not None) != (fmt == RESIDUAL_CARD_FORMAT):
            raise ModelCardError(f"{source}: format {fmt!r} with{'' if residual is not None else 'out'} a residual "
                                 f"entry; a residual policy's card is {RESIDUAL_CARD_FORMAT!r}, any other "
                                 f"{MODEL_CARD_FORMAT!r}")
        env_kwargs = d.get("env_kwargs", {})
        if env_kwargs is None:
            env_kwargs = {}
        if not isinstance(env_kwargs, Mapping):
            raise _type_error(source, "env_kwargs", env_kwargs, "an object")
        norm = d.get("normalization")
        known = {"format", "algo", "policy", "env_id", "env_kwargs", "frame_stack", "normalization", "n_timesteps",
                 "seed", "package_version", "git_sha", "config_name", "env_steps", "demo_env_steps", "residual"}
        frame_stack = _get_int(d, "frame_stack", source, low=1) if "frame_stack" in d else 1
        if frame_stack is not None and frame_stack > MAX_FRAME_STACK:
            raise _type_error(source, "frame_stack", frame_stack, f"an integer in [1, {MAX_FRAME_STACK}]")
        algo = _get_str(d, "algo", source)
        assert algo is not None and frame_stack is not None
        return cls(
            algo=algo.lower(),
            policy=str(_get_str(d, "policy", source)),
            env_id=check_env_id(d.get("env_id"), source),
            env_kwargs=dict(env_kwargs),
            frame_stack=frame_stack,
            normalization=None if norm is None else NormalizationSpec.from_dict(norm, source),
            n_timesteps=_get_int(d, "n_timesteps", source, low=0, optional=True),
            seed=_get_int(d, "seed", source, low=0, optional=True),
            package_version=_get_str(d, "package_version", source, optional=True),
            git_sha=_get_str(d, "git_sha", source, optional=True),
            config_name=_get_str(d, "config_name", source, optional=True),
            env_steps=_get_int(d, "env_steps", source, low=0, optional=True),
            demo_env_steps=_get_int(d, "demo_env_steps", source, low=0, optional=True),
            residual=None if residual is None else ResidualSpec.from_dict(residual, source),
            extra={k: v for k, v in d.items() if k not in known},
        )

    @classmethod
    def read(cls, path: str | Path) -> ModelCard:
        """Read and validate ``model_card.json`` (JSON only)."""
        p = Path(path)
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise ModelCardError(f"{p}: not valid JSON ({e})") from None
        return cls.from_dict(data, str(p))

    def write(self, path: str | Path) -> Path:
        """Write the card as indented JSON; returns the path.

        Raises
        ------
        ModelCardError
            The card would not pass :meth:`read` (checked before anything is written).
        """
        p = Path(path)
        d = self.to_dict()
        self.from_dict(d, str(p))  # the reader's checks: never write a card that cannot be read back
        p.write_text(json.dumps(d, indent=2) + "\n", encoding="utf-8")
        return p


def _moments(rms: Any, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    if isinstance(rms, Mapping):
        raise TypeError(f"{name} is a dict (VecNormalize over a Dict observation space): only Box observations "
                        "are supported")
    try:
        return np.asarray(rms.mean, dtype=np.float64), np.asarray(rms.var, dtype=np.float64), float(rms.count)
    except AttributeError:
        raise TypeError(f"{name} has no mean / var / count (expected a RunningMeanStd)") from None


@dataclass(frozen=True, eq=False)
class NormalizationStats:
    """Frozen VecNormalize statistics, applied exactly as ``VecNormalize.normalize_obs`` does.

    Parameters
    ----------
    obs_mean, obs_var : array_like
        Running mean and variance of the (raw) observations, float64.
    obs_count : float
        Number of samples behind them [-].
    ret_mean, ret_var, ret_count : array_like, float
        Same for the discounted return (only used for reward normalisation; kept for completeness).
    clip_obs : float
        Clip of the normalised observation [-].
    epsilon : float
        Added to the variance [-].
    norm_obs : bool
        Normalise observations at all.
    norm_reward : bool
        The rewards were normalised in training (recorded in the card; prediction ignores it).
    """

    obs_mean: NDArray[np.float64]
    obs_var: NDArray[np.float64]
    obs_count: float
    ret_mean: NDArray[np.float64]
    ret_var: NDArray[np.float64]
    ret_count: float
    clip_obs: float = 10.0
    epsilon: float = 1e-8
    norm_obs: bool = True
    norm_reward: bool = False

    def normalize_obs(self, obs: ArrayLike) -> NDArray[np.float32]:
        """``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)`` as float32
        (the identity when ``norm_obs`` is false)."""
        o = np.asarray(obs)
        if not self.norm_obs:
            return np.asarray(o, dtype=np.float32)
        out = np.clip((o - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs, self.clip_obs)
        return np.asarray(out).astype(np.float32)

    def spec(self, file: str = NORMALIZATION_FILE, norm_reward: bool | None = None) -> NormalizationSpec:
        """The card entry describing these statistics saved as ``file`` (``norm_reward``:
        default :attr:`norm_reward`)."""
        return NormalizationSpec(file=file, norm_obs=self.norm_obs,
                                 norm_reward=self.norm_reward if norm_reward is None else norm_reward,
                                 clip_obs=self.clip_obs, epsilon=self.epsilon)

    def save(self, path: str | Path) -> Path:
        """Write the statistics as an ``.npz`` (no pickled objects); returns the path."""
        p = Path(path)
        with open(p, "wb") as f:
            np.savez(f, obs_mean=self.obs_mean, obs_var=self.obs_var, obs_count=np.float64(self.obs_count),
                     ret_mean=self.ret_mean, ret_var=self.ret_var, ret_count=np.float64(self.ret_count),
                     clip_obs=np.float64(self.clip_obs), epsilon=np.float64(self.epsilon))
        return p

    @classmethod
    def load(cls, path: str | Path, spec: NormalizationSpec | None = None) -> NormalizationStats:
        """Read an ``.npz`` written by :meth:`save` (``allow_pickle=False``).

        ``spec`` (the card's entry) supplies ``norm_obs`` / ``norm_reward`` and is checked against the file's
        ``clip_obs`` / ``epsilon``.

        Raises
        ------
        ModelCardError
            A missing array, a shape mismatch, or settings that differ from the card's.
        """
        p = Path(path)
        with np.load(p, allow_pickle=False) as z:
            missing = [k for k in _STAT_ARRAYS if k not in z.files]
            if missing:
                raise ModelCardError(f"{p}: missing arrays {missing} (expected {', '.join(_STAT_ARRAYS)})")
            arr = {k: np.asarray(z[k], dtype=np.float64) for k in z.files}
        if arr["obs_mean"].shape != arr["obs_var"].shape:
            raise ModelCardError(f"{p}: obs_mean {arr['obs_mean'].shape} and obs_var {arr['obs_var'].shape} differ")
        clip_obs = float(arr["clip_obs"]) if "clip_obs" in arr else None
        epsilon = float(arr["epsilon"]) if "epsilon" in arr else None
        if spec is not None:
            for key, file_val, card_val in (("clip_obs", clip_obs, spec.clip_obs), ("epsilon", epsilon, spec.epsilon)):
                if file_val is not None and file_val != card_val:
                    raise ModelCardError(f"{p}: {key} = {file_val!r} differs from the model card's {card_val!r}")
            clip_obs, epsilon = spec.clip_obs, spec.epsilon
        return cls(obs_mean=arr["obs_mean"], obs_var=arr["obs_var"], obs_count=float(arr["obs_count"]),
                   ret_mean=arr["ret_mean"], ret_var=arr["ret_var"], ret_count=float(arr["ret_count"]),
                   clip_obs=10.0 if clip_obs is None else clip_obs, epsilon=1e-8 if epsilon is None else epsilon,
                   norm_obs=True if spec is None else spec.norm_obs,
                   norm_reward=False if spec is None else spec.norm_reward)

    @classmethod
    def from_vecnormalize(cls, vecnormalize: Any) -> NormalizationStats:
        """The statistics of an SB3 ``VecNormalize`` (Box observations), e.g. at the end of training."""
        om, ov, oc = _moments(vecnormalize.obs_rms, "obs_rms")
        rm, rv, rc = _moments(vecnormalize.ret_rms, "ret_rms")
        return cls(obs_mean=om, obs_var=ov, obs_count=oc, ret_mean=rm, ret_var=rv, ret_count=rc,
                   clip_obs=float(vecnormalize.clip_obs), epsilon=float(vecnormalize.epsilon),
                   norm_obs=bool(vecnormalize.norm_obs),
                   norm_reward=bool(getattr(vecnormalize, "norm_reward", False)))

    @classmethod
    def from_pickle(cls, path: str | Path) -> NormalizationStats:
        """UNSAFE: unpickle a legacy ``vecnormalize.pkl`` (``VecNormalize.save``).

        Unpickling runs arbitrary code stored in the file: call this only on a file you made
        or otherwise trust.  Convert it once (``from_pickle(p).save("vecnormalize.npz")``) and
        use the ``.npz`` from then on.
        """
        import pickle

        with open(path, "rb") as f:
            vn = pickle.load(f)  # noqa: S301 - documented as unsafe; only on explicit request
        return cls.from_vecnormalize(vn)
