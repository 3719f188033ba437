"""How much the realistic held-out peak comparison owes to one runway realisation.

The realistic track's *steady peak hub acceleration* of a controller is the worst episode's
peak over the second half of its episodes: an extreme value, decided by one runway track in
one episode.  This module re-runs the realistic **held-out** grid (its speeds, free plays and
ICs) with other excitation seeds (the env seeds ``seed + i``: other tracks and sensor noise;
never the tuning grid's 100000 and its episodes) and compares every controller with passive
C_max on the same episodes (common random numbers):

* ``peak_hub_accel_g``: the worst steady peak [g] on that replicate, and whether it is
  <= passive C_max's on the same replicate (the issue's target, replicate by replicate);
* ``paired_median_ratio``: the median over the episodes of (peak / passive C_max's peak in the
  same episode) [-];
* ``frac_episodes_le_cmax``: the fraction of episodes whose peak is <= passive C_max's [-];
* ``lco_free_rate`` and ``mean_effort`` [-], as ``shimmy-env evaluate`` reports them.

No choice of a controller, a config or a parameter is made on these replicates.

``python -m studies.excitation_replicates run --seeds 200001,400001 --controllers NAME=SPEC ...``
writes the CSV (default ``studies/excitation_replicates/summary.csv``; one row per
controller and seed).  ``python -m studies.excitation_replicates [CSV] [--plot PNG]`` prints the
markdown block that ``studies/realistic_rounds/README.md`` shows between
``<!-- excitation-replicates -->`` markers (a test keeps them equal) and, with ``--plot``, draws the worst peak per
replicate.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from studies.common import REPO, read_csv_rows, study_main, write_csv_rows

DEFAULT = Path(__file__).resolve().parent / "summary.csv"
FIGURE = Path(__file__).resolve().parent / "peaks.png"
ENV = "NLGShimmyRealistic-v0"
#: The reference: passive C_max of the realistic track [N m s/rad].
REFERENCE = "passive:200"
COLUMNS = ("controller", "spec", "seed", "n_episodes", "lco_free_rate", "mean_effort", "peak_hub_accel_g",
           "reference_peak_hub_accel_g", "paired_median_ratio", "frac_episodes_le_cmax")


def _named(items: Sequence[str]) -> list[tuple[str, str]]:
    """``NAME=SPEC`` (or a bare SPEC, its own name) pairs, names unique."""
    out = []
    for it in items:
        name, _, spec = it.partition("=") if "=" in it.split(":")[0] else ("", "", it)
        out.append((name or spec, spec))
    names = [n for n, _ in out]
    if len(set(names)) != len(names) or REFERENCE in names:
        raise ValueError(f"controller names must be unique and not {REFERENCE!r} (the reference): {names}")
    return out


def _spec_text(spec: str) -> str:
    """A model's spec (``PATH/model.zip#sha1:...``) with its path relative to the repository
    when inside it, else as ``RUN/model.zip``: the CSV should not carry a machine's scratch paths."""
    path, sep, digest = spec.partition("#")
    if not path.endswith(".zip"):
        return spec
    p = Path(path).resolve()
    try:
        text = str(p.relative_to(REPO))
    except ValueError:
        text = f"{p.parent.name}/{p.name}"
    return text + sep + digest


def run(controllers: Sequence[str], seeds: Sequence[int], out_dir: Path | None = None,
        progress: bool = True, **grid_overrides: object) -> list[dict[str, object]]:
    """Evaluate ``controllers`` (``NAME=SPEC`` or SPEC) and passive C_max on the realistic
    held-out grid once per excitation seed; rows of :data:`COLUMNS`.  ``grid_overrides``:
    other :class:`~shimmy_env.evaluation.grid.EvalGrid` fields (e.g. fewer speeds, for tests)."""
    from shimmy_env.evaluation.api import evaluate
    from shimmy_env.evaluation.grid import REALISTIC_GRID_SEEDS, named_grid

    if REALISTIC_GRID_SEEDS["tuning"] in seeds:
        raise ValueError(f"seed {REALISTIC_GRID_SEEDS['tuning']} is the tuning grid's: not a held-out replicate")
    pairs = _named(controllers)
    specs: dict[str, Any] = dict(pairs)
    rows: list[dict[str, object]] = []
    for k, seed in enumerate(seeds):
        grid = named_grid("heldout", env=ENV, **{**grid_overrides, "seed": int(seed), "passive_sweep": (200.0,)})
        res = evaluate(specs, grid, out_dir=None if out_dir is None else out_dir / f"seed_{seed}",
                       traces=False, progress=progress)
        ref = res.episodes.select(REFERENCE)["hub_accel_peak_g"]
        for key, _ in pairs:
            ep = res.episodes.select(key)
            summ = res.summaries[key]
            ratio = ep["hub_accel_peak_g"] / ref
            rows.append({"controller": key, "spec": _spec_text(str(ep["spec"][0])), "seed": int(seed),
                         "n_episodes": len(ep), "lco_free_rate": float(summ.lco_free_rate),
                         "mean_effort": float(summ.mean_effort),
                         "peak_hub_accel_g": float(summ.peak_hub_accel_g),
                         "reference_peak_hub_accel_g": float(np.max(ref)),
                         "paired_median_ratio": float(np.median(ratio)),
                         "frac_episodes_le_cmax": float(np.mean(ep["hub_accel_peak_g"] <= ref))})
        if progress:
            print(f"excitation_replicates: seed {seed} done ({k + 1}/{len(seeds)})", file=sys.stderr)
    return rows


def write_rows(rows: Sequence[dict[str, object]], path: Path = DEFAULT) -> Path:
    """Write the replicate rows to ``path`` (floats as %.6g)."""
    return write_csv_rows(path, COLUMNS, rows)


def read_rows(path: Path = DEFAULT) -> list[dict[str, str]]:
    """The CSV rows, as written (strings)."""
    return read_csv_rows(path, COLUMNS)


def _by_controller(rows: Sequence[dict[str, str]]) -> dict[str, list[dict[str, str]]]:
    out: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        out.setdefault(r["controller"], []).append(r)
    for v in out.values():
        v.sort(key=lambda r: int(r["seed"]))
    return out


def replicate_table(rows: Sequence[dict[str, str]]) -> str:
    """Markdown: passive C_max's worst peak per seed, then per controller its worst peak per
    seed, the seeds where it is <= C_max's, the paired per-episode statistics and the effort."""
    by = _by_controller(rows)
    seeds = [r["seed"] for r in next(iter(by.values()))]
    head = " / ".join(seeds)
    lines = [f"| controller | LCO-free (min over seeds) | mean effort | worst steady peak [g], seed {head} | "
             "seeds with peak <= C_max's | episodes with peak <= C_max's (mean) | median peak / C_max's peak |",
             "|---|---|---|---|---|---|---|"]
    ref = [float(r["reference_peak_hub_accel_g"]) for r in next(iter(by.values()))]
    lines.append(f"| `{REFERENCE}` (reference) | – | – | {' / '.join(f'{v:.3f}' for v in ref)} | – | – | 1 |")
    for name, rs in by.items():
        if [r["seed"] for r in rs] != seeds:
            raise ValueError(f"{name}: seeds {[r['seed'] for r in rs]} differ from {seeds}")
        pk = [float(r["peak_hub_accel_g"]) for r in rs]
        wins = sum(p <= q for p, q in zip(pk, ref))
        lines.append(
            f"| `{name}` | {100 * min(float(r['lco_free_rate']) for r in rs):.1f} % | "
            f"{statistics.mean(float(r['mean_effort']) for r in rs):.3f} | {' / '.join(f'{v:.3f}' for v in pk)} | "
            f"{wins} of {len(rs)} | {100 * statistics.mean(float(r['frac_episodes_le_cmax']) for r in rs):.0f} % | "
            f"{statistics.mean(float(r['paired_median_ratio']) for r in rs):.3f} |")
    return "\n".join(lines)


def plot_replicates(rows: Sequence[dict[str, str]], path: Path = FIGURE) -> Path:
    """Worst steady peak per excitation seed (x), a line per controller (learned policies
    solid, laws dashed), passive C_max thick black."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shimmy_env.plotstyle import save

    by = _by_controller(rows)
    first = next(iter(by.values()))
    x = np.arange(len(first))
    fig, ax = plt.subplots(figsize=(13.0, 5.5))
    ax.plot(x, [float(r["reference_peak_hub_accel_g"]) for r in first], "k-o", lw=3, label=f"{REFERENCE} (C_max)")
    colours = plt.get_cmap("tab20")(np.linspace(0.0, 1.0, 20))
    for k, (name, rs) in enumerate(by.items()):
        learned = ".zip" in rs[0]["spec"]  # learned policies solid, laws dashed
        ax.plot(x, [float(r["peak_hub_accel_g"]) for r in rs], "-o" if learned else "--s", lw=1.2, ms=4,
                color=colours[k % 20], label=name + ("" if learned else " (law)"))
    ax.set_xticks(x, [r["seed"] for r in first])
    ax.set_xlabel("excitation seed of the held-out grid (200001: the held-out grid itself)")
    ax.set_ylabel("worst steady peak hub acceleration [g]")
    ax.set_title("Realistic held-out grid, one runway realisation per seed")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    save(fig, path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def _run_options(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--seeds", required=True, help="comma-separated excitation seeds, e.g. 200001,400001")
    ap.add_argument("--controllers", nargs="+", required=True, help="NAME=SPEC or SPEC (a law or model.zip)")
    ap.add_argument("--out", type=Path, default=None, help="keep each seed's evaluation under DIR/seed_S")


def _run(ns: argparse.Namespace) -> Path:
    try:
        seeds = [int(s) for s in ns.seeds.split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"--seeds {ns.seeds!r}: comma-separated integers expected") from None
    return write_rows(run(ns.controllers, seeds, ns.out, progress=not ns.no_progress), ns.csv)


def _show(ns: argparse.Namespace) -> str:
    rows = read_rows(ns.csv)
    if ns.plot is not None:
        print(f"wrote {plot_replicates(rows, ns.plot)}", file=sys.stderr)
    return replicate_table(rows)


def main(argv: list[str] | None = None) -> int:
    return study_main(argv, name="excitation_replicates", default=DEFAULT,
                      description="Print the study's block (and draw the figure) from the CSV.",
                      run=_run, show=_show, run_options=_run_options,
                      show_options=lambda ap: ap.add_argument("--plot", type=Path, default=None))

