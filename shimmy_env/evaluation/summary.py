"""Summaries: the passive reference sweep from its controllers' episodes, and one
controller's summary against it (suppression, effort, accelerations, least passive damper)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from .metrics import COST_COLUMNS, growing
from .results import CATEGORIES, ControllerSummary, EpisodeTable, PassiveSweep

__all__ = ["passive_sweep", "summarize"]


def passive_sweep(tables: Mapping[str, EpisodeTable], c_values: Sequence[float], names: Sequence[str],
                  c_max: float) -> PassiveSweep:
    """The passive reference from the episodes of its controllers ``names`` (dampers
    ``c_values`` [N m s/rad], increasing; ``c_max`` the upper damper bound)."""
    c = np.asarray(c_values, dtype=float)
    sup = np.stack([tables[n]["suppressed"] for n in names]).astype(bool)
    eff = np.array([float(np.mean(tables[n]["effort"])) for n in names])
    least = np.full(sup.shape[1], np.nan)
    anyc = sup.any(axis=0)
    least[anyc] = c[np.argmax(sup[:, anyc], axis=0)]
    return PassiveSweep(c_sh=c, names=tuple(names), suppressed=sup, suppression_rate=sup.mean(axis=1),
                        mean_effort=eff, least_c_sh=least, c_max=float(c_max))



def summarize(name: str, table: EpisodeTable, sweep: PassiveSweep, spec: str = "", *,
              suppression_ratio: float = 0.25, horizon_s: float = 5.0) -> ControllerSummary:
    """Summary of one controller's episodes (sorted by episode index) against the passive sweep.

    ``suppression_ratio`` and ``horizon_s`` (the grid's, [-] and [s]) only enter
    ``suppressed_but_growing``.
    """
    sup = table["suppressed"].astype(bool)
    failed = table["terminated"].astype(bool)
    eff = table["effort"].astype(float)
    ok = ~failed

    def fmax(x: NDArray[np.float64]) -> float:
        return float(np.max(x[ok])) if ok.any() else math.nan

    least = sweep.least_covering(sup)
    least_eff = None if least is None else least / sweep.c_max
    mean_eff = float(np.mean(eff))
    ratio = None if not least_eff else mean_eff / least_eff
    pw = sup & np.isfinite(sweep.least_c_sh)
    pw_eff = float(np.mean(sweep.least_c_sh[pw]) / sweep.c_max) if pw.any() else None
    pw_ratio = float(np.mean(eff[pw]) / pw_eff) if pw_eff else None
    cmax_idx = np.flatnonzero(np.isclose(sweep.c_sh, sweep.c_max))
    missed = int(np.sum(sweep.suppressed[cmax_idx[0]] & ~sup)) if cmax_idx.size else None
    cats = table["category"]
    tts = table["time_to_suppress_s"][sup]
    return ControllerSummary(
        name=name,
        spec=spec or (str(table["spec"][0]) if len(table) else name),
        n_episodes=len(table),
        suppression_rate=float(np.mean(sup)) if len(table) else math.nan,
        mean_effort=mean_eff,
        peak_hub_accel_g=fmax(table["hub_accel_peak_g"]),
        peak_hub_accel_transient_g=fmax(table["hub_accel_max_g"]),
        mean_hub_accel_g=float(np.mean(table["hub_accel_peak_g"][ok])) if ok.any() else math.nan,
        failure_rate=float(np.mean(failed)),
        mean_energy_J=float(np.mean(table["energy_J"])),
        mean_time_to_suppress_s=float(np.mean(tts)) if tts.size else math.nan,
        category_counts={c: int(np.sum(cats == c)) for c in CATEGORIES},
        least_passive_c_sh=least,
        least_passive_effort=least_eff,
        effort_vs_least_passive=ratio,
        pointwise_least_passive_effort=pw_eff,
        effort_vs_pointwise_least_passive=pw_ratio,
        missed_vs_passive_max=missed,
        suppressed_but_growing=int(np.sum(growing(table["growth_rate_per_s"], table["theta_amp_over_fp"],
                                                       suppression_ratio, horizon_s) & sup)),
        rms_hub_accel_g=float(np.mean(table["rms_hub_accel_g"][ok])) if ok.any() else math.nan,
        rms_theta_rad=float(np.mean(table["rms_theta_rad"][ok])) if ok.any() else math.nan,
        lco_free_rate=float(np.mean(table["lco_free"])) if len(table) else math.nan,
        cost=float(np.mean(table["cost"])) if len(table) else math.nan,
        cost_terms={k: float(np.mean(table[k])) if len(table) else math.nan for k in COST_COLUMNS[1:]},
    )
