"""Shimmy-damper controllers for ``NLGShimmy-v0``: passive, gain-scheduled and semi-active laws,
and saved Stable-Baselines3 policies, all behind an SB3-style ``predict``.

==================  ===========================================================================
module              contents
==================  ===========================================================================
``base``            :class:`PolicyLike` protocol, :class:`ControllerConfig`, :class:`Controller`
``laws``            passive, scheduled, on-off, rate-ramp and clipped-optimal laws
``design``          design tables on the physics' linear model (critical speeds, schedule, LQR)
``model_card``      ``model_card.json`` and ``vecnormalize.npz`` of a saved policy (no pickle)
``sb3``             :class:`SB3Controller`, the pickle-free SB3 policy loader
``registry``        spec strings: :func:`parse_spec`, :func:`make_controller`
==================  ===========================================================================

Build one from a spec string with :func:`make_controller` (``"passive:50"``,
``"scheduled:margin=0.1"``, ``"onoff:threshold=2e-3,low=0,high=200"``,
``"ramp:deadband=0.01,saturation=0.04"``, ``"clipped:q=0.1"``, a
path to a saved SB3 ``model.zip``, or a packaged policy name such as ``"ppo_default"``).

Units: C_Sh [N m s/rad], V [m/s] (specs and tables also in km/h where named), swivel rate
[rad/s], damper moment [N m].
"""

from __future__ import annotations

from .base import Controller, ControllerConfig, PolicyLike
from .design import growth_rate_table, lqr_gain_table, speed_schedule_table, steering_free_critical_speed_table
from .laws import (
    ClippedOptimalController,
    OnOffController,
    PassiveController,
    RampController,
    ScheduledPassiveController,
)
from .model_card import (
    MODEL_CARD_FILE,
    MODEL_CARD_FORMAT,
    NORMALIZATION_FILE,
    ModelCard,
    ModelCardError,
    NormalizationSpec,
    NormalizationStats,
)
from .observer import ClippedKalmanController
from .registry import CONTROLLER_KINDS, make_controller, parse_spec, valid_specs
from .sb3 import SB3_ALGOS, SB3Controller, detect_algo

__all__ = [
    # the names of the former shimmy_env.controllers
    "PolicyLike",
    "ControllerConfig",
    "Controller",
    "PassiveController",
    "ScheduledPassiveController",
    "OnOffController",
    "RampController",
    "ClippedOptimalController",
    "ClippedKalmanController",
    "SB3Controller",
    "CONTROLLER_KINDS",
    "make_controller",
    "parse_spec",
    "steering_free_critical_speed_table",
    # new
    "valid_specs",
    "growth_rate_table",
    "speed_schedule_table",
    "lqr_gain_table",
    "SB3_ALGOS",
    "detect_algo",
    "MODEL_CARD_FORMAT",
    "MODEL_CARD_FILE",
    "NORMALIZATION_FILE",
    "ModelCard",
    "ModelCardError",
    "NormalizationSpec",
    "NormalizationStats",
]
