"""Strict training configuration: rl-zoo3 hyperparameter layout plus a ``shimmy_env`` section.

A config file looks like::

    NLGShimmy-v0:                 # rl-zoo3 layout: python -m rl_zoo3.train reads this part
      n_timesteps: 1.0e+6
      policy: MlpPolicy
      n_envs: 16
      normalize: "{'norm_obs': True, 'norm_reward': False}"
      env_kwargs: {...}           # passed to gym.make("NLGShimmy-v0", **env_kwargs)
      learning_rate: 3.0e-4       # ... any keyword of the SB3 algorithm's constructor
      frame_stack: 4              # optional: the policy sees the last 4 observations
    shimmy_env:                   # our extras (rl-zoo3 ignores other top-level keys)
      algo: ppo
      seed: 0
      ...

Every key is checked: algorithm keywords against the SB3 constructor's signature, ``env_kwargs`` against the
environment constructor, the ``shimmy_env`` section against :class:`TrainSettings`. Unknown keys raise
:class:`ConfigError` naming the key and the file. (PyYAML reads ``1e5`` as a string: write ``1.0e+5``; strings
that look like numbers are rejected for numeric keys with that hint.) Of rl-zoo3's own keys, ``n_timesteps``,
``policy``, ``n_envs``, ``normalize``, ``env_kwargs``, ``policy_kwargs``, ``frame_stack`` (VecFrameStack over
VecNormalize, as rl-zoo3 does; the evaluation's :class:`~shimmy_env.control.SB3Controller` stacks frames the
same way) and the off-policy ``noise_type`` / ``noise_std`` are implemented; the others are refused by name.
A key repeated in one mapping of the file is an error (plain YAML keeps the last one).

A file can be a *delta* over a packaged config: a top-level ``base: <packaged config name>``
(e.g. ``base: ppo_realistic``) next to the sections it changes, merged onto that config before
the validation (:mod:`shimmy_env.train.config_file` gives the merge rule: mappings merged key
by key, recursively; scalars and lists replaced).  rl-zoo3 does not know ``base``: give it the
resolved ``config.yaml`` of a run directory.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import inspect
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shimmy_env import ENV_ID
from shimmy_env.control.activations import ACTIVATIONS
from shimmy_env.control.activations import activation_name as _activation_name
from shimmy_env.limits import MAX_FRAME_STACK, LimitError, check_nesting

from . import checks
from .config_file import ConfigError, merge, read_config, read_yaml
from .constrained import ConstrainedSettings, parse_constrained
from .dagger import DaggerSettings, check_dagger
from .pretrain import check_pretrain
from .residual import ResidualSettings, check_residual

__all__ = ["ACTIVATIONS", "ALGOS", "ENV_ID", "ConfigError", "EvalSettings", "PretrainSettings", "TrainConfig",
           "TrainSettings", "action_noise", "activation_name", "algo_kwargs", "frame_stack", "load", "merge",
           "normalize_kwargs", "read_yaml", "validate", "with_overrides"]

ALGOS = ("ppo", "ppo_lstm", "sac", "td3")
#: On-policy algorithms (rollout buffer: ``batch_size`` divides ``n_steps * n_envs``; no action noise).
ON_POLICY = ("ppo", "ppo_lstm")

#: rl-zoo3 keys that are not algorithm constructor arguments.
ZOO_KEYS = {
    "n_timesteps", "policy", "n_envs", "normalize", "env_kwargs", "policy_kwargs", "frame_stack",
    "env_wrapper", "vec_env_wrapper", "callback", "noise_type", "noise_std", "monitor_kwargs",
    "replay_buffer_class", "replay_buffer_kwargs",
}
#: zoo keys this trainer does not implement (they would be silently ignored otherwise).
UNSUPPORTED_ZOO_KEYS = {"env_wrapper", "vec_env_wrapper", "callback", "monitor_kwargs",
                        "replay_buffer_class"}
#: constructor arguments the trainer sets itself.
RESERVED_ALGO_KEYS = {"env", "seed", "tensorboard_log", "verbose", "device", "_init_setup_model", "self"}


#: Settings that are an interval [env-steps] >= 1 or null (off).
_NULLABLE_FREQS = ("checkpoint_freq", "freq")
#: Smallest value of the integer settings (default 0).
_INT_LOW = {"max_episode_steps": 1, "env_steps": 1, "epochs": 1, "batch_size": 1}
#: Largest seed.
MAX_SEED = 2**32 - 1


@dataclass(frozen=True)
class EvalSettings:
    """EvalCallback on a fixed validation set of (speed, free play) points.

    Attributes
    ----------
    freq : int or None
        Evaluate every ``freq`` env-steps (summed over the vectorised envs), >= 1; ``null``: no
        validation.
    speeds_kmh : list of float
        Validation speeds [km/h].
    free_plays_rad : list of float
        Validation free plays [rad].
    ic_scales : list of float
        Initial-condition scales (times the paper IC); signed values flip it.
    """

    freq: int | None = 20_000
    speeds_kmh: tuple[float, ...] = (60.0, 150.0, 250.0)
    free_plays_rad: tuple[float, ...] = (5e-4, 3e-3)
    ic_scales: tuple[float, ...] = (1.0, -5.0)


@dataclass(frozen=True)
class PretrainSettings:
    """Imitation warm start (PPO only; :mod:`shimmy_env.train.pretrain`).

    Attributes
    ----------
    controller : str or None
        Spec of the law to imitate (``"onoff:threshold=0.02"``; any law of
        ``shimmy-env evaluate``'s registry, not a model file); None: no warm start.
    env_steps : int
        Demonstration env-steps (summed over the envs), >= 1; outside ``n_timesteps``.
    epochs : int
        Behaviour-cloning passes over the demonstrations, >= 1.
    batch_size : int
        Behaviour-cloning minibatch [samples], >= 1.
    learning_rate : float
        Behaviour-cloning Adam step size, > 0.
    critic_env_steps : int
        The first env-steps of PPO with the actor frozen (value-function warm-up), >= 0,
        < ``n_timesteps``.
    target_scale : float
        Factor on the demonstrated actions before the fit [-], in [1, 3] (default 1: the
        actions themselves).  A smooth network fitted to a bang-bang law's +-1 blurs the
        switch (means between the levels where the law's input is near its threshold, e.g.
        a noisy gyro rate); fitted to +-s, its clipped output switches as sharply as the law.
        Too large a factor puts the means far outside the box, where PPO's exploration no
        longer changes the applied action.
    """

    controller: str | None = None
    env_steps: int = 400_000
    epochs: int = 60
    batch_size: int = 4096
    learning_rate: float = 1e-3
    critic_env_steps: int = 300_000
    target_scale: float = 1.0


@dataclass(frozen=True)
class TrainSettings:
    """The ``shimmy_env`` section of a config.

    Attributes
    ----------
    algo : str
        ``ppo``, ``ppo_lstm`` (sb3-contrib's RecurrentPPO, rl-zoo3's name; the ``[zoo]`` extra),
        ``sac`` or ``td3``.
    seed : int
        Seed of the model, the training envs (env i gets seed + i) and the evaluation.
    vec_env : str
        ``batched`` (native numba batch behind SB3's VecEnv API) or ``dummy`` (DummyVecEnv).
    max_episode_steps : int
        Training (and validation) episode length [control steps of 2 ms]; the evaluation
        grid uses 2500 (5 s).
    init_action : float or None
        Initial mean action of the policy in [-1, 1] (the output bias; the weights of the
        last layer are scaled down so the initial policy is nearly constant): 1.0 starts
        from the passive C_max damper, which suppresses everywhere, and lets the effort
        term pull the damping down.  None: the algorithm's own initialisation (mean 0).
    bound_actions : bool
        PPO only: after every update, pull the policy's Gaussian mean back into the action box
        (:class:`~shimmy_env.train.callbacks.ActionBoundsCallback`; default false). Without it,
        a policy whose mean leaves the box far enough gets the same clipped action for every
        sample and stops learning.
    checkpoint_freq : int, "auto" or None
        Save a resumable checkpoint every this many env-steps (>= 1); ``"auto"`` (default): a
        tenth of ``n_timesteps``, at most 1e6; ``null``: no checkpoints.
    max_wall_time_s : float
        Stop training after this wall time [s] (the model so far is saved); 0 or ``null`` = no limit.
    runs_dir : str
        Parent of the run directories.
    progress_bar : bool
        SB3's progress bar (tqdm + rich).
    eval : EvalSettings
    pretrain, residual, dagger : PretrainSettings, ResidualSettings, DaggerSettings
        Imitation of a law, a residual policy on a law, a teacher distilled by DAgger (each off
        unless its ``pretrain.controller``, ``residual.controller``, ``dagger.teacher`` is set).
    constrained : ConstrainedSettings or None
        Lagrange multipliers on the env's costs (:mod:`shimmy_env.train.constrained`); None: off.
    """

    algo: str = "ppo"
    seed: int = 0
    vec_env: str = "batched"
    max_episode_steps: int = 1000
    init_action: float | None = None
    bound_actions: bool = False
    checkpoint_freq: int | str | None = "auto"
    max_wall_time_s: float = 0.0
    runs_dir: str = "runs"
    progress_bar: bool = True
    eval: EvalSettings = field(default_factory=EvalSettings)
    pretrain: PretrainSettings = field(default_factory=PretrainSettings)
    residual: ResidualSettings = field(default_factory=ResidualSettings)
    dagger: DaggerSettings = field(default_factory=DaggerSettings)
    constrained: ConstrainedSettings | None = None


@dataclass(frozen=True)
class TrainConfig:
    """A validated config.

    Attributes
    ----------
    hyperparams : dict
        The rl-zoo3 section (``NLGShimmy-v0``), numbers converted.
    settings : TrainSettings
        The ``shimmy_env`` section.
    source : str
        Where it came from (a file path or ``"<dict>"``), for error messages.
    name : str or None
        The packaged config name (``"ppo"``) or the file's stem; None for a dict.
    """

    hyperparams: dict[str, Any]
    settings: TrainSettings
    source: str = "<dict>"
    name: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The config as a plain dict, in file layout (for the run directory)."""
        s = dataclasses.asdict(self.settings)
        s["eval"] = {k: list(v) if isinstance(v, tuple) else v for k, v in s["eval"].items()}
        return {ENV_ID: copy.deepcopy(self.hyperparams), "shimmy_env": s}


def _algo_class(algo: str) -> type:
    """The SB3 class of an :data:`ALGOS` name (the loader's map, ``control.sb3.algo_class``)."""
    from shimmy_env.control.sb3 import algo_class

    try:
        cls: type = algo_class(algo)
    except ImportError as e:
        raise ConfigError(f"algo {algo}: {e}") from None
    return cls


def _num(value: Any, key: str, src: str, *, integer: bool = False, low: float | None = None) -> Any:
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            pass
        else:
            raise ConfigError(
                f"{src}: {key} = {value!r} is a string; PyYAML reads numbers like 1e5 as strings, "
                f"write 1.0e+5"
            )
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{src}: {key} = {value!r} must be a number")
    if not math.isfinite(value):
        raise ConfigError(f"{src}: {key} = {value!r} must be finite")
    if integer:
        if float(value) != int(value):
            raise ConfigError(f"{src}: {key} = {value!r} must be a whole number")
        value = int(value)
    if low is not None and value < low:
        raise ConfigError(f"{src}: {key} = {value!r} must be >= {low}")
    return value


def _strict_dataclass(cls: type, data: Any, src: str, prefix: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{src}: {prefix} must be a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{src}: unknown key {prefix}.{unknown[0]!s}; allowed: {sorted(fields)}")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        f = fields[name]
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc,operator]
        key = f"{prefix}.{name}"
        if name in _NULLABLE_FREQS:  # a frequency >= 1, or null (off); checkpoint_freq also "auto"
            if value is None or (value == "auto" and name == "checkpoint_freq"):
                kwargs[name] = value
                continue
            if isinstance(value, str) and value != "auto" and value.strip().lower() in ("off", "none", "null"):
                kwargs[name] = None
                continue
            if value == 0 and not isinstance(value, bool):
                raise ConfigError(f"{src}: {key} = 0 would act every step; write null to switch it off, "
                                  "or an interval >= 1 [env-steps]")
            kwargs[name] = _num(value, key, src, integer=True, low=1)
            continue
        if name == "constrained":  # its own nested layout (costs by name): train/constrained.py
            kwargs[name] = parse_constrained(value, key, src, ConfigError, data.get("algo", "ppo") in ON_POLICY)
        elif name in ("controller", "teacher"):  # a controller spec (pretrain, residual, dagger), or null
            if value is not None:
                _check_controller(value, key, src)
            kwargs[name] = value
        elif name == "init_action":
            if value is not None:
                value = float(_num(value, key, src))
                if not -1.0 <= value <= 1.0:
                    raise ConfigError(f"{src}: {key} = {value!r} must be in [-1, 1] (or null)")
            kwargs[name] = value
        elif dataclasses.is_dataclass(default):
            kwargs[name] = _strict_dataclass(type(default), value, src, key)
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f"{src}: {key} = {value!r} must be true or false")
            kwargs[name] = value
        elif isinstance(default, int):
            kwargs[name] = _num(value, key, src, integer=True, low=_INT_LOW.get(name, 0))
            if name == "seed" and kwargs[name] > MAX_SEED:
                raise ConfigError(f"{src}: {key} = {value!r} must be an integer in [0, {MAX_SEED}]")
        elif isinstance(default, float):
            if name == "max_wall_time_s" and value is None:  # null: no limit (as 0)
                kwargs[name] = 0.0
                continue
            kwargs[name] = float(_num(value, key, src, low=0))
        elif isinstance(default, tuple):
            if not isinstance(value, (list, tuple)) or not value:
                raise ConfigError(f"{src}: {key} must be a non-empty list")
            kwargs[name] = tuple(float(_num(v, f"{key}[{i}]", src)) for i, v in enumerate(value))
        else:
            if not isinstance(value, str):
                raise ConfigError(f"{src}: {key} = {value!r} must be a string")
            kwargs[name] = value
    try:
        return cls(**kwargs)
    except ValueError as e:  # a block's own __post_init__ check (DaggerSettings)
        raise ConfigError(f"{src}: {prefix}.{e}") from None


def _check_controller(value: Any, key: str, src: str) -> None:
    from shimmy_env.control.registry import parse_spec

    if not isinstance(value, str):
        raise ConfigError(f"{src}: {key} = {value!r} must be a controller spec string (or null)")
    try:
        kind, _ = parse_spec(value)
    except ValueError as e:
        raise ConfigError(f"{src}: {key}: {e}") from None
    if kind == "sb3":
        raise ConfigError(f"{src}: {key} = {value!r}: imitate a law of the controller registry, not a model")


def activation_name(value: Any, key: str = "policy_kwargs.activation_fn", src: str = "<config>") -> str:
    """The canonical ``torch.nn`` class name of an activation given as ``"nn.ReLU"``,
    ``"torch.nn.ReLU"``, ``"ReLU"`` or ``"relu"`` (only names in :data:`ACTIVATIONS`;
    :func:`shimmy_env.control.activations.activation_name` with the config's key in the error)."""
    try:
        return _activation_name(value)
    except ValueError as exc:
        raise ConfigError(f"{src}: {key}: {exc}") from None


def _dotted(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None else f"{base}.{node.attr}"
    return None


def _safe_value(node: ast.expr, key: str, src: str) -> Any:
    """A literal python expression as rl-zoo3 writes it, without evaluating code: constants,
    lists, tuples, dicts, ``dict(k=v, ...)`` calls, and ``nn.<Activation>`` names (returned
    as the string ``"nn.<Activation>"``; :func:`algo_kwargs` turns it into the class)."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
        if any(kw.arg is None for kw in node.keywords):
            raise ConfigError(f"{src}: {key}: ** is not supported")
        return {kw.arg: _safe_value(kw.value, f"{key}.{kw.arg}", src) for kw in node.keywords}
    if isinstance(node, ast.List | ast.Tuple):
        items = [_safe_value(e, key, src) for e in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict):
        if any(k is None for k in node.keys):
            raise ConfigError(f"{src}: {key}: ** is not supported")
        return {_safe_value(k, key, src): _safe_value(v, key, src) for k, v in zip(node.keys, node.values)
                if k is not None}
    dotted = _dotted(node)
    if dotted is not None and (dotted.startswith(("nn.", "torch.nn.")) or dotted in ACTIVATIONS):
        return f"nn.{activation_name(dotted, key, src)}"
    try:
        return ast.literal_eval(node)
    except ValueError:
        raise ConfigError(f"{src}: {key}: only literals, dict(...) and nn.<Activation> names are supported "
                          f"(got {ast.unparse(node)!r})") from None


def _literal(value: Any, key: str, src: str) -> Any:
    """rl-zoo3 writes policy_kwargs / normalize as python expressions in strings
    (``"dict(activation_fn=nn.ReLU, net_arch=dict(pi=[64], vf=[64]))"``): parsed with
    :mod:`ast`, never evaluated (see :func:`_safe_value`)."""
    if not isinstance(value, str):
        return value
    try:
        check_nesting(value, f"{src}: {key}")
        node = ast.parse(value.strip(), mode="eval").body
    except LimitError as e:
        raise ConfigError(str(e)) from None
    except (SyntaxError, ValueError, MemoryError, RecursionError):
        raise ConfigError(f"{src}: {key} = {value!r} is not a literal dict / bool") from None
    return _safe_value(node, key, src)


def validate(raw: dict[str, Any], source: str = "<dict>") -> TrainConfig:
    """Validate a loaded config mapping; raise :class:`ConfigError` on the first problem."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: top level must be a mapping")
    unknown_top = sorted(set(raw) - {ENV_ID, "shimmy_env"})
    if unknown_top:
        raise ConfigError(f"{source}: unknown top-level key {unknown_top[0]!r}; allowed: {ENV_ID!r}, 'shimmy_env'")
    if ENV_ID not in raw:
        raise ConfigError(f"{source}: missing the {ENV_ID!r} section (rl-zoo3 hyperparameters)")
    settings = _strict_dataclass(TrainSettings, raw.get("shimmy_env"), source, "shimmy_env")
    if settings.algo not in ALGOS:
        raise ConfigError(f"{source}: shimmy_env.algo = {settings.algo!r}; allowed: {list(ALGOS)}")
    if settings.bound_actions and settings.algo != "ppo":
        why = "keeps a recurrent state" if settings.algo == "ppo_lstm" else "squashes its actions with tanh"
        raise ConfigError(f"{source}: shimmy_env.bound_actions is for algo ppo (a Gaussian mean clipped to the "
                          f"box); {settings.algo} {why}")
    if settings.vec_env not in ("batched", "dummy"):
        raise ConfigError(f"{source}: shimmy_env.vec_env = {settings.vec_env!r}; allowed: 'batched', 'dummy'")
    hp = copy.deepcopy(raw[ENV_ID])
    if not isinstance(hp, dict):
        raise ConfigError(f"{source}: {ENV_ID} must be a mapping")
    sec = f"{ENV_ID}"
    for k in sorted(set(hp) & UNSUPPORTED_ZOO_KEYS):
        raise ConfigError(f"{source}: {sec}.{k} is an rl-zoo3 key this trainer does not support")
    if "n_timesteps" not in hp:
        raise ConfigError(f"{source}: {sec}.n_timesteps is required")
    hp["n_timesteps"] = _num(hp["n_timesteps"], f"{sec}.n_timesteps", source, integer=True, low=1)
    hp.setdefault("policy", "MlpPolicy")
    hp["n_envs"] = _num(hp.get("n_envs", 1), f"{sec}.n_envs", source, integer=True, low=1)
    if "frame_stack" in hp:
        # rl-zoo3's key: VecFrameStack(n) on top of VecNormalize (the last n observations)
        hp["frame_stack"] = _num(hp["frame_stack"], f"{sec}.frame_stack", source, integer=True, low=1)
        if hp["frame_stack"] > MAX_FRAME_STACK:
            raise ConfigError(f"{source}: {sec}.frame_stack = {hp['frame_stack']} must be in [1, {MAX_FRAME_STACK}]")
    if "normalize" in hp:
        norm = _literal(hp["normalize"], f"{sec}.normalize", source)
        if not isinstance(norm, (bool, dict)):
            raise ConfigError(f"{source}: {sec}.normalize must be a bool or a dict of VecNormalize kwargs")
        if isinstance(norm, dict):
            from stable_baselines3.common.vec_env import VecNormalize

            allowed = set(inspect.signature(VecNormalize.__init__).parameters) - {"self", "venv"}
            bad = sorted(set(norm) - allowed)
            if bad:
                raise ConfigError(f"{source}: unknown key {sec}.normalize.{bad[0]}; allowed: {sorted(allowed)}")
            _checked(checks.check_normalize, norm, source, sec)
    pk = None
    if "policy_kwargs" in hp:
        pk = _literal(hp["policy_kwargs"], f"{sec}.policy_kwargs", source)
        if not isinstance(pk, dict):
            raise ConfigError(f"{source}: {sec}.policy_kwargs must be a dict")
        if "activation_fn" in pk:
            activation_name(pk["activation_fn"], f"{sec}.policy_kwargs.activation_fn", source)
    if "noise_type" in hp and hp["noise_type"] not in ("normal", "ornstein-uhlenbeck"):
        raise ConfigError(f"{source}: {sec}.noise_type = {hp['noise_type']!r}; allowed: 'normal', 'ornstein-uhlenbeck'")
    if "noise_std" in hp:
        hp["noise_std"] = float(_num(hp["noise_std"], f"{sec}.noise_std", source, low=0))
    if ("noise_type" in hp or "noise_std" in hp) and settings.algo in ON_POLICY:
        raise ConfigError(f"{source}: {sec}.noise_type / noise_std are for off-policy algorithms (sac, td3)")
    env_kwargs = hp.get("env_kwargs", {}) or {}
    if not isinstance(env_kwargs, dict):
        raise ConfigError(f"{source}: {sec}.env_kwargs must be a mapping")
    _check_env_kwargs(env_kwargs, source, sec)
    algo_cls = _algo_class(settings.algo)
    try:
        env_cfg = checks.check_env_values(env_kwargs, source, sec)
        checks.check_eval_points(settings.eval, env_cfg, source)
        checks.check_policy(hp, algo_cls, pk, source, sec)
    except checks.CheckFailed as e:
        raise ConfigError(str(e)) from None
    allowed_algo = set(inspect.signature(algo_cls.__init__).parameters) - RESERVED_ALGO_KEYS  # type: ignore[misc]
    for k in hp:
        if k in ZOO_KEYS:
            continue
        if k in RESERVED_ALGO_KEYS:
            raise ConfigError(f"{source}: {sec}.{k} is set by the trainer; remove it")
        if k not in allowed_algo:
            raise ConfigError(
                f"{source}: unknown key {sec}.{k} for {settings.algo.upper()}; allowed: {sorted(allowed_algo)}"
            )
        if isinstance(hp[k], str) and not _is_schedule(hp[k]) and k not in ("policy",):
            try:
                float(hp[k])
            except ValueError:
                continue
            _num(hp[k], f"{sec}.{k}", source)  # a number written as a string: ConfigError with the hint
    _checked(checks.check_algo_values, hp, source, sec)
    _checked(checks.check_budget, hp, settings, env_cfg, pk, settings.algo in ON_POLICY, source, sec)
    if settings.algo == "ppo_lstm" and hp.get("frame_stack", 1) > 1:
        raise ConfigError(f"{source}: {sec}.frame_stack = {hp['frame_stack']} with algo ppo_lstm: the LSTM "
                          "keeps the history; use one or the other")
    check_pretrain(settings, hp["n_timesteps"], source, ConfigError)  # shimmy_env.pretrain's block
    check_residual(settings, hp["n_timesteps"], source, ConfigError)  # shimmy_env.residual's block
    check_dagger(settings, hp["n_envs"], hp["n_timesteps"], source, ConfigError)  # shimmy_env.dagger's block
    if settings.algo in ON_POLICY and "batch_size" in hp and "n_steps" in hp:
        total = int(hp["n_steps"]) * hp["n_envs"]
        if total % int(hp["batch_size"]) != 0:
            raise ConfigError(
                f"{source}: {sec}.batch_size = {hp['batch_size']} must divide n_steps * n_envs = {total}"
            )
    return TrainConfig(hyperparams=hp, settings=settings, source=source)


def _checked(check: Any, *args: Any) -> None:
    """``check(*args)`` of :mod:`~shimmy_env.train.checks`, its CheckFailed re-raised as ConfigError."""
    try:
        check(*args)
    except checks.CheckFailed as e:
        raise ConfigError(str(e)) from None


def _is_schedule(value: str) -> bool:
    return value.startswith("lin_")


def _check_env_kwargs(env_kwargs: dict[str, Any], source: str, sec: str) -> None:
    """env_kwargs must be keywords of the environment (its core's constructor + render_mode)."""
    from shimmy_env.envs.config import EnvConfig

    allowed = set(EnvConfig.field_names()) | {"render_mode"}
    for k in env_kwargs:
        if k not in allowed:
            raise ConfigError(f"{source}: unknown key {sec}.env_kwargs.{k}; allowed: {sorted(allowed)}")


def load(path: str | Path) -> TrainConfig:
    """Read and validate a YAML config: a packaged config name (``"ppo"``, ``"sac"``, ``"td3"``,
    :data:`shimmy_env.resources.CONFIG_NAMES`) or a file path; a file with a top-level ``base``
    is merged onto that packaged config first (:mod:`shimmy_env.train.config_file`).

    Raises
    ------
    ConfigError
        The file does not exist or the config is invalid (the message names the key).
    """
    file, raw = read_config(path)
    cfg = validate(raw, str(file))
    return dataclasses.replace(cfg, name=file.stem)


def algo_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """Keyword arguments for the SB3 algorithm constructor (zoo keys removed, literals and
    ``lin_<x>`` schedules converted)."""
    out: dict[str, Any] = {}
    for k, v in cfg.hyperparams.items():
        if k in ZOO_KEYS - {"policy_kwargs", "replay_buffer_kwargs"}:
            continue
        if k in ("policy_kwargs", "replay_buffer_kwargs"):
            out[k] = _literal(v, k, cfg.source)
            continue
        if isinstance(v, str) and _is_schedule(v):
            initial = float(v.split("_", 1)[1])
            out[k] = _linear_schedule(initial)
            continue
        out[k] = v
    if "policy_kwargs" in out and "activation_fn" in out["policy_kwargs"]:
        import torch

        name = out["policy_kwargs"]["activation_fn"]
        if isinstance(name, str):
            out["policy_kwargs"]["activation_fn"] = getattr(torch.nn, activation_name(name, src=cfg.source))
    return out


class _LinearSchedule:
    """Picklable linear schedule (progress_remaining * initial), as rl-zoo3's ``lin_`` strings."""

    def __init__(self, initial: float) -> None:
        self.initial = initial

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial


def _linear_schedule(initial: float) -> _LinearSchedule:
    return _LinearSchedule(initial)


def action_noise(cfg: TrainConfig, n_actions: int = 1) -> Any:
    """The rl-zoo3 ``noise_type`` / ``noise_std`` keys as an SB3 action-noise object (or None)."""
    kind = cfg.hyperparams.get("noise_type")
    if kind is None:
        return None
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    std = float(cfg.hyperparams.get("noise_std", 0.1))
    mean, sigma = np.zeros(n_actions), std * np.ones(n_actions)
    if kind == "normal":
        return NormalActionNoise(mean, sigma)
    return OrnsteinUhlenbeckActionNoise(mean, sigma)


def normalize_kwargs(cfg: TrainConfig) -> dict[str, Any] | None:
    """VecNormalize kwargs, or None when normalisation is off."""
    norm = _literal(cfg.hyperparams.get("normalize", False), "normalize", cfg.source)
    if norm is True:
        return {}
    if norm is False or norm is None:
        return None
    return dict(norm)


def frame_stack(cfg: TrainConfig) -> int:
    """rl-zoo3's ``frame_stack``: the number of stacked observations the policy sees (1: none)."""
    return int(cfg.hyperparams.get("frame_stack", 1) or 1)


def with_overrides(cfg: TrainConfig, *, n_timesteps: int | None = None, seed: int | None = None,
                   progress_bar: bool | None = None) -> TrainConfig:
    """The config with the command line's overrides applied (None: keep the config's value).

    Parameters
    ----------
    cfg : TrainConfig
        The validated config.
    n_timesteps : int, optional
        Training budget [env-steps], >= 1.
    seed : int, optional
        Seed of the model and the envs.
    progress_bar : bool, optional
        SB3's progress bar.
    """
    hp = dict(cfg.hyperparams)
    settings = cfg.settings
    if n_timesteps is not None:
        hp["n_timesteps"] = _num(n_timesteps, "--n-timesteps", "override", integer=True, low=1)
        _checked(checks.check_timesteps, hp["n_timesteps"], "override", "--n-timesteps")
    if seed is not None:
        settings = dataclasses.replace(settings, seed=_num(seed, "--seed", "override", integer=True, low=0))
        if settings.seed > MAX_SEED:
            raise ConfigError(f"override: --seed = {seed!r} must be an integer in [0, {MAX_SEED}]")
    if progress_bar is not None:
        settings = dataclasses.replace(settings, progress_bar=bool(progress_bar))
    return dataclasses.replace(cfg, hyperparams=hp, settings=settings)
