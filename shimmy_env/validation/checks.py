"""The paper's checks: :func:`run_validation` (eigenvalue and time-domain comparisons with
the paper and the reference implementation, and the paper-style figures)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..physics import (
    DEFAULT_DTAU,
    G0,
    KMH,
    STATE_INDEX,
    NLGParams,
    critical_speed,
    eigen_analysis,
    paper_initial_state,
    simulate,
    simulate_batch,
    sweep,
)
from .brute import fold_checks
from .report import Check, ValidationReport

__all__ = [
    "run_validation",
    "FIG7_FREE_PLAYS",
    "FIG9_C_SH",
    "LARGE_LCO_RATIO",
    "MAP_FREE_PLAYS",
    "PAPER_SPEEDS_KMH",
    "REF_VCR_FREE",
    "REF_VCR_LINEAR",
]

#: The paper's speed grid, 10-350 km/h in steps of 5 [km/h].
PAPER_SPEEDS_KMH: NDArray[np.float64] = np.arange(10.0, 350.0 + 1e-9, 5.0)
#: Free plays of paper Fig. 7 [rad].
FIG7_FREE_PLAYS: tuple[float, ...] = (5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
#: Free plays of the stability map (Fig. 7's plus the top of the paper's range) [rad].
MAP_FREE_PLAYS: tuple[float, ...] = (5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 3e-2)
#: Shimmy-damper values of paper Fig. 9 [N m s/rad].
FIG9_C_SH: tuple[float, ...] = (50.0, 100.0, 150.0, 200.0)
#: Reference linear / steering-free critical speeds (docs/physics.md, section "Critical speeds") [km/h].
REF_VCR_LINEAR = {50.0: 266.65, 100.0: 288.21, 150.0: 318.30, 200.0: 355.87}
REF_VCR_FREE = {50.0: 63.31, 100.0: 134.64, 150.0: 224.58, 200.0: 337.37}
#: Limit-cycle amplitude above which a limit cycle counts as "large" [theta / theta_fp].
LARGE_LCO_RATIO = 1.5
#: State bounds for runs whose growth rate is wanted beyond the physical range [rad], [m].
_BIG = 1e200


# ---------------------------------------------------------------------- helpers
def _fmt(x: float, nd: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return str(x)
    return f"{x:.{nd}f}"


def _within(x: float, target: float, tol: float) -> bool:
    return bool(math.isfinite(x) and abs(x - target) <= tol)


def _zeta_eff(rate: NDArray[np.float64], freq: NDArray[np.float64]) -> NDArray[np.float64]:
    """Effective damping -sigma / (2 pi f) [-]; nan where f < 1 Hz or sigma is not finite."""
    rate = np.asarray(rate, dtype=float)
    freq = np.asarray(freq, dtype=float)
    ok = np.isfinite(rate) & np.isfinite(freq) & (freq >= 1.0)
    out = np.full(rate.shape, np.nan)
    out[ok] = -rate[ok] / (2.0 * math.pi * freq[ok])
    return out


def _oscillatory_modes(
    params: NLGParams, V_mps: float, steering_free: bool = False
) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
    """Oscillatory eigenvalues (Im > 0) sorted by frequency, and their damping ratios."""
    m = eigen_analysis(params, V_mps, steering_free=steering_free)
    sel = m.eigenvalues.imag > 1e-9
    lam = m.eigenvalues[sel]
    z = m.damping_ratio[sel]
    order = np.argsort(lam.imag)
    return lam[order], z[order]


def _zone(speeds: NDArray[np.float64], mask: NDArray[np.bool_]) -> tuple[float, float]:
    """First and last speed of the first contiguous run of ``mask`` (nan if none)."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return math.nan, math.nan
    start = idx[0]
    end = start
    while end + 1 < mask.size and mask[end + 1]:
        end += 1
    return float(speeds[start]), float(speeds[end])


def _fold_checks(params: NLGParams, c_sh: float = 50.0) -> list[Check]:
    """The continuation's two folds at ``c_sh`` against brute-force simulation
    (:func:`shimmy_env.validation.brute.fold_checks`: 40 s runs, 0.25 km/h bracket scan, +-1 km/h
    existence runs)."""
    fc = fold_checks(params, C_Sh=c_sh, theta_fp=params.theta_fp)
    fp = f"{params.theta_fp:.0e}".replace("e-0", "e-")
    g = f"Limit cycles: continuation folds vs brute-force simulation (C_Sh = {c_sh:g}, θ_fp = {fp} rad)"
    out = []
    specs = (  # (id, fold key, bracket key, check below, check above, what, paper, reference)
        ("lco_upper_fold_50", "upper_fold_kmh", "upper", "small_below_upper_fold", "small_gone_above_upper_fold",
         "upper fold (the small LCO ends: jump to the large one), small IC", "175 (\"divergence\")", "179–180 (jump)"),
        ("lco_lower_fold_50", "lower_fold_kmh", "lower", "large_gone_below_lower_fold", "large_above_lower_fold",
         "lower fold (the large LCO ends), large IC", "-", "158 (coexistence 158–178)"),
    )
    bad = math.nan
    for cid, key, bkey, below, above, what, paper, ref in specs:
        v = float(fc.get(key, bad))
        b0, b1 = (fc.get("brute_force_bracket_kmh", {}).get(bkey) or [bad, bad])
        lo_c, hi_c = fc.get("checks", {}).get(below, {}), fc.get("checks", {}).get(above, {})
        near = bool(math.isfinite(v) and math.isfinite(b0) and math.isfinite(b1)
                    and max(abs(b0 - v), abs(b1 - v)) <= 1.0)
        ok = bool(near and lo_c.get("passed") and hi_c.get("passed"))
        out.append(Check(
            cid, g, f"{what}: continuation vs brute-force bracket [km/h]", paper, ref,
            f"{_fmt(v, 2)}; brute force {_fmt(b0, 2)}–{_fmt(b1, 2)}; θ/θ_fp {lo_c.get('amplitude_rel', bad):.2f} "
            f"at −1 km/h, {hi_c.get('amplitude_rel', bad):.2f} at +1 km/h",
            "bracket (0.25 km/h scan, 40 s runs) within 1 km/h of the fold; the LCO changes at fold ± 1 km/h",
            ok, v, "" if cid != "lco_upper_fold_50" else
            "folds from shimmy_env.physics.lco_diagram (exact shooting + continuation); the brute-force bracket "
            "is the last / first speed of the 0.25 km/h scan with the small / large limit cycle"))
    return out


# ---------------------------------------------------------------------- the run
def run_validation(
    out_dir: str | Path | None = None,
    *,
    figures: bool = True,
    t_end: float = 20.0,
    dtau: float = DEFAULT_DTAU,
    log: Callable[[str], None] | None = None,
) -> ValidationReport:
    """Run every paper check and (optionally) write the figures.

    Parameters
    ----------
    out_dir : str or Path, optional
        Directory of the figures (and nothing else; see :func:`write_report`).  Required
        when ``figures`` is true.
    figures : bool
        Draw the figures (paper Figs. 2-9 analogues).
    t_end : float
        Simulated time of every time-domain run [s] (the slow transients near the zone
        edges need ~20 s: docs/physics.md, section "Slow transients near the zone edges").
    dtau : float
        Nondimensional integration step (the paper's 0.01).
    log : callable, optional
        Receives one progress line per step.

    Returns
    -------
    ValidationReport
    """
    if figures and out_dir is None:
        raise ValueError("out_dir is required when figures=True")
    say = log or (lambda s: None)
    out = Path(out_dir) if out_dir is not None else None
    t_start = time.perf_counter()
    rep = ValidationReport()
    checks = rep.checks
    p0 = NLGParams()  # Table 1, linear (theta_fp = 0), C_Sh = 50
    fp0 = 5e-4
    pf = p0.replace(theta_fp=fp0)
    V_grid = PAPER_SPEEDS_KMH
    rep.settings = {
        "t_end_s": t_end, "dtau": dtau, "dt_s": p0.dt_from_dtau(dtau),
        "speeds_kmh": f"{V_grid[0]:g}:{V_grid[-1]:g}:5", "initial_state": "paper",
        "steady_window_s": 1.0, "params": p0.to_dict(),
    }
    n_steps = 7
    step_no = 0

    def step(name: str) -> Callable[[], None]:
        nonlocal step_no
        step_no += 1
        say(f"[{step_no}/{n_steps}] {name} ...")
        t0 = time.perf_counter()

        def done() -> None:
            dt = time.perf_counter() - t0
            rep.timings_s[name] = round(dt, 3)
            say(f"      done in {dt:.2f} s")
        return done

    # ------------------------------------------------------------------ 1. eigenvalues
    done = step("linear stability (eigenvalues)")
    g = "Linear stability (eigenvalues)"
    vcr = {c: critical_speed(p0, C_Sh=c) for c in FIG9_C_SH}
    vsf = {c: critical_speed(p0, C_Sh=c, steering_free=True) for c in FIG9_C_SH}
    v50 = vcr[50.0].speed_kmh
    checks.append(Check(
        "vcr_linear_50", g, "linear critical speed, C_Sh = 50 [km/h]",
        "265 (260 decays, 270 grows)", "266.65", _fmt(v50, 2),
        "|ours − 266.65| ≤ 0.02 and 260 < ours < 270",
        _within(v50, 266.65, 0.02) and 260.0 < v50 < 270.0, v50))
    for c in (100.0, 150.0, 200.0):
        v = vcr[c].speed_kmh
        checks.append(Check(
            f"vcr_linear_{c:g}", g, f"linear critical speed, C_Sh = {c:g} [km/h]", "-",
            f"{REF_VCR_LINEAR[c]:.2f}", _fmt(v, 2), f"|ours − {REF_VCR_LINEAR[c]:.2f}| ≤ 0.02",
            _within(v, REF_VCR_LINEAR[c], 0.02), v))
    v = vsf[50.0].speed_kmh
    checks.append(Check(
        "vcr_free_50", g, "steering-free critical speed (K_θ = 0), C_Sh = 50 [km/h]",
        "65 (lower edge of the LCO zone, 5 km/h grid)", "63.31", _fmt(v, 2),
        "|ours − 63.31| ≤ 0.02 and 60 < ours ≤ 65", _within(v, 63.31, 0.02) and 60.0 < v <= 65.0, v))
    for c in (100.0, 150.0, 200.0):
        v = vsf[c].speed_kmh
        checks.append(Check(
            f"vcr_free_{c:g}", g, f"steering-free critical speed, C_Sh = {c:g} [km/h]", "-",
            f"{REF_VCR_FREE[c]:.2f}", _fmt(v, 2), f"|ours − {REF_VCR_FREE[c]:.2f}| ≤ 0.02",
            _within(v, REF_VCR_FREE[c], 0.02), v))
    pl = p0.replace(damping="literal")
    vl = critical_speed(pl).speed_kmh
    vlf = critical_speed(pl, steering_free=True).speed_kmh
    checks.append(Check(
        "vcr_literal", g, "literal eq.-6 damping: linear critical speed [km/h]",
        "265 (contradicts the literal reading)", "≈ 235", _fmt(vl, 2), "|ours − 235| ≤ 0.5",
        _within(vl, 235.0, 0.5), vl, "documented switch --damping literal; the default is the ratio reading"))
    checks.append(Check(
        "vcr_literal_free", g, "literal eq.-6 damping: steering-free critical speed [km/h]",
        "65 (contradicts the literal reading)", "≈ 56.6", _fmt(vlf, 2), "|ours − 56.6| ≤ 0.1",
        _within(vlf, 56.6, 0.1), vlf))
    f_sf = p0.f_steering_free_hz
    checks.append(Check(
        "f_steering_free", g, "steering-free torsional frequency √(K_Δ L²/I)/2π [Hz]", "10.68", "10.68",
        _fmt(f_sf, 3), "|ours − 10.68| ≤ 0.005", _within(f_sf, 10.68, 0.005), f_sf))
    f_cr = vcr[50.0].frequency_hz
    checks.append(Check(
        "f_critical_mode", g, "frequency of the critical (lateral) mode at linear V_cr [Hz]",
        "- (response predominantly lateral)", "≈ 29.6", _fmt(f_cr, 2), "|ours − 29.6| ≤ 0.1",
        _within(f_cr, 29.6, 0.1), f_cr))
    # Fig. 3 / Fig. 6 eigen curves
    V_fine = np.arange(10.0, 350.0 + 1e-9, 1.0)
    z_lat = np.full(V_fine.size, np.nan)
    z_tor = np.full(V_fine.size, np.nan)
    f_lat = np.full(V_fine.size, np.nan)
    f_tor = np.full(V_fine.size, np.nan)
    f_free = np.full(V_fine.size, np.nan)
    for i, vk in enumerate(V_fine):
        lam, z = _oscillatory_modes(p0, vk * KMH)
        if lam.size >= 2:
            z_lat[i], z_tor[i] = z[0], z[-1]
            f_lat[i], f_tor[i] = lam[0].imag / (2 * math.pi), lam[-1].imag / (2 * math.pi)
        lamf, _ = _oscillatory_modes(p0, vk * KMH, steering_free=True)
        if lamf.size:
            f_free[i] = lamf[np.argmax(lamf.real)].imag / (2 * math.pi)
    done()

    # ------------------------------------------------------------------ 2. linear sims
    done = step("linear-system simulations (Figs. 2, 3)")
    g = "Linear system, time domain (θ_fp = 0)"
    V_lin = np.arange(10.0, 350.0 + 1e-9, 10.0)
    lin = sweep(p0, V_lin * KMH, [0.0], [50.0], t_end=t_end, dtau=dtau, theta_limit=_BIG, y_limit=_BIG)
    lin_cls = lin.classification[:, 0, 0]
    lin_zeta = _zeta_eff(lin.growth_rate_per_s[:, 0, 0], lin.frequency_hz[:, 0, 0])
    i260 = int(np.argmin(np.abs(V_lin - 260)))
    i270 = int(np.argmin(np.abs(V_lin - 270)))
    ok = lin_cls[i260] == "decay" and lin_cls[i270] == "diverge"
    checks.append(Check(
        "linear_260_270", g, "response at 260 / 270 km/h (paper Fig. 2)", "decays / grows", "decays / grows",
        f"{lin_cls[i260]} / {lin_cls[i270]}", "decay at 260 and diverge at 270", bool(ok)))
    z_eig = np.interp(V_lin, V_fine, z_lat)
    both = np.isfinite(lin_zeta) & np.isfinite(z_eig)
    dz = float(np.max(np.abs(lin_zeta[both] - z_eig[both]))) if both.any() else math.nan
    checks.append(Check(
        "linear_zeta_sim_vs_eig", g,
        "effective damping −σ/(2πf) of the simulated envelope vs eigenvalue damping ratio, 10–350 km/h [-]",
        "Fig. 3 (log decrement)", "agree", f"max |Δζ| = {dz:.2e} over {int(both.sum())} speeds",
        "max |Δζ| ≤ 5e-4", bool(both.sum() >= 20 and dz <= 5e-4), dz,
        "checks that Fig. 3's simulated damping and the eigenvalues are the same thing"))
    done()

    # ------------------------------------------------------------------ 3. free play, fp = 5e-4
    done = step("free-play sweep θ_fp = 5e-4, C_Sh = 50 (Figs. 5, 6)")
    g = "Free play θ_fp = 5e-4 rad, C_Sh = 50, paper IC (Figs. 4-6)"
    s5 = sweep(pf, V_grid * KMH, [fp0], [50.0], t_end=t_end, dtau=dtau, theta_limit=_BIG, y_limit=_BIG)
    cls5 = s5.classification[:, 0, 0]
    ratio5 = s5.theta_amplitude_rad[:, 0, 0] / fp0
    zeta5 = _zeta_eff(s5.growth_rate_per_s[:, 0, 0], s5.frequency_hz[:, 0, 0])

    def at(v: float) -> int:
        return int(np.argmin(np.abs(V_grid - v)))

    below = V_grid <= 60.0 + 1e-9
    checks.append(Check(
        "fp_decay_60", g, "class at 10–60 km/h", "decay below 65", "decay ≤ 60",
        f"{cls5[at(60)]} at 60; {int(np.sum(cls5[below] == 'decay'))}/{int(below.sum())} decay",
        "every speed ≤ 60 km/h decays", bool(np.all(cls5[below] == "decay"))))
    small = (cls5 == "lco") & (ratio5 <= LARGE_LCO_RATIO)
    lo, hi = _zone(V_grid, small)
    checks.append(Check(
        "fp_small_lco_zone", g, "small-LCO zone on the 5 km/h grid [km/h]", "65–175", "65–178",
        f"{lo:g}–{hi:g}", "exactly 65–175 on the paper's grid", lo == 65.0 and hi == 175.0))
    zsel = (V_grid >= 65) & (V_grid <= 175)
    rz = ratio5[zsel]
    checks.append(Check(
        "fp_small_lco_amplitude", g, "θ amplitude / θ_fp in the small-LCO zone 65–175 km/h [-]", "-",
        "≈ 1.1", f"{rz.min():.3f}–{rz.max():.3f} (mean {rz.mean():.3f})",
        "all in [1.0, 1.25], mean within 1.1 ± 0.05",
        bool(np.all((rz >= 1.0) & (rz <= 1.25)) and abs(rz.mean() - 1.1) <= 0.05), float(rz.mean())))
    i180 = at(180)
    r180, a180 = float(ratio5[i180]), float(s5.hub_accel_peak_g[i180, 0, 0])
    checks.append(Check(
        "fp_large_lco_180", g, "response at 180 km/h: θ/θ_fp [-], peak hub accel [g]",
        "\"diverges\" above 175", "large LCO, θ ≈ 2.7 θ_fp, 3.4 g",
        f"{cls5[i180]}, θ = {r180:.2f} θ_fp, {a180:.2f} g",
        "lco, |θ/θ_fp − 2.7| ≤ 0.15, |a − 3.4| ≤ 0.2 g",
        bool(cls5[i180] == "lco" and _within(r180, 2.7, 0.15) and _within(a180, 3.4, 0.2)), r180,
        "the paper's 'divergence' is the jump to the large limit cycle "
        '(docs/physics.md, section "Bounded below the linear critical speed")'))
    i65 = at(65)
    f65 = float(s5.frequency_hz[i65, 0, 0])
    checks.append(Check(
        "fp_lco_freq_65", g, "LCO frequency at 65 km/h [Hz]", "10.68 (steering-free frequency)", "≈ 10.65",
        _fmt(f65, 2), "|ours − 10.65| ≤ 0.05", _within(f65, 10.65, 0.05), f65))
    zs = zeta5[zsel]
    zd = zeta5[below & np.isfinite(zeta5)]
    checks.append(Check(
        "fp_zeta_eff", g, "effective damping −σ/(2πf) (Fig. 6) [-]",
        "> 0 below 65, ≈ 0 in the LCO zone", "-",
        f"{zd.min():.3f}…{zd.max():.3f} below 65; |ζ| ≤ {np.nanmax(np.abs(zs)):.1e} in 65–175",
        "> 0 at every oscillatory speed ≤ 60; |ζ| ≤ 1e-3 in 65–175",
        bool(zd.size > 0 and np.all(zd > 0) and np.all(np.abs(zs) <= 1e-3))))
    done()

    # ------------------------------------------------------------------ 4. Figs. 7 / 8
    done = step(f"free-play sweep, {len(MAP_FREE_PLAYS)} free plays x {V_grid.size} speeds (Figs. 7, 8)")
    g = "Effect of free play (Figs. 7, 8)"
    s7 = sweep(p0, V_grid * KMH, list(MAP_FREE_PLAYS), [50.0], t_end=t_end, dtau=dtau)
    j5, j50 = MAP_FREE_PLAYS.index(5e-4), MAP_FREE_PLAYS.index(5e-3)
    i150 = at(150)
    a_5e4 = float(s7.hub_accel_peak_g[i150, j5, 0])
    a_5e3 = float(s7.hub_accel_peak_g[i150, j50, 0])
    checks.append(Check(
        "hub_150_fp5e-4", g, "peak hub lateral accel, 150 km/h, θ_fp = 5e-4 [g]", "0.12", "0.125",
        _fmt(a_5e4, 4), "|ours − 0.125| ≤ 0.002 and |ours − 0.12| ≤ 0.01",
        _within(a_5e4, 0.125, 0.002) and _within(a_5e4, 0.12, 0.01), a_5e4))
    checks.append(Check(
        "hub_150_fp5e-3", g, "peak hub lateral accel, 150 km/h, θ_fp = 5e-3 [g]", "1.25", "1.251",
        _fmt(a_5e3, 4), "|ours − 1.251| ≤ 0.01 and |ours − 1.25| ≤ 0.05",
        _within(a_5e3, 1.251, 0.01) and _within(a_5e3, 1.25, 0.05), a_5e3))
    n7 = len(FIG7_FREE_PLAYS)
    c7 = s7.classification[:, :n7, 0]
    sub = V_grid <= 260.0 + 1e-9
    sup = V_grid >= 270.0 - 1e-9
    bounded = bool(np.all(np.isin(c7[sub], ["decay", "lco"])))
    grows = bool(np.all(c7[sup] == "diverge"))
    n_div_sub = int(np.sum(c7[sub] == "diverge"))
    checks.append(Check(
        "no_divergence_below_vcr", g,
        "θ_fp = 5e-4…1e-2: class below / above the linear V_cr",
        "diverges beyond a free-play-dependent speed", "bounded below V_cr (4.1)",
        f"≤ 260 km/h: {n_div_sub} diverge; ≥ 270 km/h: "
        f"{int(np.sum(c7[sup] == 'diverge'))}/{c7[sup].size} diverge",
        "all decay/lco at ≤ 260 km/h, all diverge at ≥ 270 km/h", bounded and grows,
        note="θ stays below the 0.5 rad state bound up to 260 km/h for θ_fp ≤ 1e-2. The paper's Fig. 8 "
             "claim that the divergence speed falls toward the steering-free V_cr for large free play shows "
             "here only as the large LCO reaching the 0.5 rad state bound earlier (θ_fp = 2e-2, 3e-2 in the "
             "stability map); below the linear V_cr every response is bounded"))
    done()

    # ------------------------------------------------------------------ 5. Fig. 9
    done = step(f"damper sweep, C_Sh = {', '.join(f'{c:g}' for c in FIG9_C_SH)} (Fig. 9)")
    g = "Effect of shimmy damping (Fig. 9), θ_fp = 5e-4"
    s9 = sweep(pf, V_grid * KMH, [fp0], list(FIG9_C_SH), t_end=t_end, dtau=dtau)
    k150 = FIG9_C_SH.index(150.0)
    c9 = str(s9.classification[i150, 0, k150])
    b = simulate_batch(pf, 150 * KMH, t_end, C_Sh=150.0, dtau=dtau)
    tb, env = b.block_envelope(block_s=0.05, channel=3)
    below_1mg = np.flatnonzero(env[0] / G0 < 1e-3)
    t_1mg = float(tb[below_1mg[0]]) if below_1mg.size else math.nan
    checks.append(Check(
        "csh150_150_decay", g, "C_Sh = 150 at 150 km/h: class; time the hub envelope falls below 0.001 g [s]",
        "0.12 g → 0.001 g", "decays; ≈ 3 s",
        f"{c9}; {t_1mg:.2f} s (final {s9.hub_accel_peak_g[i150, 0, k150]:.1e} g)",
        "decay and |t − 3| ≤ 0.5 s", bool(c9 == "decay" and _within(t_1mg, 3.0, 0.5)), t_1mg,
        "the paper's 0.001 g is a level passed during the decay, not a steady value"))
    h9 = s9.hub_accel_peak_g[i150, 0, :]
    checks.append(Check(
        "csh_monotone_150", g, "peak hub accel at 150 km/h vs C_Sh = 50/100/150/200 [g]",
        "decreases with C_Sh", "-", " / ".join(f"{x:.2g}" for x in h9),
        "strictly decreasing", bool(np.all(np.diff(h9) < 0))))
    done()

    # ------------------------------------------------------------------ 6. special runs
    done = step("special runs: jump speed, coexisting limit cycles, homogeneity, folds vs brute force")
    g = 'Properties of the free-play model (docs/physics.md, section "Properties of the model")'
    V_jump = np.arange(170.0, 185.0 + 1e-9, 0.5)
    sj = sweep(pf, V_jump * KMH, [fp0], [50.0], t_end=t_end, dtau=dtau)
    rj = sj.theta_amplitude_rad[:, 0, 0] / fp0
    big = np.flatnonzero(rj > LARGE_LCO_RATIO)
    v_jump = float(V_jump[big[0]]) if big.size else math.nan
    checks.append(Check(
        "jump_speed", g, "speed of the jump to the large LCO (0.5 km/h grid) [km/h]",
        "175 (\"divergence\")", "179–180", _fmt(v_jump, 1), "178.5 ≤ ours ≤ 180",
        bool(math.isfinite(v_jump) and 178.5 <= v_jump <= 180.0), v_jump))
    x0 = paper_initial_state(pf)
    bc = simulate_batch(pf, np.full(2, 170 * KMH), t_end, initial_state=np.stack([x0, 10 * x0]), dtau=dtau)
    mc = bc.steady_state()
    r_small, r_large = mc[0].theta_amplitude_rad / fp0, mc[1].theta_amplitude_rad / fp0
    checks.append(Check(
        "coexisting_lco_170", g, "170 km/h: θ/θ_fp from the paper IC / a 10× IC [-]", "-",
        "small / large LCO (coexist 158–178)", f"{r_small:.2f} ({mc[0].classification}) / "
        f"{r_large:.2f} ({mc[1].classification})", f"≤ {LARGE_LCO_RATIO} and > 2, both lco",
        bool(r_small <= LARGE_LCO_RATIO and r_large > 2.0 and mc[0].classification == "lco"
             and mc[1].classification == "lco")))
    hom = simulate_batch(pf, np.full(4, 1.0) * np.array([150, 150, 200, 200]) * KMH, t_end,
                         theta_fp=np.array([fp0, 10 * fp0, fp0, 10 * fp0]),
                         initial_state=np.stack([x0, 10 * x0, x0, 10 * x0]), dtau=dtau)
    mh = hom.steady_state()
    errs = []
    for a_, b_ in ((0, 1), (2, 3)):
        for name in ("theta_amplitude_rad", "y_amplitude_m", "hub_accel_peak_g"):
            errs.append(abs(getattr(mh[b_], name) / getattr(mh[a_], name) / 10.0 - 1.0))
    e_h = float(max(errs))
    checks.append(Check(
        "homogeneity", g, "θ_fp and IC × 10 ⇒ response × 10 (150, 200 km/h) [relative error]", "-",
        "exact", f"{e_h:.1e}", "≤ 1e-9", e_h <= 1e-9, e_h))
    ic = paper_initial_state(p0)
    yd, td = float(ic[STATE_INDEX["y_dot"]]), float(ic[STATE_INDEX["theta_dot"]])
    dt = p0.dt_from_dtau(dtau)
    checks.append(Check(
        "paper_ic_dt", g, "paper IC ẏ [m/s], θ̇ [rad/s]; time step dt at dτ = 0.01 [s]",
        "dȳ/dτ = 0.02, dθ/dτ = −0.02; dt < 6.5e-5", "0.2356, −3.1416; 6.37e-5",
        f"{yd:.4f}, {td:.4f}; {dt:.3e}", "|Δ| ≤ 1e-4, dt < 6.5e-5 s",
        bool(_within(yd, 0.2356, 1e-4) and _within(td, -3.1416, 1e-4) and dt < 6.5e-5
             and abs(dtau - 0.01) < 1e-12)))
    checks.extend(_fold_checks(pf))
    done()

    # ------------------------------------------------------------------ 7. figures
    done = step("figures")
    if figures and out is not None:
        from .. import plotting as pl_

        out.mkdir(parents=True, exist_ok=True)
        figs = rep.figures

        def put(name: str, fig: Any, fname: str) -> None:
            path = out / fname
            pl_.save(fig, path)
            figs[name] = str(path)

        # Fig. 2 / Fig. 4: time responses
        r2 = [simulate(p0, v * KMH, t_end, dtau=dtau, record_every=4) for v in (260.0, 270.0)]
        put("fig2", pl_.plot_time_responses(
            r2, title="Fig. 2 analogue: linear system (θ_fp = 0), C_Sh = 50 N m s/rad, 260 vs 270 km/h"),
            "fig2_linear_time_responses.png")
        r4 = [simulate(pf, v * KMH, t_end, dtau=dtau, record_every=4) for v in (50.0, 100.0, 150.0, 200.0)]
        put("fig4", pl_.plot_time_responses(
            r4, title="Fig. 4 analogue: free play θ_fp = 5e-4 rad, C_Sh = 50 N m s/rad (θ panel: free-play band)"),
            "fig4_free_play_time_responses.png")
        put("fig3", pl_.plot_linear_damping(
            V_fine, {"lateral mode (≈29.6 Hz, least damped)": z_lat}, sim_speeds_kmh=V_lin,
            sim_damping=lin_zeta, mode_frequency={"lateral mode": f_lat, "torsional mode": f_tor},
            v_cr_kmh=v50, zeta_lim=(-0.015, 0.04),
            note=f"torsional mode (≈91 Hz): ζ ≈ {np.nanmean(z_tor):.2f}, off scale\n"
                 "simulation < 90 km/h: the slowest mode is non-oscillatory (no ζ)"),
            "fig3_linear_damping.png")
        cls_mask = np.where(cls5 == "diverge", np.nan, 1.0)
        put("fig5", pl_.plot_steady_amplitudes(
            V_grid, s5.y_amplitude_m[:, 0, 0] * cls_mask, s5.theta_amplitude_rad[:, 0, 0] * cls_mask,
            s5.delta_amplitude_m[:, 0, 0] * cls_mask, s5.hub_accel_peak_g[:, 0, 0] * cls_mask,
            theta_fp=fp0, vlines={f"steering-free V_cr {vsf[50.0].speed_kmh:.1f} km/h": vsf[50.0].speed_kmh,
                                  f"small→large LCO jump {v_jump:g} km/h": v_jump,
                                  f"linear V_cr {v50:.1f} km/h": v50}), "fig5_steady_amplitudes.png")
        f5 = s5.frequency_hz[:, 0, 0].copy()
        f5[f5 < 1.0] = np.nan  # non-oscillatory decay
        put("fig6", pl_.plot_free_play_damping(
            V_grid, zeta5, f5, cls5, theta_fp=fp0, f_steering_free_hz=f_sf,
            ref_speeds_kmh=V_fine,
            ref_frequency={"steering-free eigenmode (K_θ = 0)": f_free, "locked lateral eigenmode": f_lat},
            zone_kmh=(lo, hi)), "fig6_free_play_damping.png")
        curves = {f"θ_fp = {fp:g} rad": s7.hub_accel_peak_g[:, j, 0] for j, fp in enumerate(FIG7_FREE_PLAYS)}
        divs = {f"θ_fp = {fp:g} rad": s7.classification[:, j, 0] == "diverge"
                for j, fp in enumerate(FIG7_FREE_PLAYS)}
        put("fig7", pl_.plot_metric_vs_speed(
            V_grid, curves, title="Fig. 7 analogue: peak hub lateral acceleration, C_Sh = 50 N m s/rad "
            f"({t_end:g} s, last 1 s)", ylim=(1e-2, 1e4), diverged=divs,
            vlines={f"steering-free V_cr {vsf[50.0].speed_kmh:.1f} km/h": vsf[50.0].speed_kmh,
                    f"linear V_cr {v50:.1f} km/h": v50},
            points={"paper: 0.12 g (5e-4), 1.25 g (5e-3) at 150 km/h": ([150.0, 150.0], [0.12, 1.25])}),
            "fig7_free_play_hub_accel.png")
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio7 = s7.theta_amplitude_rad[:, :, 0] / np.asarray(MAP_FREE_PLAYS)[None, :]
        put("fig8", pl_.plot_stability_map(
            V_grid, MAP_FREE_PLAYS, s7.classification[:, :, 0], ratio7, v_cr_linear_kmh=v50,
            v_cr_free_kmh=vsf[50.0].speed_kmh, c_sh=50.0, large_ratio=LARGE_LCO_RATIO, t_end=t_end),
            "fig8_stability_map.png")
        curves9 = {f"C_Sh = {c:g} N m s/rad": s9.hub_accel_peak_g[:, 0, k] for k, c in enumerate(FIG9_C_SH)}
        divs9 = {f"C_Sh = {c:g} N m s/rad": s9.classification[:, 0, k] == "diverge"
                 for k, c in enumerate(FIG9_C_SH)}
        put("fig9", pl_.plot_metric_vs_speed(
            V_grid, curves9, title="Fig. 9 analogue: peak hub lateral acceleration, θ_fp = 5e-4 rad "
            f"({t_end:g} s, last 1 s)", ylim=(1e-4, 1e4), diverged=divs9,
            vlines={f"linear V_cr, C_Sh = {c:g}: {vcr[c].speed_kmh:.1f} km/h": (vcr[c].speed_kmh, f"C{k}")
                    for k, c in enumerate(FIG9_C_SH) if vcr[c].speed_kmh <= V_grid[-1]},
            points={"paper: 0.12 g (C_Sh 50), 0.001 g (C_Sh 150) at 150 km/h": ([150.0, 150.0], [0.12, 1e-3])}),
            "fig9_damper_hub_accel.png")
    done()
    rep.runtime_s = round(time.perf_counter() - t_start, 3)
    return rep

