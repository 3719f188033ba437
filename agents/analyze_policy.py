"""What a trained damping policy does: C_Sh(t) against theta(t), and simple statistics.

    python -m agents.analyze_policy shimmy_env/policies/ppo_default/model.zip --out docs/results/v0

Writes ``policy_behaviour.png`` (theta/theta_fp and C_Sh over time at a few speeds, and a
zoom on the first 0.3 s), ``policy_behaviour.json`` (statistics below) and prints them.

Statistics per episode (5 s, paper IC x scale, one free play):

* ``mean_c`` / ``steady_mean_c``: mean C_Sh over the episode / the last 1 s;
* ``frac_off`` / ``frac_full``: share of steps with C_Sh < 5 % / > 95 % of C_max (bang-bang);
* ``dissipative_share``: of the damper's "on" steps (C_Sh > C_max / 2), the share with
  theta * theta' > 0 (swivel moving away from centre) -- the phase a skyhook / clipped
  law damps in;
* ``steady_theta_abs``: max |theta| over the last 1 s [rad] (absolute: the policy does not
  observe theta_fp).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

DT = 2e-3


def rollout(policy: Any, speed_kmh: float, free_play_rad: float, ic_scale: float, steps: int = 2500
            ) -> dict[str, np.ndarray]:
    """One deterministic episode; per-step theta, theta', C_Sh (after the step)."""
    import gymnasium as gym

    from shimmy_env import ENV_ID
    from shimmy_env.envs.layout import X_THETA, X_THETA_DOT

    env = gym.make(ENV_ID, max_episode_steps=steps)
    obs, _ = env.reset(seed=0, options={"speed_kmh": speed_kmh, "free_play_rad": free_play_rad,
                                        "ic_scale": ic_scale})
    core = env.unwrapped.core  # type: ignore[attr-defined]
    th, thd, c = [], [], []
    state = None  # the policy's recurrent state (a frame-stacked model's frame buffer)
    for k in range(steps):
        # state and command at the decision instant
        x = core.states()[0]
        th.append(float(x[X_THETA]))
        thd.append(float(x[X_THETA_DOT]))
        a, state = policy.predict(obs[None], state, np.array([k == 0]), True)
        obs, _, term, trunc, info = env.step(np.asarray(a)[0])
        c.append(float(info["C_Sh"]))
        if term or trunc:
            break
    env.close()
    return {"t": np.arange(len(c)) * DT, "theta": np.array(th), "theta_dot": np.array(thd), "c": np.array(c)}


def stats(tr: dict[str, np.ndarray], c_max: float = 200.0) -> dict[str, float]:
    c, th, thd = tr["c"], tr["theta"], tr["theta_dot"]
    last = tr["t"] >= tr["t"][-1] - 1.0 + DT / 2
    on = c > c_max / 2
    return {
        "mean_c": float(c.mean()),
        "steady_mean_c": float(c[last].mean()),
        "frac_off": float(np.mean(c < 0.05 * c_max)),
        "frac_full": float(np.mean(c > 0.95 * c_max)),
        "dissipative_share": float(np.mean(th[on] * thd[on] > 0)) if on.any() else float("nan"),
        "steady_theta_abs": float(np.abs(th[last]).max()),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", help="SB3 model .zip (vecnormalize.pkl next to it is used)")
    ap.add_argument("--out", default=".", help="output directory")
    ap.add_argument("--speeds", default="10,100,200,300", help="speeds [km/h]")
    ap.add_argument("--free-play", type=float, default=5e-4, help="free play [rad]")
    ap.add_argument("--ic", type=float, default=1.0, help="IC scale (x paper IC)")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(1)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shimmy_env.control import make_controller

    pol = make_controller(args.model)
    speeds = [float(v) for v in args.speeds.split(",")]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fp = args.free_play
    traces = {v: rollout(pol, v, fp, args.ic) for v in speeds}
    table: dict[str, Any] = {"model": args.model, "free_play_rad": fp, "ic_scale": args.ic, "episodes": {}}
    for v, tr in traces.items():
        table["episodes"][f"{v:g}"] = stats(tr)
    # large-IC episodes and the largest free play, for the statistics only
    for v in speeds:
        for f, s in ((fp, 5.0), (1e-2, 1.0), (1e-2, -5.0)):
            table["episodes"][f"{v:g}@fp={f:g},ic={s:g}"] = stats(rollout(pol, v, f, s))

    fig, axes = plt.subplots(len(speeds), 2, figsize=(11, 2.3 * len(speeds)), dpi=100, squeeze=False,
                             gridspec_kw={"width_ratios": [2, 1]})
    for row, (v, tr) in zip(axes, traces.items()):
        for ax, tmax in zip(row, (tr["t"][-1], 0.3)):
            m = tr["t"] <= tmax
            ax.plot(tr["t"][m], tr["theta"][m] / fp, color="C0", lw=0.8)
            ax.set_ylabel(r"$\theta/\theta_{fp}$", color="C0")
            ax.axhline(0.25, color="C0", ls=":", lw=0.8)
            ax.axhline(-0.25, color="C0", ls=":", lw=0.8)
            ax2 = ax.twinx()
            ax2.plot(tr["t"][m], tr["c"][m], color="C3", lw=0.6, alpha=0.8)
            ax2.set_ylim(-5, 210)
            ax2.set_ylabel(r"$C_{Sh}$ [N m s/rad]", color="C3")
            ax.set_title(f"{v:g} km/h, $\\theta_{{fp}}$={fp:g}, IC x{args.ic:g}"
                         + ("" if tmax != 0.3 else " (first 0.3 s)"), fontsize=9)
            ax.set_xlabel("t [s]")
        # symlog view of the decay on the long panel
        row[0].set_yscale("symlog", linthresh=1e-3)
    fig.tight_layout()
    fig.savefig(out / "policy_behaviour.png")
    plt.close(fig)
    (out / "policy_behaviour.json").write_text(json.dumps(table, indent=2))
    print(f"{'episode':>28} {'mean C':>7} {'steady C':>8} {'off':>5} {'full':>5} {'diss.':>5} {'steady |th|':>11}")
    for k, s in table["episodes"].items():
        print(f"{k:>28} {s['mean_c']:7.1f} {s['steady_mean_c']:8.1f} {s['frac_off']:5.2f} {s['frac_full']:5.2f} "
              f"{s['dissipative_share']:5.2f} {s['steady_theta_abs']:11.2e}")
    print(f"wrote {out / 'policy_behaviour.png'}, {out / 'policy_behaviour.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
