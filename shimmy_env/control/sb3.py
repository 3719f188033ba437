"""Saved Stable-Baselines3 policies as controllers, loaded without unpickling anything.

:class:`SB3Controller` loads ``model.zip`` with the :class:`~shimmy_env.control.model_card.ModelCard`
beside it (``model_card.json``) and the normalisation statistics it names
(``vecnormalize.npz``).  What a plain ``PPO.load`` would unpickle is rebuilt instead:

* every entry of the zip's ``data`` that SB3 stores cloudpickled (a ``":serialized:"`` key:
  observation / action spaces, policy class, schedules, last observations, episode buffers,
  buffer classes, ...) is replaced through ``custom_objects``, so ``cloudpickle.loads`` is
  never called: the spaces come from the training env (``gymnasium.make(env_id,
  **env_kwargs)`` of the card, frame-stacked as SB3's ``VecFrameStack`` does) and are
  checked against the zip's readable description of them; the policy class is the
  algorithm's class of the card's policy alias (checked against the zip's module and class
  name); constant schedules are read from their text form; training state is dropped;
* the network weights are ``torch.load``-ed by SB3 with ``weights_only=True``;
* the statistics are an ``.npz`` read with ``allow_pickle=False``.

A legacy ``vecnormalize.pkl`` is read only with ``trust_pickle=True`` (unsafe: unpickling runs
code stored in the file).  Packaged policies are addressed by name
(:func:`shimmy_env.resources.policy_path`, e.g. ``"ppo_default"``).

Requires the ``[train]`` extra (stable-baselines3, torch).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import ENV_ID
from ..resources import policy_path
from .activations import activation_class
from .model_card import (
    MODEL_CARD_FILE,
    NORMALIZATION_FILE,
    ModelCard,
    ModelCardError,
    NormalizationStats,
    check_env_id,
)

if TYPE_CHECKING:
    from .base import Controller
    from .residual import ResidualAction

__all__ = ["SB3_ALGOS", "ZOO_ARGS_FILE", "ZOO_CONFIG_FILE", "ZOO_STATS_FILE", "SB3Controller", "algo_class",
           "detect_algo", "model_card_of", "saved_num_timesteps", "zoo_params_dir"]

#: Algorithms SB3Controller loads (class names of stable_baselines3; PPO_LSTM is sb3-contrib's
#: RecurrentPPO, by rl-zoo3's name).
SB3_ALGOS = ("PPO", "SAC", "TD3", "A2C", "DDPG", "PPO_LSTM")
#: Entries of the zip's data that are replaced by the rebuilt spaces.
_SPACES = ("observation_space", "action_space")
#: Schedule-like entries: replaced by their constant value when the text form shows one.
_SCHEDULES = ("learning_rate", "lr_schedule", "clip_range", "clip_range_vf")
_CONSTANT = re.compile(r"^\s*ConstantSchedule\(val=([-+0-9.eEinfa]+)\)\s*$")
_METHOD_OWNER = re.compile(r"<function ([A-Za-z_][A-Za-z0-9_]*)\.")


def _zip_data(path: Path) -> dict[str, Any]:
    """The JSON ``data`` entry of an SB3 zip, decoded as plain JSON (nothing deserialised)."""
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data").decode("utf-8"))
    except (zipfile.BadZipFile, KeyError, ValueError) as e:
        raise ValueError(f"{path} is not a Stable-Baselines3 model zip ({e})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a Stable-Baselines3 model zip (its data is not a JSON object)")
    return data


def _serialized_keys(data: Mapping[str, Any]) -> list[str]:
    """Entries SB3 would cloudpickle.loads (objects with a ``":serialized:"`` key)."""
    return [k for k, v in data.items() if isinstance(v, Mapping) and ":serialized:" in v]


def saved_num_timesteps(path: str | Path) -> int | None:
    """The env steps a saved SB3 zip was trained for (its ``num_timesteps``, read from the
    zip's JSON data: nothing deserialised), or None when the zip does not record it."""
    v = _zip_data(Path(path)).get("num_timesteps")
    return v if isinstance(v, int) and not isinstance(v, bool) and v >= 0 else None


def detect_algo(path: str | Path, data: Mapping[str, Any] | None = None) -> str:
    """Algorithm of a saved SB3 zip, from its policy class and saved hyperparameters.

    SAC and TD3 have their own policy modules (DDPG saves a TD3 policy and loads as TD3);
    PPO and A2C share ``ActorCriticPolicy`` and are told apart by PPO's ``clip_range``.
    """
    p = Path(path)
    d = _zip_data(p) if data is None else data
    module = str(d.get("policy_class", {}).get("__module__", "")).lower()
    if module.startswith("sb3_contrib.common.recurrent."):
        return "PPO_LSTM"
    for name in ("SAC", "TD3", "DDPG", "PPO", "A2C"):
        if f"stable_baselines3.{name.lower()}." in module:
            return "TD3" if name == "DDPG" else name
    if "clip_range" in d:
        return "PPO"
    if "n_steps" in d:
        return "A2C"
    raise ValueError(f"cannot tell the algorithm of {p} from its policy class; pass algo= explicitly "
                     f"(one of {SB3_ALGOS})")


def _parse_array_text(text: Any) -> NDArray[np.float64] | None:
    """Values of a numpy array's ``str`` form (as SB3 stores space bounds), or None if summarised."""
    if not isinstance(text, str) or "..." in text:
        return None
    try:
        return np.array([float(t) for t in text.replace("[", " ").replace("]", " ").split()], dtype=np.float64)
    except ValueError:
        return None


def _check_space(path: Path, key: str, stored: Mapping[str, Any], space: Any, origin: str) -> None:
    """The rebuilt ``space`` matches the zip's readable description of it (type, shape, dtype, bounds)."""
    problems = []
    stype = str(stored.get(":type:", ""))
    if type(space).__name__ not in stype:
        problems.append(f"type {stype} vs {type(space).__name__}")
    shape = stored.get("_shape")
    if shape is not None and tuple(shape) != tuple(space.shape or ()):
        problems.append(f"shape {tuple(shape)} vs {tuple(space.shape or ())}")
    dtype = stored.get("dtype")
    if dtype is not None and str(dtype) != str(space.dtype):
        problems.append(f"dtype {dtype} vs {space.dtype}")
    for bound in ("low", "high"):
        vals = _parse_array_text(stored.get(bound))
        ref = getattr(space, bound, None)
        if vals is None or ref is None:
            continue
        ref = np.asarray(ref, dtype=np.float64).reshape(-1)
        if vals.size != ref.size or not np.allclose(vals, ref, rtol=1e-6, atol=0.0, equal_nan=True):
            problems.append(f"{bound} {stored.get(bound)} vs {np.asarray(getattr(space, bound))}")
    if problems:
        raise ValueError(f"{path}: the model's {key} differs from that of {origin} ({'; '.join(problems)}); "
                         f"give the training env in {MODEL_CARD_FILE} (env_id, env_kwargs, frame_stack)")


def _constant(entry: Mapping[str, Any]) -> float | None:
    """The value of a constant schedule from its text form (``value_schedule``), if it is one."""
    m = _CONSTANT.match(str(entry.get("value_schedule", "")))
    if m is None:
        return None
    try:
        v = float(m.group(1))
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _policy_kwargs(entry: Mapping[str, Any], path: Path) -> dict[str, Any]:
    """``policy_kwargs`` rebuilt from the zip's text form (SB3 pickles the dict when it holds a
    class): the activation through the whitelist of :mod:`~shimmy_env.control.activations`;
    any other class-valued entry cannot be restored without unpickling and is refused."""
    out: dict[str, Any] = {}
    for k, v in entry.items():
        if k.startswith(":"):
            continue
        if k == "activation_fn":
            out[k] = activation_class(v)
        elif isinstance(v, str) and v.startswith(("<class ", "<function ")):
            raise ValueError(f"{path}: policy_kwargs.{k} = {v} cannot be restored without unpickling the model; "
                             "only activation_fn (a torch.nn activation) is rebuilt by name")
        else:
            out[k] = v
    return out


def algo_class(name: str) -> Any:
    """The algorithm class of a name of :data:`SB3_ALGOS`, any case (None if unknown); the
    one name-to-class map of the package (training uses it too).

    Raises
    ------
    ImportError
        ``PPO_LSTM`` without sb3-contrib installed.
    """
    name = name.upper()
    if name == "PPO_LSTM":
        try:
            from sb3_contrib import RecurrentPPO
        except ImportError:
            raise ImportError("RecurrentPPO (ppo_lstm) needs sb3-contrib "
                              "(pip install 'shimmy-damper-env[zoo]')") from None
        return RecurrentPPO
    import stable_baselines3 as sb3

    return getattr(sb3, name, None) if name in SB3_ALGOS else None


def _not_restored(key: str) -> Callable[[float], float]:
    def schedule(progress_remaining: float) -> float:
        raise RuntimeError(f"{key} of this model was not restored (SB3Controller loads models for prediction)")

    return schedule


def _policy_class(algo_cls: Any, alias: str | None, stored: Mapping[str, Any] | None, path: Path) -> Any:
    """The policy class, from the card's alias, checked against the zip's module / class name."""
    aliases: Mapping[str, Any] = getattr(algo_cls, "policy_aliases", {})
    module = None if stored is None else stored.get("__module__")
    owner = None
    if stored is not None:
        m = _METHOD_OWNER.match(str(stored.get("__init__", "")))
        owner = m.group(1) if m else None
    if alias is not None:
        if alias not in aliases:
            raise ValueError(f"{path}: policy {alias!r} is not a {algo_cls.__name__} policy "
                             f"(one of {', '.join(aliases)})")
        cls = aliases[alias]
        if (module is not None and cls.__module__ != module) or (owner is not None and cls.__name__ != owner):
            raise ValueError(f"{path}: the model card's policy {alias!r} ({cls.__module__}.{cls.__name__}) is not the "
                             f"model's ({module}.{owner})")
        return cls
    for cls in aliases.values():  # no card: the alias whose class the zip names
        if cls.__module__ == module and cls.__name__ == owner:
            return cls
    raise ValueError(f"{path}: cannot identify the policy class ({module}.{owner}) among {algo_cls.__name__}'s "
                     f"{', '.join(aliases)}; give it in {MODEL_CARD_FILE}")


class SB3Controller:
    """A saved Stable-Baselines3 model (``model.zip``) with its model card and normalisation.

    The observation is normalised with the saved statistics (no update) before
    ``model.predict``.  Batches work as for any SB3 model.  A model trained on stacked frames
    (the card's ``frame_stack``, SB3's ``VecFrameStack`` over VecNormalize) keeps its frame
    buffer in the recurrent ``state`` that ``predict`` returns: pass it back on the next call,
    with ``episode_start`` true where an episode begins (the buffer is zeroed there, as
    ``VecFrameStack`` does on reset); the stacking itself is SB3's ``StackedObservations``.

    The card's ``env_kwargs`` are kept in ``train_env_kwargs`` so that the evaluation can
    refuse to run the model in an env that observes or actuates differently; ``env_id`` is
    the card's env id, ``frame_observation_space`` / ``action_space`` the training env's
    (one frame: before any stacking).

    Without a ``model_card.json`` the model is taken to be trained in the default
    ``NLGShimmy-v0`` (checked against the spaces stored in the zip), with ``vecnormalize.npz``
    beside it if present, and the frame stack read from the observation size.

    Parameters
    ----------
    path : str or Path
        The ``.zip`` file, a folder holding ``model.zip``, or a packaged policy name
        (``"ppo_default"``, :data:`shimmy_env.resources.POLICY_NAMES`).
    algo : str, optional
        ``PPO``, ``SAC``, ``TD3``, ``A2C`` or ``DDPG``; default the card's, else read from the zip.
    vecnormalize : str or Path or None or False, optional
        Statistics file (``.npz``; a ``.pkl`` only with ``trust_pickle``); default the card's
        (``vecnormalize.npz`` beside the zip when there is no card and it exists); False: none.
    device : str
        Torch device (default "cpu").
    trust_pickle : bool
        UNSAFE, default False.  Allow reading a legacy ``vecnormalize.pkl`` (given as
        ``vecnormalize``, or found beside a model with neither a card nor an ``.npz``).
        Unpickling executes code stored in the file: only for files you trust.
    residual_law : Controller, optional
        The base law of a residual policy (a card with ``residual``,
        :mod:`shimmy_env.control.residual`): required then, and its ``spec`` must be the card's;
        :func:`~shimmy_env.control.make_controller` builds it from the card.  ``predict`` then
        returns ``clip(law + scale * clip(policy, -1, 1), -1, 1)`` (:attr:`residual`) and its
        state is the pair (policy state, law state).

    Raises
    ------
    FileNotFoundError
        No such model (or statistics file).
    ValueError
        Not an SB3 zip, unknown algorithm, a card that contradicts the zip, or a pickle
        without ``trust_pickle``.
    """

    kind = "sb3"
    supports_batch = True
    measures: tuple[str, ...] = ("observation",)

    def __init__(self, path: str | Path, algo: str | None = None, vecnormalize: str | Path | None | bool = None,
                 device: str = "cpu", *, trust_pickle: bool = False, residual_law: Controller | None = None) -> None:
        self._spec = str(path)
        try:
            self.path = policy_path(path)
        except FileNotFoundError:
            raise FileNotFoundError(f"SB3 model {self._spec!r} does not exist (a model.zip, a folder holding one, "
                                    "or a packaged policy name)") from None
        card_file = self.path.with_name(MODEL_CARD_FILE)
        self.model_card: ModelCard | None = ModelCard.read(card_file) if card_file.is_file() else None
        card = self.model_card
        data = _zip_data(self.path)
        algo_name = (algo or (card.algo if card is not None else None) or detect_algo(self.path, data)).upper()
        cls = algo_class(algo_name)
        if cls is None:
            raise ValueError(f"unknown SB3 algorithm {algo_name!r} for {self.path}: expected one of {SB3_ALGOS}")
        self.algo = algo_name

        env_id = card.env_id if card is not None else ENV_ID
        env_kw = dict(card.env_kwargs) if card is not None else {}
        self.train_env_kwargs: dict[str, Any] | None = dict(env_kw) if card is not None else None
        self.env_id: str = env_id
        frame_space, action_space = _env_spaces(env_id, env_kw)
        self.frame_observation_space: Any = frame_space
        self.action_space: Any = action_space
        stored_obs = data.get("observation_space")
        self.frame_stack = card.frame_stack if card is not None else _infer_frame_stack(stored_obs, frame_space)
        from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

        self._stacker: Any = None
        obs_space = frame_space
        if self.frame_stack > 1:
            self._stacker = StackedObservations(1, self.frame_stack, frame_space)
            obs_space = self._stacker.stacked_observation_space
        origin = f"{env_id} with env_kwargs {env_kw}" + (f", {self.frame_stack} frames" if self.frame_stack > 1 else "")
        spaces = {"observation_space": obs_space, "action_space": action_space}
        for key in _SPACES:
            stored = data.get(key)
            if isinstance(stored, Mapping):
                _check_space(self.path, key, stored, spaces[key], origin)
        custom = self._custom_objects(data, cls, card, spaces)
        self.model = cls.load(str(self.path), device=device, custom_objects=custom)
        self._frame_shape: tuple[int, ...] = tuple(frame_space.shape or ())

        self.vecnormalize_path, self.obs_normalizer = self._normalization(vecnormalize, trust_pickle)
        self.residual: ResidualAction | None = self._residual(residual_law)

    def _residual(self, law: Controller | None) -> ResidualAction | None:
        """The residual composition of a card with ``residual`` (None without)."""
        spec = None if self.model_card is None else self.model_card.residual
        if spec is None:
            if law is not None:
                raise ValueError(f"{self.path}: residual_law given, but {MODEL_CARD_FILE} has no residual entry")
            return None
        if law is None:
            raise ValueError(f"{self.path} is a residual policy (the correction on {spec.controller!r}, scale "
                             f"{spec.scale:g}): load it with shimmy_env.control.make_controller(path), which builds "
                             "the law from the model card, or pass residual_law= (see shimmy_env.control.residual "
                             "for plain SB3)")
        from .residual import ResidualAction

        if getattr(law, "spec", None) != spec.controller:
            raise ValueError(f"{self.path}: residual_law {getattr(law, 'spec', law)!r} is not the model card's "
                             f"{spec.controller!r}")
        return ResidualAction(law, spec.scale)

    # ------------------------------------------------------------------ loading
    def _custom_objects(self, data: Mapping[str, Any], cls: Any, card: ModelCard | None,
                        spaces: Mapping[str, Any]) -> dict[str, Any]:
        """A replacement for every cloudpickled entry of ``data`` (nothing is deserialised)."""
        out: dict[str, Any] = {}
        for key in _serialized_keys(data):
            entry = data[key]
            if key in spaces:
                out[key] = spaces[key]
            elif key == "policy_kwargs":
                out[key] = _policy_kwargs(entry, self.path)
            elif key == "policy_class":
                out[key] = _policy_class(cls, None if card is None else card.policy, entry, self.path)
            elif key in _SCHEDULES:
                c = _constant(entry)
                # learning_rate / lr_schedule only size the optimizer, whose state is then loaded from the zip
                out[key] = c if c is not None else (0.0 if key in ("learning_rate", "lr_schedule")
                                                    else _not_restored(key))
            else:  # training state (last observations, episode buffers, buffer classes, action noise, ...)
                out[key] = None
        if "policy_class" not in out:  # stored as plain text (never by SB3 2.x): still the card's alias
            out["policy_class"] = _policy_class(cls, None if card is None else card.policy, None, self.path)
        return out

    def _normalization(self, vecnormalize: str | Path | None | bool,
                       trust_pickle: bool) -> tuple[Path | None, NormalizationStats | None]:
        card = self.model_card
        folder = self.path.parent
        spec = card.normalization if card is not None else None
        if vecnormalize is False:
            return None, None
        if vecnormalize is None or vecnormalize is True:
            if card is not None:
                if spec is None:
                    return None, None
                f = folder / spec.file
                if not f.is_file():
                    raise FileNotFoundError(f"{card_path(self.path)} names the normalisation file {spec.file!r}, "
                                            f"which is not in {folder}")
            else:
                npz, pkl = folder / NORMALIZATION_FILE, folder / "vecnormalize.pkl"
                zoo = None if npz.is_file() or pkl.is_file() else zoo_params_dir(self.path)
                if npz.is_file():
                    f = npz
                elif pkl.is_file() or zoo is not None:
                    if zoo is not None:
                        pkl = zoo / ZOO_STATS_FILE
                        if not trust_pickle:
                            raise ValueError(
                                f"{self.path} is an rl-zoo3 run whose normalisation statistics are the pickle {pkl}, "
                                f"which is not loaded by default (unpickling runs code stored in the file). Convert "
                                f"the run once with `python -m shimmy_env.train.zoo {self.path.parent} --trust-pickle` "
                                f"(writes {MODEL_CARD_FILE} + {NORMALIZATION_FILE} beside the model), pass "
                                "trust_pickle=True if you trust the file (unsafe), or vecnormalize=False to run "
                                "without normalisation (wrong inputs for a policy trained with it)")
                    if not trust_pickle:
                        raise ValueError(
                            f"{pkl} beside {self.path.name} is a pickle, which is not loaded by default (unpickling "
                            f"runs code stored in the file). Convert it to {NORMALIZATION_FILE} and write a "
                            f"{MODEL_CARD_FILE}, pass vecnormalize=False to ignore it, or trust_pickle=True if "
                            "you trust the file (unsafe)")
                    f = pkl
                else:
                    return None, None
        else:
            f = Path(str(vecnormalize)).expanduser()
            if not f.is_file():
                raise FileNotFoundError(f"normalisation statistics {str(f)!r} do not exist")
        if f.suffix == ".pkl":
            if not trust_pickle:
                raise ValueError(f"{f} is a pickle, which is not loaded without trust_pickle=True (unpickling runs "
                                 f"code stored in the file); use a {NORMALIZATION_FILE}")
            stats = NormalizationStats.from_pickle(f)
        else:
            try:
                stats = NormalizationStats.load(f, spec)
            except (OSError, ValueError) as e:
                if isinstance(e, ModelCardError):
                    raise
                raise ValueError(f"{f}: not a normalisation .npz ({e})") from None
        n_frame = int(np.prod(self._frame_shape)) if self._frame_shape else 0
        if n_frame and stats.obs_mean.size != n_frame:
            raise ValueError(f"{f}: statistics of {stats.obs_mean.size} observations, the model's frame has {n_frame}")
        return f, stats

    # ------------------------------------------------------------------ views
    @property
    def spec(self) -> str:
        """The model as given (path or packaged name: what :func:`make_controller` takes)."""
        return self._spec

    @property
    def fingerprint(self) -> str:
        """Spec plus a hash of the model, normalisation and card files: changes when the model is
        retrained (the evaluation's resume key)."""
        h = hashlib.sha1(self.path.read_bytes())
        for f in (self.vecnormalize_path, card_path(self.path)):
            if f is not None and f.is_file():
                h.update(f.read_bytes())
        return f"{self._spec}#sha1:{h.hexdigest()[:12]}"

    @property
    def observation_shape(self) -> tuple[int, ...]:
        """Shape of one env observation the model was trained on (one frame when stacked)."""
        return self._frame_shape

    # ------------------------------------------------------------------ SB3-style interface
    def predict(self, observation: ArrayLike, state: Any = None, episode_start: NDArray[np.bool_] | None = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        """``model.predict`` on the (normalised, frame-stacked) observation.

        With ``frame_stack > 1`` the returned ``state`` is the frame buffer (n, frame_stack *
        obs_dim); a ``state`` of None (or of another batch size) starts a new buffer.  A residual
        policy (:attr:`residual`) returns its law's action plus the bounded correction, and the
        state (policy state, law state).
        """
        if self.residual is not None:
            pol_state, law_state = state if isinstance(state, tuple) and len(state) == 2 else (None, None)
            a, pol_state = self._predict(observation, pol_state, episode_start, deterministic)
            out, law_state = self.residual(observation, a, law_state, episode_start)
            return out, (pol_state, law_state)
        return self._predict(observation, state, episode_start, deterministic)

    def _predict(self, observation: ArrayLike, state: Any, episode_start: NDArray[np.bool_] | None,
                 deterministic: bool) -> tuple[NDArray[np.float32], Any]:
        """The policy's own action (the correction, for a residual policy)."""
        obs = np.asarray(observation, dtype=np.float32)
        if self.obs_normalizer is not None and self.obs_normalizer.norm_obs:
            obs = self.obs_normalizer.normalize_obs(obs)
        if self._stacker is not None:
            single = obs.ndim == 1
            o = obs[None] if single else obs
            n = o.shape[0]
            stack = copy.copy(self._stacker)  # shares the spaces; the buffer below is this call's own
            if isinstance(state, np.ndarray) and state.shape == (n, *self._stacker.stacked_shape):
                buf = state.astype(self._stacker.stacked_obs.dtype, copy=True)
                if episode_start is not None:
                    buf[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0  # VecFrameStack on reset
                stack.stacked_obs = buf
                stacked, _ = stack.update(o, np.zeros(n, dtype=bool), [{} for _ in range(n)])
            else:
                stack.stacked_obs = np.zeros((n, *self._stacker.stacked_shape), dtype=self._stacker.stacked_obs.dtype)
                stacked = stack.reset(o)
            action, _ = self.model.predict(stacked[0] if single else stacked, deterministic=deterministic)
            return np.asarray(action, dtype=np.float32), stacked
        action, state = self.model.predict(obs, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        return np.asarray(action, dtype=np.float32), state

    def __repr__(self) -> str:
        return f"SB3Controller({self._spec!r}, algo={self.algo!r})"


#: rl-zoo3's run layout: ``<run>/<env>.zip`` (or ``best_model.zip``) beside ``<run>/<env>/``,
#: which holds ``config.yml`` (the hyperparameters), ``args.yml`` and ``vecnormalize.pkl``.
ZOO_CONFIG_FILE, ZOO_ARGS_FILE, ZOO_STATS_FILE = "config.yml", "args.yml", "vecnormalize.pkl"


def zoo_params_dir(model: Path) -> Path | None:
    """The rl-zoo3 parameter folder (``<run>/<env>/`` with ``config.yml`` and a
    ``vecnormalize.pkl``) beside ``model``, or None when ``model`` is not in an rl-zoo3 run
    that normalises (or the folder is ambiguous)."""
    found = [d for d in sorted(model.parent.iterdir()) if d.is_dir() and (d / ZOO_CONFIG_FILE).is_file()
             and (d / ZOO_STATS_FILE).is_file()] if model.parent.is_dir() else []
    named = [d for d in found if d.name == model.stem]
    return named[0] if named else (found[0] if len(found) == 1 else None)


def model_card_of(path: str | Path) -> ModelCard | None:
    """The model card beside a model (a ``.zip``, a folder holding ``model.zip`` or a packaged
    policy name), or None when it has none.

    Raises
    ------
    FileNotFoundError
        No such model.
    ModelCardError
        A malformed card.
    """
    try:
        model = policy_path(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"SB3 model {str(path)!r} does not exist (a model.zip, a folder holding one, "
                                "or a packaged policy name)") from None
    card = card_path(model)
    return ModelCard.read(card) if card.is_file() else None


def card_path(model: Path) -> Path:
    """The model card's path beside ``model`` (``model_card.json``)."""
    return model.with_name(MODEL_CARD_FILE)


def _env_spaces(env_id: str, env_kwargs: Mapping[str, Any]) -> tuple[Any, Any]:
    """(observation_space, action_space) of ``gymnasium.make(env_id, **env_kwargs)``
    (``env_id`` one of :data:`~shimmy_env.control.model_card.ENV_IDS`: nothing is imported)."""
    import gymnasium as gym

    check_env_id(env_id)
    try:
        env = gym.make(env_id, **dict(env_kwargs))
    except Exception as e:  # noqa: BLE001 - any failure to build the env is a card problem
        raise ValueError(f"cannot build the training env {env_id!r} with env_kwargs {dict(env_kwargs)} of the "
                         f"model card ({type(e).__name__}: {e})") from None
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def _infer_frame_stack(stored: Any, frame_space: Any) -> int:
    """Frames stacked in a model without a card: its observation size over the env's."""
    shape = stored.get("_shape") if isinstance(stored, Mapping) else None
    frame = tuple(frame_space.shape or ())
    if not shape or not frame or len(shape) != len(frame) or tuple(shape[:-1]) != frame[:-1]:
        return 1
    n, d = int(shape[-1]), int(frame[-1])
    return n // d if d and n % d == 0 and n >= d else 1
