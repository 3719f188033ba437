"""Parameters: Table-1 values, the derived quantities, validation (docs/physics.md, section
"Reading of the paper: the parameters").

The expected numbers are computed here from the raw Table-1 entries (and checked against the
values quoted in docs/physics.md), not taken from ``NLGParams``.
"""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

from shimmy_env.physics import KMH, NLGParams

# Table 1 of the paper, as printed.
TABLE1 = {
    "m": 22.0,
    "I_cg": 0.198,
    "L": 0.075,
    "L_cg": 0.0675,
    "K_S": 542.83e3,
    "Omega": 3.0,
    "Cbar_S": 0.01,
    "Cbar_theta": 0.02,
    "C_Sh": 50.0,
    "K_Delta": 238.75e3,
    "C_Delta": 205.0,
    "theta_fp": 0.0,
}


def test_defaults_are_table1() -> None:
    p = NLGParams()
    for name, value in TABLE1.items():
        assert getattr(p, name) == value, name
    assert p.damping == "ratio"
    assert KMH == pytest.approx(1 / 3.6, rel=1e-15)


def test_derived_values_match_notes_section2() -> None:
    p = NLGParams()
    t = TABLE1
    # independent formulas (docs/physics.md, section "Reading of the paper: the parameters": damping-ratio reading)
    I = t["I_cg"] + t["m"] * t["L_cg"] ** 2  # noqa: E741
    w_s = math.sqrt(t["K_S"] / t["m"])
    K_th = I * (t["Omega"] * w_s) ** 2
    C_S = 2 * t["Cbar_S"] * t["m"] * w_s
    C_th = 2 * t["Cbar_theta"] * I * t["Omega"] * w_s
    # these formulas reproduce the values quoted in docs/physics.md (to their printed digits) ...
    assert I == pytest.approx(0.29824, abs=5e-6)
    assert w_s == pytest.approx(157.08, abs=5e-3)
    assert K_th == pytest.approx(66229, abs=0.5)
    assert C_S == pytest.approx(69.12, abs=5e-3)
    assert C_th == pytest.approx(5.62, abs=5e-3)
    # ... and the implementation agrees with them to round-off
    assert p.I == pytest.approx(I, rel=1e-14)
    assert p.omega_s == pytest.approx(w_s, rel=1e-14)
    assert p.omega_theta == pytest.approx(t["Omega"] * w_s, rel=1e-14)
    assert p.K_theta == pytest.approx(K_th, rel=1e-14)
    assert p.C_S == pytest.approx(C_S, rel=1e-14)
    assert p.C_theta == pytest.approx(C_th, rel=1e-14)
    d = p.derived()
    for key, val in {"I": I, "omega_s": w_s, "K_theta": K_th, "C_S": C_S, "C_theta": C_th}.items():
        assert d[key] == pytest.approx(val, rel=1e-14), key
    # 25.0 Hz strut frequency; dtau = 0.01 gives dt = 6.37e-5 s (the paper's "dt < 6.5e-5 s")
    assert w_s / (2 * math.pi) == pytest.approx(25.0, abs=0.01)
    assert p.dt_from_dtau(0.01) == pytest.approx(6.366e-5, rel=1e-3)
    # steering-free torsional frequency sqrt(K_Delta L^2 / I) / 2 pi = 10.68 Hz (paper)
    f_sf = math.sqrt(t["K_Delta"] * t["L"] ** 2 / I) / (2 * math.pi)
    assert f_sf == pytest.approx(10.68, abs=5e-3)
    assert p.f_steering_free_hz == pytest.approx(f_sf, rel=1e-14)


def test_literal_damping_reading() -> None:
    p = NLGParams(damping="literal")
    t = TABLE1
    w_s = math.sqrt(t["K_S"] / t["m"])
    assert p.C_S == pytest.approx(t["Cbar_S"] * t["m"] * w_s, rel=1e-14)  # 34.56 N s/m
    assert p.C_theta == pytest.approx(t["Cbar_theta"] * t["m"] * t["L"] ** 2 * w_s, rel=1e-14)  # 0.389
    assert p.C_S == pytest.approx(34.56, abs=5e-3)
    assert p.C_theta == pytest.approx(0.3888, abs=5e-4)
    # the reading changes only the two strut dampings
    q = NLGParams()
    assert (p.I, p.K_theta, p.omega_s) == (q.I, q.K_theta, q.omega_s)


# (field, bad value, range text that must appear)
STRICT = ["m", "I_cg", "L", "K_S", "K_Delta"]
NONNEG = ["L_cg", "Omega", "Cbar_S", "Cbar_theta", "C_Sh", "C_Delta", "theta_fp"]
GT0 = re.compile(r">\s*0")
GE0 = re.compile(r">=\s*0")


@pytest.mark.parametrize("name", STRICT)
@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_non_positive_mass_stiffness_rejected(name: str, bad: float) -> None:
    with pytest.raises(ValueError) as e:
        NLGParams(**{name: bad})  # type: ignore[arg-type]
    msg = str(e.value)
    assert name in msg
    assert GT0.search(msg) and not GE0.search(msg), msg


@pytest.mark.parametrize("name", NONNEG)
def test_negative_free_play_damping_rejected(name: str) -> None:
    with pytest.raises(ValueError) as e:
        NLGParams(**{name: -1e-3})  # type: ignore[arg-type]
    msg = str(e.value)
    assert name in msg
    assert GE0.search(msg), msg
    NLGParams(**{name: 0.0})  # type: ignore[arg-type]  # the boundary itself is allowed


@pytest.mark.parametrize("name", STRICT + NONNEG)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected_naming_field(name: str, bad: float) -> None:
    with pytest.raises(ValueError, match=name):
        NLGParams(**{name: bad})  # type: ignore[arg-type]


def test_non_finite_messages_state_the_valid_range() -> None:
    """The issue asks every invalid-value error, nan included, to name the field and the range."""
    missing = []
    for name in STRICT + NONNEG:
        for bad in (math.nan, math.inf):
            try:
                NLGParams(**{name: bad})  # type: ignore[arg-type]
            except ValueError as e:
                rng = GT0 if name in STRICT else GE0
                if not rng.search(str(e)):
                    missing.append(str(e))
            else:
                missing.append(f"{name}={bad}: no error")
    assert not missing, f"{len(missing)} messages lack the range, e.g. {missing[:3]}"


@pytest.mark.parametrize("bad", ["ratios", "Literal", "", "damping"])
def test_bad_damping_string_rejected(bad: str) -> None:
    with pytest.raises(ValueError) as e:
        NLGParams(damping=bad)  # type: ignore[arg-type]
    msg = str(e.value)
    assert "damping" in msg and "'ratio'" in msg and "'literal'" in msg
    assert repr(bad) in msg


def test_replace_revalidates_and_params_are_frozen() -> None:
    p = NLGParams(theta_fp=5e-4)
    with pytest.raises(ValueError, match="theta_fp"):
        dataclasses.replace(p, theta_fp=-1e-4)
    with pytest.raises(ValueError, match="K_S"):
        dataclasses.replace(p, K_S=0.0)
    with pytest.raises(ValueError, match="damping"):
        p.replace(damping="ratio ")
    q = dataclasses.replace(p, C_Sh=150.0)
    assert q.C_Sh == 150.0 and q.theta_fp == 5e-4 and p.C_Sh == 50.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.theta_fp = 1e-3  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.m = 1.0  # type: ignore[misc]
    assert p == NLGParams(theta_fp=5e-4)
    assert hash(p) == hash(NLGParams(theta_fp=5e-4))


def test_integer_inputs_become_floats() -> None:
    p = NLGParams(m=22, C_Sh=100)
    assert isinstance(p.m, float) and isinstance(p.C_Sh, float)
    assert p.C_Sh == 100.0
