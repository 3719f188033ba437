"""Protocol and base class of the shimmy-damper controllers for ``NLGShimmy-v0``.

Every controller maps an observation of the environment to an action in [-1, 1] (the
damper command ``C_Sh = c_min + (a + 1) / 2 (c_max - c_min)``) through the same call as a
Stable-Baselines3 model::

    action, state = controller.predict(obs, state=None, episode_start=None, deterministic=True)

so the evaluation (:mod:`shimmy_env.evaluation`) runs baselines and learned agents through one
code path.  ``predict`` accepts one observation (shape ``(n_obs,)``, returns shape ``(1,)``) or
a batch (``(N, n_obs)``, returns ``(N, 1)``), and is vectorised over the batch.

The classical laws (:mod:`shimmy_env.control.laws`) read physical quantities from the
observation by inverting the env's documented scaling
(:class:`shimmy_env.envs.observation.ObservationCodec`); what each law needs to measure is
listed in its ``measures`` attribute.

Units: C_Sh [N m s/rad], V [m/s], swivel rate [rad/s].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..envs.kernels import action_of_coefficient
from ..envs.layout import LOG, OBS_CHANNELS, OBS_NAMES
from ..envs.observation import ObservationCodec
from ..physics import NLGParams

__all__ = ["PolicyLike", "ControllerConfig", "Controller"]


@runtime_checkable
class PolicyLike(Protocol):
    """Anything the evaluation can run: an SB3 model or a :class:`Controller`."""

    def predict(
        self,
        observation: NDArray[Any],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[Any], Any]:  # pragma: no cover - protocol
        ...


@dataclass(frozen=True)
class ControllerConfig:
    """What a controller knows about the environment it drives.

    Parameters
    ----------
    params : NLGParams
        Model parameters used for design (scheduling table, LQR); ``theta_fp`` is ignored
        (the designs use the linear models, steering free or locked).
    c_min, c_max : float
        Damper range of the env's action mapping [N m s/rad].
    codec : ObservationCodec, optional
        The env's observation scaling; default the env's default for these ``params`` and
        ``c_max`` (``ObservationCodec(L=params.L, c_max=c_max)``).
    observation_mode : {"state", "sensor"}
        The env's observation mode.
    max_speed_kmh : float
        Highest speed the design tables cover [km/h] (the env's ``max_speed_kmh``).
    control_period_s : float
        Control period [s] (informational).
    mr_saturation : float
        The env's ``mr_saturation`` kappa [-], in [0, 20]: with kappa > 0 the action commands a
        coil current, and a law commands its C_Sh through the inverse of the damper's
        coefficient-current curve (its inverse model, as a semi-active MR controller does).
        0 (default): the action is linear in C_Sh.
    """

    params: NLGParams = field(default_factory=NLGParams)
    c_min: float = 0.0
    c_max: float = 200.0
    codec: ObservationCodec | None = None
    observation_mode: str = "state"
    max_speed_kmh: float = 400.0
    control_period_s: float = 2e-3
    mr_saturation: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.c_min) and math.isfinite(self.c_max) and 0.0 <= self.c_min < self.c_max):
            raise ValueError(f"damper range [c_min, c_max] = [{self.c_min}, {self.c_max}] N m s/rad must satisfy "
                             "0 <= c_min < c_max")
        if self.observation_mode not in ("state", "sensor"):
            raise ValueError(f"observation_mode = {self.observation_mode!r} must be 'state' or 'sensor'")
        if not (math.isfinite(self.max_speed_kmh) and self.max_speed_kmh > 0):
            raise ValueError(f"max_speed_kmh = {self.max_speed_kmh!r} must be > 0")
        if not (math.isfinite(self.mr_saturation) and 0.0 <= self.mr_saturation <= 20.0):
            raise ValueError(f"mr_saturation = {self.mr_saturation!r} must be in [0, 20]")
        if self.codec is None:
            object.__setattr__(self, "codec", ObservationCodec(L=self.params.L, c_max=self.c_max))

    @property
    def obs_codec(self) -> ObservationCodec:
        """The observation codec (never None)."""
        assert self.codec is not None
        return self.codec

    @classmethod
    def from_env(cls, env: Any) -> ControllerConfig:
        """Read the configuration of a single env, a vector env or the batched core.

        Works on anything exposing the documented views ``codec``, ``c_min``, ``c_max``
        (``env.unwrapped`` is used when present), with the base parameters taken from the
        batched core when there is one.
        """
        if isinstance(env, ControllerConfig):
            return env
        u = getattr(env, "unwrapped", env)
        core = getattr(u, "core", u)
        try:
            codec = u.codec
            c_min = float(u.c_min)
            c_max = float(u.c_max)
        except AttributeError:
            raise TypeError(f"cannot read codec / c_min / c_max from {env!r}: pass an NLGShimmy env, its vector "
                            "env or a ControllerConfig") from None
        params = getattr(core, "base_params", None)
        if not isinstance(params, NLGParams):
            params = getattr(u, "params", None)
        if not isinstance(params, NLGParams):
            params = NLGParams()
        return cls(
            params=params,
            c_min=c_min,
            c_max=c_max,
            codec=codec,
            observation_mode=str(getattr(u, "observation_mode", "state")),
            max_speed_kmh=float(getattr(core, "max_speed_kmh", 400.0)),
            control_period_s=float(getattr(u, "control_period_s", 2e-3)),
            mr_saturation=float(getattr(getattr(u, "config", None), "mr_saturation", 0.0)),
        )


class Controller:
    """Base class of the damper laws: decode the observation, compute C_Sh, encode the action.

    Subclasses implement :meth:`damping` (physical values in, C_Sh [N m s/rad] out) and set
    ``kind`` and ``measures``.  ``predict`` has the signature of an SB3 model's.

    Attributes
    ----------
    config : ControllerConfig
    kind : str
        Spec keyword of the law.
    measures : tuple of str
        Observation channels the law reads (names of the codec's decoded values).
    supports_batch : bool
        ``predict`` is vectorised over a batch of observations (True for every law here).
    """

    kind: ClassVar[str] = "base"
    measures: ClassVar[tuple[str, ...]] = ()
    supports_batch: ClassVar[bool] = True

    def __init__(self, config: ControllerConfig | None = None) -> None:
        self.config = ControllerConfig() if config is None else config
        missing = set(self.measures) - set(self._available())
        if missing:
            raise ValueError(f"controller {self.kind!r} needs {sorted(missing)}, which observation mode "
                             f"{self.config.observation_mode!r} does not provide")

    def _available(self) -> tuple[str, ...]:
        return OBS_NAMES[self.config.observation_mode]

    # ------------------------------------------------------------------ law
    def damping(self, phys: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        """Commanded C_Sh [N m s/rad] for decoded observations ``phys`` (arrays of shape (N,))."""
        raise NotImplementedError

    @property
    def spec(self) -> str:
        """Canonical spec string (all parameters), accepted by :func:`make_controller`."""
        return self.kind

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.spec!r})"

    # ------------------------------------------------------------------ SB3-style interface
    def decode(self, obs: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """The physical values this law measures (SI), decoded from observations (N, n_obs).

        Only the channels in ``measures`` are decoded (the env's documented scaling,
        :class:`~shimmy_env.envs.observation.ObservationCodec`); ``V`` is always included.
        Channels are found by name in the mode's
        :data:`~shimmy_env.envs.layout.OBS_CHANNELS`, so a channel appended to the layout
        (the observation-channel recipe) leaves every law reading the same values.
        """
        mode = self.config.observation_mode
        channels = OBS_CHANNELS[mode]
        if obs.shape[-1] != len(channels):
            names = OBS_NAMES[mode]
            raise ValueError(f"observation has {obs.shape[-1]} entries; observation mode "
                             f"{mode!r} has {len(names)} ({', '.join(names)})")
        codec = self.config.obs_codec
        col = {c.name: j for j, c in enumerate(channels)}  # channels by name (envs/layout.py)
        out: dict[str, NDArray[np.float64]] = {"V": obs[:, col["V"]] * codec.V_ref}
        logs = tuple(c.name for c in channels if c.kind == LOG and c.name in self.measures)
        if logs:
            phys = codec.decode_log(obs[:, [col[n] for n in logs]], logs)
            for i, n in enumerate(logs):
                out[n] = phys[:, i]
        if "C_Sh" in self.measures:
            out["C_Sh"] = obs[:, col["C_Sh"]] * codec.c_max
        return out

    def c_sh(self, obs: ArrayLike) -> NDArray[np.float64]:
        """Commanded C_Sh [N m s/rad] for a batch of observations (N, n_obs), clipped to the range."""
        o = np.asarray(obs, dtype=np.float64)
        if o.ndim == 1:
            o = o[None]
        c = np.asarray(self.damping(self.decode(o)), dtype=np.float64)
        c = np.broadcast_to(c, (o.shape[0],))
        c = np.where(np.isnan(c), self.config.c_max, c)
        return np.clip(c, self.config.c_min, self.config.c_max)

    def action_from_c_sh(self, c_sh: ArrayLike) -> NDArray[np.float32]:
        """Action in [-1, 1] commanding ``c_sh`` [N m s/rad] (inverse of the env's affine map,
        and of the damper's coefficient-current curve when ``config.mr_saturation`` > 0)."""
        a = action_of_coefficient(c_sh, self.config.c_min, self.config.c_max, self.config.mr_saturation)
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def predict(
        self,
        observation: ArrayLike,
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], Any]:
        """Action(s) for one observation (n_obs,) -> (1,), or a batch (N, n_obs) -> (N, 1).

        ``state``, ``episode_start`` and ``deterministic`` exist for SB3 compatibility; every
        law here is memoryless and deterministic, and ``state`` is returned unchanged.
        """
        o = np.asarray(observation, dtype=np.float64)
        if o.ndim not in (1, 2):
            raise ValueError(f"observation must have shape (n_obs,) or (N, n_obs), got {o.shape}")
        a = self.action_from_c_sh(self.c_sh(o))[:, None]
        return (a[0] if o.ndim == 1 else a), state
