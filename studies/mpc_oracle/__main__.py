"""The `mpc_oracle` reference study (README.md): the sweep, the limit_g front, the laws' front,
the gap closed by learned seeds, and the figure.

Every evaluation is one ``shimmy-env evaluate --env NLGShimmyRealistic-v0 ... --json`` run on
one of the README's two subsets; its JSON is kept in ``runs/mpc_oracle/<subset>/<tag>.json``
and reused when it exists (delete it to re-run)::

    python -m studies.mpc_oracle run --stage sweep     # tuning subset: the sweep -> sweep.csv
    python -m studies.mpc_oracle run --stage heldout   # held-out subset: laws, ppo_realistic,
                                                       # the limit_g front -> heldout.csv
    python -m studies.mpc_oracle figure [--models DIR ...]
        # every learned seed (default: runs/seeds/<method>/seed<S>/model.zip) on the
        # held-out subset -> seeds.csv, effort_vs_peak.png and the gap-closed line
    python -m studies.mpc_oracle show                  # the tables from the CSVs
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import json
import math
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from studies.common import REPO, read_csv_rows, write_csv_rows
from studies.residual_policy.__main__ import LAWS, front

HERE = Path(__file__).resolve().parent
RUNS = REPO / "runs" / "mpc_oracle"
#: The figure as the docs site shows it (the docs cannot link into studies/).
DOCS_FIGURE = REPO / "docs" / "results" / "realistic" / "planner_front.png"
ENV = "NLGShimmyRealistic-v0"
#: The README's subsets, as ``shimmy-env evaluate`` options.
SUBSETS: dict[str, tuple[str, ...]] = {
    "tuning": ("--grid", "tuning", "--speeds", "50:300:50", "--free-play", "1e-3,1e-2", "--initial-conditions",
               "2", "--passive-sweep", "200"),
    "heldout": ("--grid", "heldout", "--speeds", "15:295:40", "--free-play", "7e-4,1.5e-3,3e-3,7e-3",
                "--initial-conditions", "2", "--passive-sweep", "200"),
}
HORIZONS = (25, 50, 100, 200)
SAMPLES = (16, 32, 64, 128)
DEFAULTS = (50, 32, 2)  # MPCOracle's horizon, samples, iterations before the study
LIMIT = 0.15
LIMITS = (0.1, 0.15, 0.2, 0.25, 0.3)
#: The amended rule's order of the chosen setting's limits on the held-out subset, as time allows.
CHOSEN_ORDER = (0.15, 0.25, 0.1, 0.2, 0.3)
#: Where the learned seeds' run folders are looked for: runs/seeds/<method>/seed<S>/ of the checkout.
SEEDS_GLOB = str(Path(__file__).resolve().parents[2] / "runs" / "seeds" / "*" / "seed*" / "model.zip")
SHIPPED = "ppo_realistic"
METRICS = ("lco_free_rate", "mean_effort", "peak_hub_accel_g", "rms_hub_accel_g", "cost")
SWEEP_FIELDS = ("horizon", "samples", "iterations", "limit_g", "spec", *METRICS)
HELD_FIELDS = ("controller", "kind", "method", "seed", "setting", "limit_g", *METRICS, "front_effort", "front_law",
               "target_ratio", "mpc_front_effort", "gap_closed")


def spec(horizon: int, samples: int, iterations: int, limit_g: float) -> str:
    """The study's spec string of one planner setting."""
    return f"mpc_oracle:horizon={horizon},samples={samples},iterations={iterations},limit_g={limit_g:g}"


def tag(horizon: int, samples: int, iterations: int, limit_g: float) -> str:
    """The file name of one planner setting's evaluation."""
    return f"h{horizon}_s{samples}_i{iterations}_l{limit_g:g}"


def evaluate(subset: str, name: str, controllers: Sequence[str]) -> dict[str, dict[str, float]]:
    """``shimmy-env evaluate`` of ``controllers`` on ``subset`` (or its kept JSON): per controller
    the README's metrics."""
    out = RUNS / subset / f"{name}.json"
    if not out.is_file() or out.stat().st_size == 0:
        out.parent.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "shimmy_env", "evaluate", "--env", ENV, *SUBSETS[subset], "--controllers",
               ",".join(controllers), "--out", str(RUNS / subset / name), "--no-plots", "--no-traces",
               "--no-progress", "--json"]
        print("$ shimmy-env " + " ".join(cmd[3:]), flush=True)
        text = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        tmp = out.with_suffix(".json.tmp")
        tmp.write_text(text)
        tmp.replace(out)
    ctrl = json.loads(out.read_text())["controllers"]
    return {k: {"lco_free_rate": float(v["suppression_rate"]), "mean_effort": float(v["mean_effort"]),
                "peak_hub_accel_g": float(v["peak_hub_accel_g"]), "rms_hub_accel_g": float(v["rms_hub_accel_g"]),
                "cost": float(v["cost"])} for k, v in ctrl.items()}


# ---------------------------------------------------------------------------- the rule
def pays(w: Mapping[str, float], v: Mapping[str, float]) -> bool:
    """Does setting ``w`` pay against ``v`` (README): LCO-free rate no lower, effort >= 1 % lower,
    steady peak no higher."""
    return (w["lco_free_rate"] >= v["lco_free_rate"] and w["mean_effort"] <= 0.99 * v["mean_effort"]
            and w["peak_hub_accel_g"] <= v["peak_hub_accel_g"])


def choose(axis: Sequence[Mapping[str, float]]) -> tuple[int, bool]:
    """Index of the smallest setting of an axis (ascending) that no larger one pays against, and
    whether the stopping claim holds (that index is not the last)."""
    for i, v in enumerate(axis):
        if not any(pays(w, v) for w in axis[i + 1:]):
            return i, i < len(axis) - 1
    raise AssertionError("unreachable: the last setting has no larger one")


def mpc_front(points: Sequence[tuple[float, float]], peak: float) -> float:
    """The planner's front at ``peak`` [g] from its (steady peak, effort) points (README):
    linear between the non-dominated points, their least effort beyond the largest peak, nan
    below the smallest."""
    nd = sorted(p for p in points
                if not any(q != p and q[0] <= p[0] and q[1] <= p[1] for q in points))
    if not nd or peak < nd[0][0]:
        return math.nan
    for (p0, e0), (p1, e1) in zip(nd, nd[1:]):
        if peak <= p1:
            return e0 + (e1 - e0) * (peak - p0) / (p1 - p0)
    return nd[-1][1]


def gap_closed(law_front: float, planner_front: float, effort: float) -> float:
    """(front - effort) / (front - mpc_front); nan if undefined or no gap."""
    if not (law_front == law_front and planner_front == planner_front) or not law_front > planner_front:
        return math.nan
    return (law_front - effort) / (law_front - planner_front)


# ---------------------------------------------------------------------------- stages
def run_sweep() -> tuple[tuple[int, int, int], list[str]]:
    """The sweep on the tuning subset; writes sweep.csv; returns the chosen (H, S, iterations)
    and the decision's lines."""
    res: dict[tuple[int, int, int], dict[str, float]] = {}

    def point(h: int, s: int, it: int) -> dict[str, float]:
        if (h, s, it) not in res:
            sp = spec(h, s, it, LIMIT)
            res[h, s, it] = evaluate("tuning", tag(h, s, it, LIMIT), [sp])[sp]
        return res[h, s, it]

    hor = [point(h, 32, 2) for h in HORIZONS]
    sam = [point(50, s, 2) for s in SAMPLES]
    ih, hold_h = choose(hor)
    is_, hold_s = choose(sam)
    H, S = HORIZONS[ih], SAMPLES[is_]
    two, three = point(H, S, 2), point(H, S, 3)
    it = 3 if pays(three, two) else 2
    lines = [f"horizon axis (samples 32): chosen {H}; longer horizons no longer lower its effort: "
             f"{'holds' if hold_h else 'NOT SHOWN (largest taken)'}",
             f"samples axis (horizon 50): chosen {S}; more samples no longer lower its effort: "
             f"{'holds' if hold_s else 'NOT SHOWN (largest taken)'}",
             f"iterations at ({H}, {S}): 3 {'pays' if it == 3 else 'does not pay'} against 2: chosen {it}",
             "defaults: " + ("unchanged" if (H, S, it) == DEFAULTS
                             else f"change to horizon={H}, samples={S}, iterations={it}")]
    rows = [{"horizon": h, "samples": s, "iterations": i, "limit_g": LIMIT, "spec": spec(h, s, i, LIMIT), **m}
            for (h, s, i), m in sorted(res.items())]
    write_csv_rows(HERE / "sweep.csv", SWEEP_FIELDS, rows)
    return (H, S, it), lines


def chosen_from_csv() -> tuple[int, int, int]:
    """The rule's choice, recomputed from sweep.csv."""
    rows = read_csv_rows(HERE / "sweep.csv", SWEEP_FIELDS)
    res = {(int(r["horizon"]), int(r["samples"]), int(r["iterations"])): {k: float(r[k]) for k in METRICS}
           for r in rows}
    H = HORIZONS[choose([res[h, 32, 2] for h in HORIZONS])[0]]
    S = SAMPLES[choose([res[50, s, 2] for s in SAMPLES])[0]]
    return H, S, (3 if pays(res[H, S, 3], res[H, S, 2]) else 2)


def run_heldout(chosen: tuple[int, int, int], chosen_limits: Sequence[float]) -> Path:
    """Laws, ppo_realistic and the planner on the held-out subset (the amended rule: the limit_g
    front at (H*, 32, 2), the chosen setting at ``chosen_limits``); writes heldout.csv."""
    H, S, it = chosen
    base = evaluate("heldout", "laws", [*LAWS, SHIPPED])
    mpc: dict[str, tuple[str, float, dict[str, float]]] = {}
    for h, s, i, lim in [*((H, 32, 2, lim) for lim in LIMITS), *((H, S, it, lim) for lim in chosen_limits)]:
        sp = spec(h, s, i, lim)
        if sp not in mpc:
            mpc[sp] = (f"h{h}_s{s}_i{i}", lim, evaluate("heldout", tag(h, s, i, lim), [sp])[sp])
    return write_heldout(base, mpc)


def write_heldout(base: Mapping[str, dict[str, float]],
                  mpc: Mapping[str, tuple[str, float, dict[str, float]]]) -> Path:
    """heldout.csv: the laws, ppo_realistic and the planner's points with their fronts."""
    laws = {n: base[n] for n in LAWS}
    pts = [(m["peak_hub_accel_g"], m["mean_effort"]) for _, _, m in mpc.values() if m["lco_free_rate"] == 1.0]
    rows = []
    for name, setting, lim, m in [*((n, "", math.nan, m) for n, m in base.items()),
                                  *((n, st, lim, m) for n, (st, lim, m) in mpc.items())]:
        f, law = front(laws, m["peak_hub_accel_g"])
        kind = "law" if name in LAWS else ("mpc" if setting else "learned")
        pf = mpc_front(pts, m["peak_hub_accel_g"])
        rows.append({"controller": name, "kind": kind, "method": SHIPPED if kind == "learned" else "",
                     "seed": 0 if kind == "learned" else "", "setting": setting,
                     "limit_g": lim if setting else "", **m, "front_effort": f, "front_law": law,
                     "target_ratio": m["mean_effort"] / f if f == f else math.nan, "mpc_front_effort": pf,
                     "gap_closed": gap_closed(f, pf, m["mean_effort"]) if kind == "learned" else math.nan})
    return write_csv_rows(HERE / "heldout.csv", HELD_FIELDS, rows)


def load_heldout() -> list[dict[str, Any]]:
    """The rows of heldout.csv, numbers as floats."""
    rows: list[dict[str, Any]] = []
    for r in read_csv_rows(HERE / "heldout.csv", HELD_FIELDS):
        rows.append({k: (float(v) if k in (*METRICS, "front_effort", "target_ratio", "mpc_front_effort",
                                             "gap_closed") else v) for k, v in r.items()})
    return rows


def seed_models(models: Sequence[str] | None) -> list[tuple[str, int, Path]]:
    """(method, seed, model.zip) of every seed folder given (DIR or DIR/model.zip) or found under
    runs/seeds/<method>/seed<S>/."""
    paths = [Path(m) for m in models] if models else [Path(p) for p in sorted(glob.glob(SEEDS_GLOB))]
    out = []
    for p in paths:
        z = p if p.suffix == ".zip" else p / "model.zip"
        if not z.is_file():
            raise ValueError(f"{z}: no model.zip")
        d = z.parent
        seed = int(d.name[4:]) if d.name.startswith("seed") and d.name[4:].isdigit() else 0
        out.append((d.parent.name if d.name.startswith("seed") else d.name, seed, z.resolve()))
    return out


def run_figure(models: Sequence[str] | None) -> list[str]:
    """Evaluate the learned seeds on the held-out subset, write seeds.csv and the figure; return
    the gap-closed lines."""
    held = load_heldout()
    laws = {r["controller"]: r for r in held if r["kind"] == "law"}
    pts = [(r["peak_hub_accel_g"], r["mean_effort"]) for r in held if r["kind"] == "mpc" and r["lco_free_rate"] == 1.0]
    rows = [r for r in held if r["kind"] == "learned"]
    for method, seed, z in seed_models(models):
        try:
            # keyed by the model's bytes: a seed folder retrained in place is evaluated again
            digest = hashlib.sha256(z.read_bytes()).hexdigest()[:12]
            res = evaluate("heldout", f"seeds/{method}_seed{seed}_{digest}", [str(z)])
            # the kept JSON names the model by the path it was evaluated from: the same bytes moved
            m = res[str(z)] if str(z) in res else next(v for k, v in res.items() if k.endswith("model.zip"))
        except subprocess.CalledProcessError as e:  # e.g. a policy of another env: skipped, said why
            why = (e.stderr or "").strip().splitlines()
            print(f"skipped {z}: {why[-1] if why else e}", file=sys.stderr)
            continue
        f, law = front(laws, m["peak_hub_accel_g"])
        pf = mpc_front(pts, m["peak_hub_accel_g"])
        rows.append({"controller": f"{method}/seed{seed}", "kind": "learned", "method": method, "seed": seed,
                     "setting": "",
                     "limit_g": "", **m,
                     "front_effort": f, "front_law": law, "target_ratio": m["mean_effort"] / f if f == f else math.nan,
                     "mpc_front_effort": pf, "gap_closed": gap_closed(f, pf, m["mean_effort"])})
    write_csv_rows(HERE / "seeds.csv", HELD_FIELDS, rows)
    lines = gap_lines(rows)
    figure(held, rows, lines, HERE / "effort_vs_peak.png")
    figure(held, rows, lines, DOCS_FIGURE)  # the results page's copy (docs/results/realistic.md)
    return lines


def _mean_range(vals: Sequence[float], nd: int = 2) -> str:
    """mean (and with several values: median, min–max and how many are defined) of the defined values."""
    ok = sorted(v for v in vals if v == v)
    if not ok:
        return "undefined"
    s = f"{sum(ok) / len(ok):.{nd}f}"
    if len(vals) > 1:
        mid = len(ok) // 2
        med = ok[mid] if len(ok) % 2 else (ok[mid - 1] + ok[mid]) / 2
        s += f" (median {med:.{nd}f}, {ok[0]:.{nd}f}–{ok[-1]:.{nd}f}, {len(ok)} of {len(vals)} seeds defined)"
    return s


def gap_lines(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Per method: the gap closed, mean (min–max) over its seeds."""
    out = []
    for method in dict.fromkeys(r["method"] for r in rows):
        sel = [r for r in rows if r["method"] == method]
        out.append(f"{method}: {_mean_range([r['gap_closed'] for r in sel])}")
    return out


def figure(held: Sequence[Mapping[str, Any]], learned: Sequence[Mapping[str, Any]], lines: Sequence[str],
           path: Path) -> None:
    """Effort against steady peak on the held-out subset: laws and their front, the planner's
    limit_g front, the learned seeds per method, the gap-closed line."""
    import matplotlib.pyplot as plt

    from shimmy_env.plotstyle import save, series_colors

    laws = sorted((r for r in held if r["kind"] == "law"), key=lambda r: r["peak_hub_accel_g"])
    mpc = sorted((r for r in held if r["kind"] == "mpc"), key=lambda r: r["peak_hub_accel_g"])
    fig, ax = plt.subplots(figsize=(7.4, 5.0))
    ax.scatter([r["peak_hub_accel_g"] for r in laws], [r["mean_effort"] for r in laws], marker="s", color="0.45",
               label="laws (tuned)", zorder=3)
    xs, ys, best = [], [], math.inf
    for r in laws:
        best = min(best, r["mean_effort"])
        xs.append(r["peak_hub_accel_g"])
        ys.append(best)
    allx = [r["peak_hub_accel_g"] for r in [*held, *learned]]
    x_lo, x_hi = min(allx) * 0.9, max(allx) * 1.1
    ax.step([*xs, x_hi], [*ys, ys[-1]], where="post", color="0.45", lw=1.0, label="laws' front")
    ax.step([*xs, x_hi], [0.9 * y for y in [*ys, ys[-1]]], where="post", color="0.45", lw=0.8, ls=":",
            label="0.9 × laws' front")
    ok = [r for r in mpc if r["lco_free_rate"] == 1.0]
    pts = [(r["peak_hub_accel_g"], r["mean_effort"]) for r in ok]
    if pts:
        gx = sorted({p for p, _ in pts} | {x_hi})
        ax.plot(gx, [mpc_front(pts, x) for x in gx], color="C3", lw=1.2, label="mpc_oracle front (its LCO-free points)")
    settings = sorted(dict.fromkeys(r["setting"] for r in mpc), key=lambda st: -int(st.split("_s")[1].split("_")[0]))
    for marker, setting in zip("*Do", settings):  # the most samples (the chosen setting): stars
        sel = [r for r in mpc if r["setting"] == setting]
        ax.scatter([r["peak_hub_accel_g"] for r in sel], [r["mean_effort"] for r in sel], marker=marker, color="C3",
                   s=60 if marker == "*" else 30, label=f"mpc_oracle {setting.replace('_', ' ')}", zorder=4)
        for r in sel if marker == "*" else ():  # the limits of the chosen setting only (legibility)
            ax.annotate(f"{float(r['limit_g']):g} g", (r["peak_hub_accel_g"], r["mean_effort"]),
                        textcoords="offset points", xytext=(4, -10), fontsize=7, color="C3")
    methods = list(dict.fromkeys(r["method"] for r in learned))
    for c, method in zip(series_colors(max(len(methods), 1)), methods):
        sel = [r for r in learned if r["method"] == method]
        ax.scatter([r["peak_hub_accel_g"] for r in sel], [r["mean_effort"] for r in sel], marker="^", color=c,
                   label=f"{method} ({len(sel)} seed{'s' if len(sel) > 1 else ''})", zorder=5)
    ys_all = [r["mean_effort"] for r in [*mpc, *learned]] + [y for y in ys if y < 0.7]
    y_lo, y_hi = min(ys_all) * 0.95, max(ys_all) * 1.08
    above = [f"{r['controller']} {r['mean_effort']:.3f} at {r['peak_hub_accel_g']:.3f} g" for r in laws
             if r["mean_effort"] > y_hi]
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)
    if x_hi / x_lo > 4:
        ax.set_xscale("log")
        ticks = [t for t in (0.2, 0.25, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0) if x_lo <= t <= x_hi]
        ax.set_xticks(ticks)
        ax.set_xticklabels([f"{t:g}" for t in ticks])
        ax.xaxis.set_minor_formatter(plt.NullFormatter())
    ax.set_xlabel("steady peak hub acceleration [g]")
    ax.set_ylabel("mean effort [-]")
    ax.set_title(f"{ENV}, held-out subset (64 episodes)")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    text = "gap closed toward mpc_oracle, (front − effort) / (front − mpc front): " + "; ".join(lines)
    if above:
        text += "\nabove the axes: " + "; ".join(above)
    fig.tight_layout(rect=(0.0, 0.07 if above else 0.04, 1.0, 1.0))
    fig.text(0.01, 0.01, text, fontsize=6, wrap=True)
    save(fig, path)
    plt.close(fig)


def show() -> str:
    """The README's tables from sweep.csv, heldout.csv and seeds.csv."""
    out = ["sweep (tuning subset, 24 episodes):",
           "| horizon | samples | iterations | LCO-free | mean effort | steady peak [g] | rms [g] | cost |",
           "|---|---|---|---|---|---|---|---|"]
    for r in read_csv_rows(HERE / "sweep.csv", SWEEP_FIELDS):
        out.append(f"| {r['horizon']} | {r['samples']} | {r['iterations']} | {100 * float(r['lco_free_rate']):.1f} % | "
                   f"{float(r['mean_effort']):.4f} | {float(r['peak_hub_accel_g']):.3f} | "
                   f"{float(r['rms_hub_accel_g']):.3f} | {float(r['cost']):.1f} |")
    out.append(f"chosen: horizon, samples, iterations = {chosen_from_csv()}")
    out += ["", "held-out subset (64 episodes):",
            "| controller | LCO-free | mean effort | steady peak [g] | rms [g] | cost | laws' front | target ratio "
            "| mpc front | gap closed |", "|---|---|---|---|---|---|---|---|---|---|"]
    rows = load_heldout()
    if (HERE / "seeds.csv").is_file():
        rows += [r for r in ({k: (float(v) if k in (*METRICS, "front_effort", "target_ratio", "mpc_front_effort",
                                                      "gap_closed") else v) for k, v in r.items()}
                             for r in read_csv_rows(HERE / "seeds.csv", HELD_FIELDS)) if r["controller"] != SHIPPED]
    for r in rows:
        name = r["controller"] if r["kind"] == "mpc" else (
            f"{r['method']} seed {r['seed']}" if r["kind"] == "learned" and r["controller"] != SHIPPED
            else r["controller"])
        out.append(f"| `{name}` | {100 * r['lco_free_rate']:.1f} % | {r['mean_effort']:.3f} | "
                   f"{r['peak_hub_accel_g']:.3f} | {r['rms_hub_accel_g']:.3f} | {r['cost']:.1f} | "
                   f"{r['front_effort']:.3f} | {r['target_ratio']:.3f} | {r['mpc_front_effort']:.3f} | "
                   f"{r['gap_closed']:.2f} |")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.mpc_oracle", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the evaluations (kept JSONs reused) and write the CSVs")
    r.add_argument("--stage", choices=("sweep", "heldout", "all"), default="all")
    r.add_argument("--chosen-limits", type=lambda t: tuple(float(v) for v in t.split(",")), default=CHOSEN_ORDER,
                   help="limit_g values [g] of the chosen setting on the held-out subset (default "
                        f"{','.join(f'{v:g}' for v in CHOSEN_ORDER)})")
    fg = sub.add_parser("figure", help="evaluate the learned seeds, write seeds.csv and the figure")
    fg.add_argument("--models", nargs="*", help=f"seed folders or model.zip files (default {SEEDS_GLOB})")
    sub.add_parser("show", help="print the tables")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "run":
            if args.stage in ("sweep", "all"):
                chosen, lines = run_sweep()
                print("\n".join(lines))
            if args.stage in ("heldout", "all"):
                print(f"wrote {run_heldout(chosen_from_csv(), args.chosen_limits)}")
        elif args.cmd == "figure":
            print("gap closed: " + "; ".join(run_figure(args.models)))
            print(f"wrote {HERE / 'seeds.csv'} and {HERE / 'effort_vs_peak.png'}")
        else:
            print(show())
    except (ValueError, subprocess.CalledProcessError) as e:
        print(f"mpc_oracle: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
