"""Tables, target ratios, multipliers and the figure of the Lagrangian-PPO study (README.md).

Two commands::

    # the cost rates of laws on the training episodes (the limits of the Rule)
    python -m studies.lagrangian_ppo rates

    # results.csv, the figure and the README's tables from one evaluate --json run per grid
    python -m studies.lagrangian_ppo tables --tuning runs/lagrangian/eval_tuning.json \\
        --heldout runs/lagrangian/eval_heldout.json --runs runs/lagrangian

The target ratio, the laws' front and the choice are the residual study's
(:mod:`studies.residual_policy`, the same rule), with this study's seeds
(``<variant>/seed<S>/model.zip``).
"""

from __future__ import annotations

import argparse
import csv
import json
import re
from pathlib import Path
from typing import Any

from studies.residual_policy.__main__ import FIELDS, report, rows_of

HERE = Path(__file__).resolve().parent
METHOD = "lagrangian"
SEED_RE = re.compile(r"(?P<variant>law|loose)/seed(?P<seed>\d+)/model\.zip$")
#: The laws whose cost rates on the training episodes set the limits (the base law first).
RATE_LAWS = ("ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200",
             "onoff:threshold=0.02,speed_exponent=2,ref_speed_kmh=150,max_threshold=0.02", "passive:200")


def training_rates(law: str, episodes: int = 4, seed: int = 0) -> list[list[float]]:
    """The per-step rates of ``cost_contact`` and ``cost_hub_accel_excess`` of ``law`` on the
    training episodes of ppo_realistic (its env, 32 envs, 5-s episodes, seed ``seed``), one row
    per 5-s episode of every env: the law drives the env through a residual wrapper whose
    correction is held at zero."""
    import numpy as np
    import yaml

    from shimmy_env.resources import config_dir
    from shimmy_env.train import config as cfgmod
    from shimmy_env.train.envs import build_train_env
    from shimmy_env.train.lagrangian import find_wrapper

    raw = yaml.safe_load((config_dir() / "ppo_realistic.yaml").read_text())
    s = raw["shimmy_env"]
    s.pop("pretrain")
    s.pop("init_action")
    s["residual"] = {"controller": law, "scale": 0.25}
    s["constrained"] = {"costs": {"cost_contact": {"limit": 0.0}, "cost_hub_accel_excess": {"limit": 0.0}}}
    cfg = cfgmod.validate(raw, "rates")
    venv = build_train_env(cfg, seed)
    wrapper = find_wrapper(venv)
    assert wrapper is not None
    venv.reset()
    zero = np.zeros((venv.num_envs, 1), np.float32)
    out = []
    for _ in range(episodes):
        for _ in range(cfg.settings.max_episode_steps):
            venv.step(zero)
        sums, steps = wrapper.pop_sums()
        out.append([float(v) for v in sums / steps])
    venv.close()
    return out


def multipliers(runs: Path) -> list[dict[str, Any]]:
    """Per seed run under ``runs/<variant>/seed<S>``: the last multipliers and rates, the
    number of updates and the training wall time [s] (meta.json, constrained.csv)."""
    out = []
    for card in sorted(runs.glob("*/seed*/model_card.json")):  # the finished runs
        run = card.parent
        meta = json.loads((run / "meta.json").read_text())
        with (run / "constrained.csv").open() as f:
            last = list(csv.DictReader(f))[-1]
        out.append({"variant": run.parent.name, "seed": int(run.name.removeprefix("seed")),
                    "updates": meta["constrained"]["updates"], "wall_time_s": meta["wall_time_s_total"],
                    **{k: float(v) for k, v in last.items() if k != "num_timesteps"}})
    return out


def multipliers_figure(runs: Path, path: Path) -> None:
    """The multipliers and the cost rates against the env-steps, every seed run of ``runs``."""
    import matplotlib.pyplot as plt

    from shimmy_env.plotstyle import save, series_colors

    fig, axes = plt.subplots(2, 2, figsize=(9.0, 5.6), sharex=True)
    csvs = sorted(f.parent / "constrained.csv" for f in runs.glob("*/seed*/model_card.json"))
    for c, f in zip(series_colors(len(csvs)), csvs):
        with f.open() as fh:
            rows = list(csv.DictReader(fh))
        x = [int(r["num_timesteps"]) / 1e6 for r in rows]
        label = f"{f.parent.parent.name} {f.parent.name}"
        for j, cost in enumerate(("cost_contact", "cost_hub_accel_excess")):
            axes[0, j].plot(x, [float(r[f"lambda_{cost}"]) for r in rows], color=c, lw=0.9, label=label)
            axes[1, j].plot(x, [float(r[f"rate_{cost}"]) for r in rows], color=c, lw=0.7)
    for j, (cost, limits) in enumerate((("cost_contact", (2.5e-3, 3.0e-3)),
                                        ("cost_hub_accel_excess", (1.2e-2, 1.4e-2)))):
        axes[0, j].set_title(f"lambda of {cost}")
        axes[1, j].set_title(f"rate of {cost} [per step]")
        for lim in limits:
            axes[1, j].axhline(lim, color="0.3", ls=":", lw=0.8)  # the two variants' limits
        axes[1, j].set_ylim(0.0, 2.5 * max(limits))  # the first updates' windows hold only initial transients
        axes[1, j].set_xlabel("env-steps [1e6] (critic warm-up, actor frozen, to 1)")
    axes[0, 0].legend(fontsize=7)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("rates", help="the laws' cost rates on the training episodes")
    t = sub.add_parser("tables", help="results.csv, the figure and the README's tables")
    t.add_argument("--tuning", type=Path, required=True, help="evaluate --json output on the tuning grid")
    t.add_argument("--heldout", type=Path, required=True, help="evaluate --json output on the held-out grid")
    t.add_argument("--runs", type=Path, required=True, help="folder of <variant>/seed<S>/ run directories")
    t.add_argument("--out", type=Path, default=HERE, help="folder of results.csv and the figure")
    args = ap.parse_args()
    if args.cmd == "rates":
        for law in RATE_LAWS:
            per_episode = training_rates(law)
            mean = [sum(c) / len(per_episode) for c in zip(*per_episode)]
            print(f"{law}: contact {mean[0]:.3g}, hub-acceleration excess {mean[1]:.3g} per step "
                  f"(per 5-s episode: {[[round(v, 5) for v in row] for row in per_episode]})")
        return
    rows = [*rows_of("tuning", json.loads(args.tuning.read_text()), SEED_RE, METHOD),
            *rows_of("heldout", json.loads(args.heldout.read_text()), SEED_RE, METHOD)]
    report(rows, args.out, METHOD, FIELDS)
    multipliers_figure(args.runs, args.out / "multipliers.png")
    print("\nmultipliers at the end of training (last update), training wall time:")
    for m in multipliers(args.runs):
        print(f"{m['variant']} seed {m['seed']}: {m['updates']} updates, lambda_contact "
              f"{m['lambda_cost_contact']:.3f} (rate {m['rate_cost_contact']:.3g}), lambda_hub "
              f"{m['lambda_cost_hub_accel_excess']:.3f} (rate {m['rate_cost_hub_accel_excess']:.3g}), "
              f"{m['wall_time_s']:.0f} s")


if __name__ == "__main__":
    main()
