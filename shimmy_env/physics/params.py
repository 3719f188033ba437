"""Physical parameters of the 3-DOF nose-wheel landing-gear (NLG) model.

The baseline is Table 1 of the paper (*Lateral Response of Nonlinear Nose-Wheel Landing Gear
Models with Torsional Free Play*), read the way that reproduces the paper's own results
(docs/physics.md, section "Reading of the paper: the parameters"):

* ``I`` is the moment of inertia about the swivel axis, ``I = I_cg + m L_cg**2``
  (the paper's steering-free torsional frequency, 10.68 Hz = sqrt(K_Delta L^2 / I) / 2 pi,
  needs it).
* ``K_theta = I (Omega omega_s)**2`` with ``omega_s = sqrt(K_S / m)``.
* The nondimensional strut dampings are damping *ratios* (``damping="ratio"``, default):
  ``C_S = 2 Cbar_S m omega_s`` and ``C_theta = 2 Cbar_theta I omega_theta``.
  ``damping="literal"`` applies the normalisation printed in eq. (6) instead,
  ``C_S = Cbar_S m omega_s`` and ``C_theta = Cbar_theta m L**2 omega_s``; it gives linear
  critical speeds of about 235 / 56.6 km/h, which contradict the paper's 265 / 65 km/h.

Every field is in SI units.  Parameters are frozen: vary them with
:func:`dataclasses.replace`, which re-runs the validation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["NLGParams", "DampingReading", "PRESETS", "preset", "KMH", "KMH_PER_MPS"]

DampingReading = Literal["ratio", "literal"]

#: One m/s in km/h: ``speed_kmh = V * KMH_PER_MPS``.  The package's one literal of the unit
#: conversion.  m/s -> km/h multiplies by it rather than dividing by :data:`KMH`: ``V / KMH``
#: and ``V * 3.6`` differ in the last bit for some speeds, and the env's ``info["speed_kmh"]``,
#: the sweep rows and the evaluation CSVs have always been ``V * 3.6``.
KMH_PER_MPS: float = 3.6
#: One km/h in m/s: ``V = 150 * KMH`` (the same double as ``1.0 / 3.6``).
KMH: float = 1.0 / KMH_PER_MPS


def _unit(unit: str, symbol: str, doc: str) -> dict[str, str]:
    return {"unit": unit, "symbol": symbol, "doc": doc}


@dataclass(frozen=True)
class NLGParams:
    """Parameters of the NLG free-play shimmy model (paper Table 1), SI units.

    Parameters
    ----------
    m : float
        Mass of the wheel-strut assembly [kg]. Must be > 0.
    I_cg : float
        Moment of inertia of the wheel-strut assembly about its centre of gravity
        (vertical axis) [kg m^2]. Must be > 0.
    L : float
        Caster (trail): distance of the wheel axle from the swivel axis [m]. Must be > 0.
    L_cg : float
        Distance of the centre of gravity from the swivel axis [m]. Must be >= 0.
    K_S : float
        Lateral bending stiffness of the strut [N/m]. Must be > 0.
    Omega : float
        Ratio of torsional to lateral-bending frequency, omega_theta / omega_s [-]. >= 0.
    Cbar_S : float
        Nondimensional lateral strut damping [-] (see ``damping``). >= 0.
    Cbar_theta : float
        Nondimensional torsional strut damping [-] (see ``damping``). >= 0.
    C_Sh : float
        Shimmy-damper coefficient (dimensional, as in the paper) [N m s/rad]. >= 0.
    K_Delta : float
        Tire lateral stiffness [N/m]. Must be > 0.
    C_Delta : float
        Tire lateral damping [N s/m]. >= 0.
    theta_fp : float
        Torsional free play (half-width of the dead zone) [rad]. >= 0; 0 is the linear model.
    damping : {"ratio", "literal"}
        How ``Cbar_S`` and ``Cbar_theta`` are read: as damping ratios (default,
        reproduces the paper's numbers) or with the literal eq.-6 normalisation.
    """

    m: float = field(default=22.0, metadata=_unit("kg", "m", "wheel-strut mass"))
    I_cg: float = field(default=0.198, metadata=_unit("kg m^2", "I_cg", "inertia about the c.g."))
    L: float = field(default=0.075, metadata=_unit("m", "L", "caster length (axle to swivel axis)"))
    L_cg: float = field(default=0.0675, metadata=_unit("m", "L_cg", "c.g. to swivel axis"))
    K_S: float = field(default=542.83e3, metadata=_unit("N/m", "K_S", "strut lateral stiffness"))
    Omega: float = field(default=3.0, metadata=_unit("-", "Omega", "omega_theta / omega_s"))
    Cbar_S: float = field(default=0.01, metadata=_unit("-", "C̄_S", "lateral strut damping"))
    Cbar_theta: float = field(
        default=0.02, metadata=_unit("-", "C̄_θ", "torsional strut damping")
    )
    C_Sh: float = field(default=50.0, metadata=_unit("N m s/rad", "C_Sh", "shimmy damper"))
    K_Delta: float = field(default=238.75e3, metadata=_unit("N/m", "K_Δ", "tire lateral stiffness"))
    C_Delta: float = field(default=205.0, metadata=_unit("N s/m", "C_Δ", "tire lateral damping"))
    theta_fp: float = field(default=0.0, metadata=_unit("rad", "θ_fp", "torsional free play"))
    damping: DampingReading = field(
        default="ratio", metadata=_unit("-", "-", "reading of C̄_S, C̄_θ: 'ratio' or 'literal'")
    )

    # (lower bound, strict?) for every float field; the physical ranges are in _RANGES.
    _BOUNDS = {
        "m": (0.0, True),
        "I_cg": (0.0, True),
        "L": (0.0, True),
        "L_cg": (0.0, False),
        "K_S": (0.0, True),
        "Omega": (0.0, False),
        "Cbar_S": (0.0, False),
        "Cbar_theta": (0.0, False),
        "C_Sh": (0.0, False),
        "K_Delta": (0.0, True),
        "C_Delta": (0.0, False),
        "theta_fp": (0.0, False),
    }

    # physical range [min, max] of every float field (a gear from a model aircraft to a jumbo,
    # with room): the derived quantities and the integrator's step stay finite inside it.
    _RANGES = {
        "m": (1e-3, 1e5),
        "I_cg": (1e-6, 1e4),
        "L": (1e-4, 10.0),
        "L_cg": (0.0, 10.0),
        "K_S": (1.0, 1e10),
        "Omega": (0.0, 100.0),
        "Cbar_S": (0.0, 100.0),
        "Cbar_theta": (0.0, 100.0),
        "C_Sh": (0.0, 1e7),
        "K_Delta": (1.0, 1e10),
        "C_Delta": (0.0, 1e8),
        "theta_fp": (0.0, 1.0),
    }

    def __post_init__(self) -> None:
        for name, (low, strict) in self._BOUNDS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise TypeError(f"NLGParams.{name} must be a real number, got {value!r}")
            value = float(value)
            object.__setattr__(self, name, value)
            if not math.isfinite(value) or (strict and value <= low) or (not strict and value < low):
                rng = f"> {low:g}" if strict else f">= {low:g}"
                raise ValueError(
                    f"NLGParams.{name} = {value!r} {self.unit(name)} is out of range: "
                    f"must be finite and {rng}"
                )
            lo_r, hi_r = self._RANGES[name]
            if not lo_r <= value <= hi_r:
                raise ValueError(
                    f"NLGParams.{name} = {value!r} {self.unit(name)} is out of range: "
                    f"must be in [{lo_r:g}, {hi_r:g}]"
                )
        if self.damping not in ("ratio", "literal"):
            raise ValueError(
                f"NLGParams.damping = {self.damping!r} is invalid: must be 'ratio' or 'literal'"
            )
        bad = [k for k, v in self.derived().items() if not math.isfinite(v)]
        if bad:
            raise ValueError(f"NLGParams: derived {bad[0]} = {self.derived()[bad[0]]!r} is not finite")

    # ------------------------------------------------------------------ derived
    @property
    def I(self) -> float:  # noqa: E743 - the paper's symbol
        """Moment of inertia about the swivel axis, I_cg + m L_cg^2 [kg m^2]."""
        return self.I_cg + self.m * self.L_cg**2

    @property
    def omega_s(self) -> float:
        """Uncoupled strut lateral-bending frequency sqrt(K_S/m) [rad/s]."""
        return math.sqrt(self.K_S / self.m)

    @property
    def omega_theta(self) -> float:
        """Uncoupled torsional frequency Omega omega_s [rad/s]."""
        return self.Omega * self.omega_s

    @property
    def K_theta(self) -> float:
        """Torsional (steering) stiffness outside the free play, I omega_theta^2 [N m/rad]."""
        return self.I * self.omega_theta**2

    @property
    def C_S(self) -> float:
        """Dimensional lateral strut damping [N s/m]."""
        if self.damping == "ratio":
            return 2.0 * self.Cbar_S * self.m * self.omega_s
        return self.Cbar_S * self.m * self.omega_s

    @property
    def C_theta(self) -> float:
        """Dimensional torsional structural damping [N m s/rad]."""
        if self.damping == "ratio":
            return 2.0 * self.Cbar_theta * self.I * self.omega_theta
        return self.Cbar_theta * self.m * self.L**2 * self.omega_s

    @property
    def f_steering_free_hz(self) -> float:
        """Torsional frequency with the steering free, sqrt(K_Delta L^2 / I) / 2 pi [Hz]."""
        return math.sqrt(self.K_Delta * self.L**2 / self.I) / (2.0 * math.pi)

    def dt_from_dtau(self, dtau: float) -> float:
        """Dimensional time step for a nondimensional step ``dtau`` (tau = omega_s t) [s]."""
        return dtau / self.omega_s

    # ------------------------------------------------------------------ helpers
    def replace(self, **changes: Any) -> NLGParams:
        """Return a copy with ``changes`` applied (validated), like :func:`dataclasses.replace`."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def unit(cls, name: str) -> str:
        """SI unit of field ``name``."""
        for f in dataclasses.fields(cls):
            if f.name == name:
                return str(f.metadata.get("unit", ""))
        raise KeyError(name)

    @classmethod
    def field_table(cls) -> list[tuple[str, str, str, str, Any]]:
        """Rows ``(code name, paper symbol, unit, description, default)`` of every field."""
        rows = []
        for f in dataclasses.fields(cls):
            md = f.metadata
            rows.append((f.name, md.get("symbol", ""), md.get("unit", ""), md.get("doc", ""), f.default))
        return rows

    @classmethod
    def markdown_table(cls) -> str:
        """The parameter table of the README (generated from the fields; a test keeps them equal)."""
        base = cls()
        lines = ["| field | paper symbol | unit | baseline | meaning |", "|---|---|---|---|---|"]
        for name, sym, unit, doc, default in cls.field_table():
            lines.append(f"| `{name}` | {sym} | {unit} | {default:g} | {doc} |" if isinstance(default, float)
                         else f"| `{name}` | {sym} | {unit} | `{default}` | {doc} |")
        lines.append("")
        lines.append("| derived | value | unit |")
        lines.append("|---|---|---|")
        units = {"I": "kg m^2", "omega_s": "rad/s", "omega_theta": "rad/s", "K_theta": "N m/rad",
                 "C_S": "N s/m", "C_theta": "N m s/rad"}
        for k, v in base.derived().items():
            lines.append(f"| `{k}` | {v:.6g} | {units[k]} |")
        return "\n".join(lines)

    def derived(self) -> dict[str, float]:
        """The derived quantities in SI units, keyed by code name."""
        return {
            "I": self.I,
            "omega_s": self.omega_s,
            "omega_theta": self.omega_theta,
            "K_theta": self.K_theta,
            "C_S": self.C_S,
            "C_theta": self.C_theta,
        }

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of the fields (JSON/YAML friendly)."""
        return dataclasses.asdict(self)


#: Named parameter sets.  ``baseline`` is Table 1; the others vary one thing a user
#: commonly asks about.
PRESETS: dict[str, NLGParams] = {
    "baseline": NLGParams(),
    "paper_free_play": NLGParams(theta_fp=5e-4),
    "worn": NLGParams(theta_fp=5e-3),
    "literal_damping": NLGParams(damping="literal"),
}


def preset(name: str) -> NLGParams:
    """Return the named parameter preset (see :data:`PRESETS`)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(
            f"unknown parameter preset {name!r}: choose one of {sorted(PRESETS)}"
        ) from None
