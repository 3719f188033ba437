"""The continuation against the Newmark simulator (brute force), theta_fp = 5e-4, C_Sh = 50.

* fold speeds within 1 km/h: the small LCO exists 1 km/h below the upper fold and not 1 km/h
  above it (small IC); the large one 1 km/h above the lower fold and not 1 km/h below (large IC);
* stable-branch amplitudes equal the simulator's steady max |theta| within 0.5 %;
* the unstable orbit separates the basins: its section state times (1 -+ eps) goes to the
  small / the large LCO.

Runs near folds settle slowly, so they are 40 s long (all in one batched call each).
"""

from __future__ import annotations

import numpy as np
import pytest

from shimmy_env.physics import KMH, NLGParams
from shimmy_env.physics.lco import lco_diagram, orbit_on_branch
from shimmy_env.validation.brute import LARGE_IC, SMALL_IC, fold_checks, steady_amplitudes

FP = 5e-4
P = NLGParams(theta_fp=FP)


@pytest.fixture(scope="module")
def diagram():
    return lco_diagram(P, 50.0)


def test_fold_checks_brute_force(diagram) -> None:
    r = fold_checks(P, diagram=diagram)
    assert r["passed"], r["checks"]
    vu, vl = r["upper_fold_kmh"], r["lower_fold_kmh"]
    up, lo = r["brute_force_bracket_kmh"]["upper"], r["brute_force_bracket_kmh"]["lower"]
    # the simulator's last speed with the small LCO / first with the large one, 0.25 km/h grid
    assert abs(up[0] - vu) <= 1.0 and abs(lo[1] - vl) <= 1.0


def _stable_piece(diagram, v_kmh, big):
    for b in diagram.branches:
        if b.stable and b.speeds_kmh.min() <= v_kmh <= b.speeds_kmh.max():
            if big == (b.theta_amplitude_rel.max() > 50):
                return b
    raise AssertionError(f"no stable piece at {v_kmh} km/h")


def test_stable_amplitudes_match_the_simulator(diagram) -> None:
    small_v = [100.0, 130.0, 150.0, 170.0]
    large_v = [165.0, 200.0, 230.0]
    amp = steady_amplitudes(P, small_v + large_v, [SMALL_IC, LARGE_IC], t_end=40.0)
    for i, v in enumerate(small_v):
        o = orbit_on_branch(P, _stable_piece(diagram, v, False), v * KMH)
        assert amp[i, 0] == pytest.approx(o.theta_amplitude_rel, rel=5e-3), v
    for k, v in enumerate(large_v):
        o = orbit_on_branch(P, _stable_piece(diagram, v, True), v * KMH)
        assert amp[len(small_v) + k, 1] == pytest.approx(o.theta_amplitude_rel, rel=5e-3), v


def test_unstable_orbit_separates_the_basins(diagram) -> None:
    mid = next(b for b in diagram.branches if b.symmetric and not b.stable and b.speeds_kmh.min() > 150)
    eps = 0.03
    v = 170.0
    o = orbit_on_branch(P, mid, v * KMH)
    assert not o.stable
    x = o.x0 * FP
    amp = steady_amplitudes(P, [v], [1.0, 1.0], t_end=40.0,
                            initial_states=np.stack([(1 - eps) * x, (1 + eps) * x]))
    small = orbit_on_branch(P, _stable_piece(diagram, v, False), v * KMH).theta_amplitude_rel
    large = orbit_on_branch(P, _stable_piece(diagram, v, True), v * KMH).theta_amplitude_rel
    assert amp[0, 0] == pytest.approx(small, rel=5e-3)
    assert amp[0, 1] == pytest.approx(large, rel=5e-3)


def test_basin_map_around_the_folds(diagram) -> None:
    """V x IC-scale map: below the lower fold every IC ends small, above the upper fold large;
    in between both occur (small from the smallest IC, large from the largest)."""
    vl, vu = diagram.coexistence_kmh
    speeds = [vl - 2, vl - 1, vl + 1, 0.5 * (vl + vu), vu - 1, vu + 1, vu + 2]
    scales = [0.01, 0.1, 1.0, 5.0, 20.0]
    amp = steady_amplitudes(P, speeds, scales, t_end=60.0)
    thr = 1.46
    assert np.all(amp[:2] < thr) and np.all(amp[-2:] > thr)
    for i in (2, 3, 4):
        assert amp[i, 0] < thr < amp[i, -1]


@pytest.mark.slow
def test_simulator_dots_lie_on_the_stable_branches(diagram) -> None:
    """Every steady simulator amplitude on the CLI's dot grid (78..255 km/h, IC x 0.01 and x 20,
    40 s) lies within 0.5 % of a stable exact orbit at its speed.  (Below 78 km/h the attractor is
    a period-doubled asymmetric orbit, which is not continued; near the linear V_cr the transients
    are too slow for 40 s.)"""
    speeds = np.arange(78.0, 255.0 + 1e-9, 1.0)
    amp = steady_amplitudes(P, speeds, [SMALL_IC, LARGE_IC], t_end=40.0)
    for i, v in enumerate(speeds):
        exact = []
        for b in diagram.branches:
            if b.stable and b.speeds_kmh.min() <= v <= b.speeds_kmh.max():
                exact.append(orbit_on_branch(P, b, v * KMH).theta_amplitude_rel)
        for j in range(2):
            err = min(abs(amp[i, j] / a - 1.0) for a in exact)
            assert err < 5e-3, (v, j, amp[i, j], exact)


def test_the_brute_force_checks_moved_from_the_physics_to_the_validation() -> None:
    import shimmy_env.physics as ph
    import shimmy_env.validation as val

    assert val.fold_checks is fold_checks and val.steady_amplitudes is steady_amplitudes
    for name in ("fold_checks", "steady_amplitudes"):
        assert name not in ph.__all__
        moved = f"shimmy_env.physics.{name} has moved: use shimmy_env.validation.{name}"
        with pytest.raises(AttributeError, match=moved):
            getattr(ph, name)
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        ph.no_such_name  # noqa: B018
