"""Damping-ratio, frequency and steady-amplitude figures against speed."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..plotstyle import PALETTE, save
from .base import CLASS_STYLE, finite_positive

if TYPE_CHECKING:  # pragma: no cover
    pass

__all__ = ["plot_linear_damping", "plot_free_play_damping", "plot_steady_amplitudes"]


def plot_linear_damping(
    speeds_kmh: ArrayLike,
    mode_damping: Mapping[str, ArrayLike],
    path: str | Path | None = None,
    *,
    sim_speeds_kmh: ArrayLike | None = None,
    sim_damping: ArrayLike | None = None,
    mode_frequency: Mapping[str, ArrayLike] | None = None,
    v_cr_kmh: float | None = None,
    v_cr_paper_kmh: float | None = 265.0,
    c_sh: float = 50.0,
    zeta_lim: tuple[float, float] | None = None,
    note: str | None = None,
) -> Figure:
    """Effective damping of the linear system against speed (paper Fig. 3).

    Parameters
    ----------
    speeds_kmh : array_like, shape (n,)
        Speeds of the eigenvalue curves [km/h].
    mode_damping : mapping label -> array_like, shape (n,)
        Damping ratio [-] of each oscillatory eigenmode (negative: growing).
    path : str or Path, optional
    sim_speeds_kmh, sim_damping : array_like, optional
        Effective damping from simulated envelopes, zeta_eff = -sigma / (2 pi f) [-].
    mode_frequency : mapping label -> array_like, optional
        Damped frequencies of the modes [Hz], drawn in a second panel.
    v_cr_kmh, v_cr_paper_kmh : float, optional
        Critical speed of the model and the paper's [km/h].
    c_sh : float
        Damper coefficient for the title [N m s/rad].
    zeta_lim : (float, float), optional
        y limits of the damping panel [-].
    note : str, optional
        Text drawn in the lower left of the damping panel.
    """
    V = np.asarray(speeds_kmh, dtype=float)
    two = mode_frequency is not None
    fig = Figure(figsize=(12 if two else 9, 5.2), layout="constrained")
    axs = fig.subplots(1, 2 if two else 1, squeeze=False)[0]
    ax = axs[0]
    for i, (lab, z) in enumerate(mode_damping.items()):
        ax.plot(V, np.asarray(z, dtype=float), lw=1.6, color=f"C{i}", label=f"eigenvalues: {lab}")
    if sim_speeds_kmh is not None and sim_damping is not None:
        ax.plot(np.asarray(sim_speeds_kmh, dtype=float), np.asarray(sim_damping, dtype=float), "ko", ms=4,
                mfc="none", label="simulation: −σ/(2πf) of the envelope")
    ax.axhline(0.0, color="0.3", lw=0.8)
    if v_cr_kmh is not None:
        ax.axvline(v_cr_kmh, color="C3", ls="--", lw=1.0, label=f"model V_cr = {v_cr_kmh:.2f} km/h")
    if v_cr_paper_kmh is not None:
        ax.axvline(v_cr_paper_kmh, color="0.5", ls=":", lw=1.2, label=f"paper V_cr = {v_cr_paper_kmh:g} km/h")
    if zeta_lim is not None:
        ax.set_ylim(*zeta_lim)
    if note:
        ax.text(0.02, 0.03, note, transform=ax.transAxes, fontsize=8, va="bottom",
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
    ax.set_xlabel("forward speed V [km/h]")
    ax.set_ylabel("damping ratio ζ [-]")
    ax.set_title(f"Linear system (θ_fp = 0), C_Sh = {c_sh:g} N m s/rad: effective damping")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    if two:
        ax2 = axs[1]
        for i, (lab, f) in enumerate(mode_frequency.items()):  # type: ignore[union-attr]
            ax2.plot(V, np.asarray(f, dtype=float), lw=1.6, color=f"C{i}", label=lab)
        ax2.set_xlabel("forward speed V [km/h]")
        ax2.set_ylabel("damped frequency [Hz]")
        ax2.set_title("Eigenmode frequencies")
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=8)
    return save(fig, path)


def plot_free_play_damping(
    speeds_kmh: ArrayLike,
    zeta_eff: ArrayLike,
    frequency_hz: ArrayLike,
    classification: ArrayLike,
    path: str | Path | None = None,
    *,
    theta_fp: float = 5e-4,
    c_sh: float = 50.0,
    f_steering_free_hz: float | None = None,
    ref_speeds_kmh: ArrayLike | None = None,
    ref_frequency: Mapping[str, ArrayLike] | None = None,
    zone_kmh: tuple[float, float] | None = None,
    zeta_lim: tuple[float, float] | None = None,
) -> Figure:
    """Effective damping and response frequency of the free-play system (paper Fig. 6).

    Parameters
    ----------
    speeds_kmh : array_like, shape (n,)
        Forward speeds [km/h].
    zeta_eff : array_like, shape (n,)
        Effective damping -sigma / (2 pi f) from the envelope growth rate sigma [-].
    frequency_hz : array_like, shape (n,)
        Dominant response frequency over the last second [Hz].
    classification : array_like of str, shape (n,)
        Response class of each run (marker colour).
    path : str or Path, optional
    theta_fp, c_sh : float
        Free play [rad] and damper [N m s/rad] for the title.
    f_steering_free_hz : float, optional
        Steering-free torsional frequency sqrt(K_Delta L^2 / I) / 2 pi [Hz].
    ref_speeds_kmh : array_like, optional
        Speeds of the reference frequency curves [km/h].
    ref_frequency : mapping label -> array_like, optional
        Reference frequency curves, e.g. linear eigenmodes [Hz].
    zone_kmh : (float, float), optional
        Limit-cycle zone to shade [km/h].
    zeta_lim : (float, float), optional
        y limits of the damping panel [-].
    """
    V = np.asarray(speeds_kmh, dtype=float)
    z = np.asarray(zeta_eff, dtype=float)
    f = np.asarray(frequency_hz, dtype=float)
    cls = np.asarray(classification).astype(str)
    fig = Figure(figsize=(12, 5.2), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    for ax in (ax1, ax2):
        if zone_kmh is not None:
            ax.axvspan(*zone_kmh, color=CLASS_STYLE["lco"][0], alpha=0.08, lw=0)
    ax1.plot(V, z, "-", color="0.6", lw=0.8)
    ax2.plot(V, f, "-", color="0.6", lw=0.8)
    for name in ("decay", "lco", "unsettled", "diverge"):
        sel = cls == name
        if sel.any():
            col, lab = CLASS_STYLE[name]
            ax1.plot(V[sel], z[sel], "o", ms=4, color=col, label=lab)
            ax2.plot(V[sel], f[sel], "o", ms=4, color=col, label=lab)
    ax1.axhline(0.0, color="0.3", lw=0.8)
    if zone_kmh is not None:
        ax1.plot([], [], color=CLASS_STYLE["lco"][0], alpha=0.3, lw=8,
                 label=f"LCO zone {zone_kmh[0]:g}–{zone_kmh[1]:g} km/h")
    if zeta_lim is not None:
        ax1.set_ylim(*zeta_lim)
    ax1.set_xlabel("forward speed V [km/h]")
    ax1.set_ylabel("effective damping ζ_eff = −σ/(2πf) [-]")
    ax1.set_title(f"Free play θ_fp = {theta_fp:g} rad, C_Sh = {c_sh:g} N m s/rad: effective damping")
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8)
    if ref_speeds_kmh is not None and ref_frequency is not None:
        for i, (lab, fr) in enumerate(ref_frequency.items()):
            ax2.plot(np.asarray(ref_speeds_kmh, dtype=float), np.asarray(fr, dtype=float),
                     ls=("--", ":", "-.")[i % 3], color="k", lw=1.0, label=lab)
    if f_steering_free_hz is not None:
        ax2.axhline(f_steering_free_hz, color="C3", ls=":", lw=1.2,
                    label=f"√(K_Δ L²/I)/2π = {f_steering_free_hz:.2f} Hz")
    ax2.set_xlabel("forward speed V [km/h]")
    ax2.set_ylabel("response frequency [Hz]")
    ax2.set_title("Dominant frequency of θ over the last 1 s")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right")
    return save(fig, path)


def plot_steady_amplitudes(
    speeds_kmh: ArrayLike,
    y_m: ArrayLike,
    theta_rad: ArrayLike,
    delta_m: ArrayLike,
    hub_g: ArrayLike,
    path: str | Path | None = None,
    *,
    theta_fp: float = 5e-4,
    c_sh: float = 50.0,
    vlines: Mapping[str, float] | None = None,
    floor_ratio: float = 1e-3,
) -> Figure:
    """Steady-state amplitudes of y, theta, Delta and the peak hub acceleration against
    speed (paper Fig. 5), log scales.

    Parameters
    ----------
    speeds_kmh : array_like, shape (n,)
        Forward speeds [km/h].
    y_m, theta_rad, delta_m : array_like, shape (n,)
        Amplitudes over the last second [m], [rad], [m] (non-finite: diverged, not drawn).
    hub_g : array_like, shape (n,)
        Peak hub lateral acceleration [g].
    path : str or Path, optional
    theta_fp, c_sh : float
        Free play [rad] (drawn on the theta panel) and damper [N m s/rad].
    vlines : mapping label -> float, optional
        Reference speeds [km/h].
    floor_ratio : float
        The lower axis limit is ``floor_ratio`` times the smallest limit-cycle value;
        decayed runs fall below it.
    """
    V = np.asarray(speeds_kmh, dtype=float)
    fig = Figure(figsize=(12, 8), layout="constrained")
    axs = fig.subplots(2, 2).ravel()
    for ax, data, scale, lab, ttl in (
        (axs[0], y_m, 1e3, "y amplitude [mm]", "Strut lateral displacement"),
        (axs[1], theta_rad, 1e3, "θ amplitude [mrad]", "Wheel swivel angle"),
        (axs[2], delta_m, 1e3, "Δ amplitude [mm]", "Tire lateral deflection"),
        (axs[3], hub_g, 1.0, "peak hub acceleration [g]", "Hub lateral acceleration"),
    ):
        d = finite_positive(np.asarray(data, dtype=float) * scale)
        ax.plot(V, d, "-o", ms=2.5, lw=1.2, color=PALETTE["signal"], label="model (last 1 s)")
        fin = d[np.isfinite(d)]
        ax.set_yscale("log")
        if fin.size:
            big = fin[fin > 1e-6 * fin.max()]
            lo = float(big.min()) * floor_ratio if big.size else float(fin.min())
            ax.set_ylim(lo, float(fin.max()) * 3)
        if ax is axs[1] and theta_fp > 0:
            ax.axhline(theta_fp * 1e3, color=PALETTE["free_play_band"], ls="--", lw=1.0,
                       label=f"θ_fp = {theta_fp:g} rad")
        for j, (vl, v) in enumerate((vlines or {}).items()):
            ax.axvline(v, color="k", ls=("--", ":", "-.")[j % 3], lw=0.9, label=vl)
        ax.set_xlabel("forward speed V [km/h]")
        ax.set_ylabel(lab)
        ax.set_title(ttl)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Steady-state amplitudes, θ_fp = {theta_fp:g} rad, C_Sh = {c_sh:g} N m s/rad "
                 "(decayed runs below the axes, diverged runs not drawn)")
    return save(fig, path)
