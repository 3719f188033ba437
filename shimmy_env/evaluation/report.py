"""The markdown report of an evaluation (summary and least-passive tables) and
:func:`write_outputs` (``summary.json``, ``grid.json``, figures, ``report.md``)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..common import to_jsonable
from .grid import ENVELOPE_BLOCK_S
from .metrics import GROWING_RATE_PER_S, LCO_CONTACT_FRACTION
from .results import EvaluationResult

__all__ = ["least_passive_table", "markdown_report", "summary_table", "write_outputs"]


def _f(x: Any, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


def summary_table(result: EvaluationResult) -> str:
    """Markdown table of the controller summaries."""
    head = ("| controller | suppressed | mean effort | least passive C_Sh | effort / least passive | "
            "effort / pointwise least passive | worst steady accel [g] | worst transient accel [g] | "
            "failures | mean energy [J] | mean time to suppress [s] | suppressed but growing |")
    lines = [head, "|" + "---|" * 12]
    for nm in result.controllers:
        s = result.summaries[nm]
        lines.append(
            f"| `{nm}` | {s.suppression_rate:.1%} | {s.mean_effort:.3f} | {_f(s.least_passive_c_sh, 'g')} | "
            f"{_f(s.effort_vs_least_passive)} | {_f(s.effort_vs_pointwise_least_passive)} | "
            f"{_f(s.peak_hub_accel_g)} | {_f(s.peak_hub_accel_transient_g)} | {s.failure_rate:.1%} | "
            f"{_f(s.mean_energy_J)} | {_f(s.mean_time_to_suppress_s)} | {s.suppressed_but_growing} |")
    return "\n".join(lines)


def least_passive_table(result: EvaluationResult) -> str:
    """Markdown table: least passive C_Sh suppressing every IC, per speed x free play."""
    nV, nF, nS = result.grid.shape
    least = result.sweep.least_c_sh.reshape(nV, nF, nS)
    head = "| V [km/h] | " + " | ".join(f"θ_fp = {fp:g}" for fp in result.grid.free_plays_rad) + " |"
    lines = [head, "|" + "---|" * (nF + 1)]
    for i, v in enumerate(result.grid.speeds_kmh):
        cells = []
        for j in range(nF):
            x = least[i, j]
            cells.append("none" if np.isnan(x).any() else f"{np.max(x):g}")
        lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown_report(result: EvaluationResult, figures: Mapping[str, str] | None = None) -> str:
    """The markdown report (summary, passive reference, definitions, figures, command)."""
    g = result.grid
    nV, nF, nS = g.shape
    sw = result.sweep
    cmax_i = np.flatnonzero(np.isclose(sw.c_sh, result.c_max))
    out = [
        "# Shimmy-damper evaluation",
        "",
        f"Grid `{g.grid_id}`: {nV} speeds ({min(g.speeds_kmh):g}–{max(g.speeds_kmh):g} km/h) × {nF} free plays "
        f"({', '.join(f'{x:g}' for x in g.free_plays_rad)} rad) × {nS} initial conditions "
        f"(paper IC × {', '.join(f'{x:g}' for x in g.selected_ic_scales)}) = {g.n_points} episodes per controller, "
        f"{result.t_end_s:g} s each (control period {result.control_period_s * 1e3:g} ms), seed {g.seed}. "
        f"Damper range [{result.c_min:g}, {result.c_max:g}] N m s/rad. "
        f"Wall time {result.elapsed_s:.1f} s" + (f" ({len(result.reused)} controllers reused from an earlier run)."
                                                  if result.reused else "."),
        "",
        "Regenerate with:",
        "",
        "```",
        result.command or "(Python API: shimmy_env.evaluation.evaluate)",
        "```",
        "",
        "## Summary",
        "",
        summary_table(result),
        "",
        f"*Suppressed*: max |θ| over the last {g.steady_window_s:g} s ≤ {g.suppression_ratio:g} θ_fp (the wheel "
        "stays inside the free-play gap) and no failure. *Effort*: mean C_Sh / C_max. *Least passive C_Sh*: the "
        "smallest damper of the passive sweep whose suppression set contains the controller's; *effort / least "
        "passive* = mean effort / (that C / C_max). *Pointwise*: against the least passive damper of every "
        "episode the controller suppresses (a damper retuned per speed, free play and IC). Accelerations are "
        "peak hub lateral accelerations of the non-failed episodes, steady = last 1 s. *Suppressed but growing*: "
        f"suppressed episodes whose θ envelope still grows (> {GROWING_RATE_PER_S:g} 1/s) fast enough to leave the "
        "band within another episode length (small ICs just above a stability edge).",
        "",
        *([f"*This grid's env is excited* (runway track input / impulse disturbances): *suppressed* here means "
           f"*LCO-free*: no failure and fewer than {LCO_CONTACT_FRACTION:.0%} of the {ENVELOPE_BLOCK_S:g}-s envelope "
           "blocks of the second half of the episode with |θ| > θ_fp (sustained free-play contact is a limit "
           "cycle; the forced response of a damped gear stays mostly inside the gap). RMS values are over the "
           "second half, of the per-step peaks.", ""] if g.excited else []),
        *(["## Environment mismatch", "",
           "These models ran in an env other than their training env (`--allow-env-mismatch`):", ""]
          + [f"* `{n}`: " + "; ".join(d) for n, d in result.env_mismatch.items()] + [""]
          if result.env_mismatch else []),
        "## Passive reference",
        "",
        "Passive sweep (suppression rate / effort): "
        + ", ".join(f"{c:g}: {r:.0%}" for c, r in zip(sw.c_sh, sw.suppression_rate)) + ".",
        "",
    ]
    if cmax_i.size:
        sup = sw.suppressed[cmax_i[0]].reshape(nV, nF, nS)
        full = sup.all(axis=2)
        if full.all():
            out.append(f"Passive C_max = {result.c_max:g} suppresses every episode of the grid.")
        else:
            miss = [f"{g.speeds_kmh[i]:g} km/h / {g.free_plays_rad[j]:g} rad" for i, j in zip(*np.nonzero(~full))]
            out.append(f"Passive C_max = {result.c_max:g} fails (some IC) at: " + "; ".join(miss) + ".")
        out.append("")
    out += ["Least passive C_Sh [N m s/rad] that suppresses every IC at each point (sweep resolution "
            f"{(sw.c_sh[1] - sw.c_sh[0]) if sw.c_sh.size > 1 else 0:g}):", "", least_passive_table(result), ""]
    if figures:
        out += ["## Figures", ""]
        titles = {"pareto": "Effort vs suppression (passive sweep as reference)",
                  "stability_maps": "Closed-loop stability maps over (V, θ_fp) (worst IC per cell)",
                  "accel_vs_speed": "Peak steady hub lateral acceleration vs speed (worst IC)",
                  "time_histories": "Time histories of one episode per controller"}
        for key, path in figures.items():
            out += [f"### {titles.get(key, key)}", "", f"![{key}]({path})", ""]
    out += ["## Files", "", "* `episodes.csv`: one row per controller × episode (tidy; passive sweep included).",
            "* `summary.json`: the summaries (`shimmy-env evaluate --json` prints the same).", ""]
    return "\n".join(out)


def write_outputs(result: EvaluationResult, out_dir: str | Path, *, plots: bool = True) -> dict[str, Path]:
    """Write ``summary.json``, ``grid.json``, figures and ``report.md`` to ``out_dir``.

    ``episodes.csv`` is written by :func:`evaluate` itself (as it goes).  Returns the paths.
    """
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    (d / "summary.json").write_text(json.dumps(result.summary_dict(), indent=2, allow_nan=False) + "\n")
    (d / "grid.json").write_text(json.dumps(to_jsonable(result.grid.to_dict()), indent=2) + "\n")
    paths["summary"] = d / "summary.json"
    paths["grid"] = d / "grid.json"
    figs: dict[str, str] = {}
    if plots:
        from .plots import plot_all

        for key, p in plot_all(result, d).items():
            figs[key] = p.name
            paths[key] = p
    (d / "report.md").write_text(markdown_report(result, figs))
    paths["report"] = d / "report.md"
    if (d / "episodes.csv").exists():
        paths["episodes"] = d / "episodes.csv"
    return paths

