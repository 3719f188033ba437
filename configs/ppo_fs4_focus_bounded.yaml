# v0 config (docs/results/v0.md "A reset focus"): studies/v0_seeds/configs/ppo_fs4_focus.yaml plus shimmy_env.bound_actions, which
# pulls PPO's action mean back into [-1, 1] after every update (docs/training.md).  Without it, two of
# ppo_fs4_focus's eight seeds never left C_max: their means sat at about 1.5-1.7 with a standard deviation
# of 0.07, so every sample was clipped to C_max and PPO's gradient was noise.
# Rule, written before the runs: seeds 5 and 6 (the collapsed ones) first, then seeds 0-4 and 7; adopted
# as this file if every seed is >= 99.5 % on the default grid with effort < 0.9.
# Default grid, seeds 0-7: 100 / 99.8 / 99.8 / 99.7 / 99.8 / 100 / 100 / 100 %, effort 0.342 / 0.363 /
# 0.389 / 0.387 / 0.321 / 0.350 / 0.399 / 0.346.
# Held-out (reported after the choice): 99.6-100 % of C_max's suppression (0-3 of 696 missed), effort
# 0.325-0.401, mean 0.364, median 0.359.  Training: 286-313 s per seed for 6e6 env-steps, two runs
# sharing the 2 cores.
# Not the packaged `ppo` config: the shipped ppo_default was trained by that one, and it stays.
# Train: shimmy-env train --config configs/ppo_fs4_focus_bounded.yaml --seed S
# A delta over the packaged ppo config (shimmy_env/configs/ppo.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo
NLGShimmy-v0:
  frame_stack: 4
  env_kwargs:
    focus:
      fraction: 0.25
      speed_range_kmh: [250.0, 310.0]
      free_play_range_rad: [5.0e-4, 0.0015]
      ic_scale_range: [2.0, 10.0]
shimmy_env: {bound_actions: true, max_wall_time_s: 1800.0}
