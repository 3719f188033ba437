"""Controller specs: ``passive:50``, ``scheduled:margin=0.1``, ``onoff:threshold=2e-3,low=0,high=200``,
``ramp:deadband=0.01,saturation=0.04``, ``clipped:q=0.1``, ``clipped_kf:q=0.1``, a path to a saved
SB3 ``model.zip`` or a packaged policy name (``ppo_default``).

:func:`parse_spec` splits a spec, :func:`make_controller` builds the controller,
:data:`CONTROLLER_KINDS` lists the laws and :func:`valid_specs` the accepted forms.
"""

from __future__ import annotations

from typing import Any

from ..resources import POLICY_NAMES, is_name
from .base import Controller, ControllerConfig
from .laws import (
    ClippedOptimalController,
    OnOffController,
    PassiveController,
    RampController,
    ScheduledPassiveController,
)
from .mpc import MPCOracle
from .observer import ClippedKalmanController
from .sb3 import SB3Controller, model_card_of

__all__ = ["CONTROLLER_KINDS", "parse_spec", "make_controller", "valid_specs"]


#: Spec keyword -> (controller class, parameter names, parameter docs).
CONTROLLER_KINDS: dict[str, tuple[type[Controller], tuple[str, ...], str]] = {
    "passive": (PassiveController, ("c_sh",), "passive:C  (constant C_Sh [N m s/rad], e.g. passive:50)"),
    "scheduled": (ScheduledPassiveController, ("margin", "min_decay"),
                  "scheduled[:margin=0.1,min_decay=0]  (least C_Sh(V) with steering-free V_cr >= (1+margin) V)"),
    "onoff": (OnOffController, ("threshold", "low", "high", "speed_exponent", "ref_speed_kmh", "max_threshold"),
              "onoff[:threshold=2e-3,low=C_MIN,high=C_MAX,speed_exponent=0,ref_speed_kmh=150,max_threshold=inf]  "
              "(high when |theta'| > min(threshold * (ref_speed / V)^speed_exponent, max_threshold) [rad/s])"),
    "ramp": (RampController, ("deadband", "saturation", "low", "high", "speed_exponent", "ref_speed_kmh"),
             "ramp[:deadband=0.01,saturation=0.04,low=C_MIN,high=C_MAX,speed_exponent=0,ref_speed_kmh=150]  "
             "(C_Sh from low to high, linear in |theta'| between deadband and saturation [rad/s], both "
             "times min((ref_speed / V)^speed_exponent, 1))"),
    "clipped": (ClippedOptimalController, ("q",),
                "clipped[:q=0.1]  (clip(LQR moment / theta') on the in-gap model at the current speed)"),
    "clipped_kf": (ClippedKalmanController, ("q", "proc", "r_scale", "lead_s", "tau_s"),
                   "clipped_kf[:q=0.1,proc=1,r_scale=1,lead_s=0.008]  (clipped-optimal on a Kalman estimate "
                   "from the sensors; sensor mode)"),
    "mpc_oracle": (MPCOracle, ("horizon", "samples", "iterations", "replan", "block", "w_contact", "w_hub", "limit_g", "seed"), "mpc_oracle[:horizon=100,samples=128,iterations=2,replan=5,block=5,w_contact=10,w_hub=10,limit_g=0.15,seed=0]  (privileged CEM planner on copies of the env's true state; a reference, not a law)"),  # noqa: E501
}


def valid_specs() -> str:
    """Text listing every accepted controller spec (used in error messages and help)."""
    lines = [doc for _, _, doc in CONTROLLER_KINDS.values()]
    lines.append("PATH/model.zip  (a saved SB3 PPO/SAC/TD3 model with its model_card.json / vecnormalize.npz)")
    names = ", ".join(POLICY_NAMES) or "none installed"
    lines.append(f"NAME  (a packaged policy: {names})")
    return "\n  ".join(["valid controller specs:"] + lines)


def parse_spec(spec: str) -> tuple[str, dict[str, float]]:
    """Split a spec ``kind[:a=1,b=2]`` (or ``passive:50``) into (kind, parameters).

    A ``.zip`` path or a packaged policy name (:data:`shimmy_env.resources.POLICY_NAMES`)
    gives ``("sb3", {})``.

    Raises
    ------
    ValueError
        Unknown kind, unknown parameter, or a non-numeric value (the message lists the valid specs).
    """
    s = str(spec).strip()
    if s.lower().endswith(".zip") or (is_name(s) and s in POLICY_NAMES and s.lower() not in CONTROLLER_KINDS):
        return "sb3", {}
    kind, _, rest = s.partition(":")
    kind = kind.strip().lower()
    if kind not in CONTROLLER_KINDS:
        raise ValueError(f"unknown controller spec {spec!r}\n  " + valid_specs())
    names = CONTROLLER_KINDS[kind][1]
    params: dict[str, float] = {}
    if rest.strip():
        for i, item in enumerate(rest.split(",")):
            item = item.strip()
            if not item:
                continue
            key, eq, val = item.partition("=")
            if not eq:  # positional (passive:50)
                if i >= len(names):
                    raise ValueError(f"controller spec {spec!r}: too many positional values\n  " + valid_specs())
                key, val = names[i], key
            key = key.strip().lower()
            if key not in names:
                raise ValueError(f"controller spec {spec!r}: {kind!r} has no parameter {key!r} "
                                 f"(parameters: {', '.join(names)})\n  " + valid_specs())
            try:
                params[key] = float(val)
            except ValueError:
                raise ValueError(f"controller spec {spec!r}: {key} = {val!r} is not a number") from None
    if kind == "passive" and "c_sh" not in params:
        raise ValueError(f"controller spec {spec!r}: passive needs a value, e.g. passive:50\n  " + valid_specs())
    return kind, params


def make_controller(spec: str, env_or_config: Any = None) -> Controller | SB3Controller:
    """Build a controller from a spec string.

    Parameters
    ----------
    spec : str
        ``passive:50`` (or ``passive:c_sh=50``), ``scheduled`` / ``scheduled:margin=0.1``,
        ``onoff:threshold=2e-3,low=0,high=200``, ``clipped`` / ``clipped:q=0.1``, or a path
        ending in ``.zip`` (a saved SB3 model) or a packaged policy name (``ppo_default``).
    env_or_config : env, vector env, ControllerConfig or None
        Where the controller reads the damper range, observation codec and model
        parameters (:meth:`ControllerConfig.from_env`); None: the env defaults.

    Raises
    ------
    ValueError
        On an unknown spec (the message lists the valid kinds) or invalid parameters.
    """
    kind, params = parse_spec(spec)
    if kind == "sb3":
        return _sb3_controller(spec)
    config = ControllerConfig() if env_or_config is None else ControllerConfig.from_env(env_or_config)
    cls = CONTROLLER_KINDS[kind][0]
    return cls(**params, config=config)  # type: ignore[call-arg]


def _sb3_controller(spec: str) -> SB3Controller:
    """A saved model; for a residual policy (a card with ``residual``) with its base law, built
    for the card's training env (:func:`shimmy_env.control.residual.law_config`)."""
    card = model_card_of(spec)
    if card is None or card.residual is None:
        return SB3Controller(spec)
    from .residual import law_config

    base = card.residual.controller
    if parse_spec(base)[0] == "sb3":
        raise ValueError(f"{spec}: the model card's residual law {base!r} must be a law of the registry, not a model")
    law = make_controller(base, law_config(card.env_id, card.env_kwargs))
    assert isinstance(law, Controller)
    return SB3Controller(spec, residual_law=law)
