# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Quickstart
#
# Make the environment, run two passive dampers and the shipped PPO policy at the paper's
# Fig. 9 operating point (150 km/h, torsional free play 5e-4 rad, the paper's initial
# condition), and plot the swivel angle and the damper coefficient of the three runs.
#
# This file is a [jupytext](https://jupytext.readthedocs.io) percent script: run it with
# `python docs/quickstart.py` (CI does, in `make docs`), or open it as a notebook with
# `jupytext --to notebook docs/quickstart.py`.  The shipped policy needs the `[train]` extra
# (stable-baselines3, torch).

# %%
from __future__ import annotations

import os
from pathlib import Path

import gymnasium as gym
import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import shimmy_env  # noqa: E402, F401  (registers NLGShimmy-v0)
from shimmy_env.control import make_controller  # noqa: E402

# %% [markdown]
# ## The environment
#
# One step is one control period (2 ms); the action in [-1, 1] maps to the damper
# coefficient C_Sh in [0, 200] N m s/rad.  `reset` options fix the operating point.

# %%
env = gym.make("NLGShimmy-v0")
POINT = {"speed_kmh": 150.0, "free_play_rad": 5e-4, "ic_scale": 1.0}
print(env.observation_space, env.action_space)


def run(controller: object, seed: int = 0) -> dict[str, np.ndarray]:
    """One episode (2 s) with ``controller.predict``; per-step time, |theta| max, C_Sh, reward."""
    obs, info = env.reset(seed=seed, options=POINT)
    rows = []
    done = False
    while not done:
        action, _ = controller.predict(obs, deterministic=True)  # type: ignore[attr-defined]
        obs, reward, terminated, truncated, info = env.step(action)
        rows.append((info["time_s"], info["theta_absmax_rad"], info["C_Sh"], reward))
        done = terminated or truncated
    t, theta, c_sh, r = (np.array(col) for col in zip(*rows))
    return {"t": t, "theta": theta, "c_sh": c_sh, "reward": r}


# %% [markdown]
# ## Baselines and the shipped policy
#
# `make_controller` builds a controller from a spec string: `passive:<C_Sh>` is a constant
# damper; `ppo_default` is the PPO policy shipped inside the package (its model card and
# normalisation statistics load without unpickling anything).

# %%
controllers = {name: make_controller(name) for name in ("passive:50", "passive:150", "ppo_default")}
runs = {name: run(c) for name, c in controllers.items()}
for name, r in runs.items():
    last = r["t"] > r["t"][-1] - 1.0
    print(f"{name:12s} return {r['reward'].sum():9.2f}   max|theta| last 1 s {r['theta'][last].max():.2e} rad   "
          f"mean C_Sh {r['c_sh'].mean():6.1f} N m s/rad")

# %% [markdown]
# ## Comparison
#
# Passive C_Sh = 50 leaves a limit cycle (paper Fig. 9); 150 suppresses it; the policy
# suppresses it with less damping on average.

# %%
fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True, dpi=100)
for name, r in runs.items():
    ax1.plot(r["t"], r["theta"] * 1e3, label=name)
    ax2.plot(r["t"], r["c_sh"], label=name)
ax1.axhline(0.25 * POINT["free_play_rad"] * 1e3, color="k", lw=0.8, ls=":", label="suppressed: 1/4 free play")
ax1.set_ylabel("max |theta| per step [mrad]")
ax1.set_yscale("log")
ax1.legend(fontsize=8)
ax2.set_ylabel("C_Sh [N m s/rad]")
ax2.set_xlabel("time [s]")
fig.suptitle("150 km/h, free play 5e-4 rad, paper initial condition")
fig.tight_layout()
here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
out = here / "assets" / "quickstart_comparison.png"
out.parent.mkdir(parents=True, exist_ok=True)
# no version or date in the PNG: the same run writes the same bytes (make docs leaves the checkout clean)
fig.savefig(out, metadata={"Software": None})
print("wrote", out)
