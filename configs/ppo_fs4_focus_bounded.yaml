# v0 config (README "A reset focus"): configs/ppo_fs4_focus.yaml plus shimmy_env.bound_actions, which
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
NLGShimmy-v0:
  n_timesteps: 6.0e+6
  policy: MlpPolicy
  frame_stack: 4
  n_envs: 32
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
  env_kwargs:
    speed_range_kmh: [10.0, 310.0]
    focus:
      fraction: 0.25
      speed_range_kmh: [250.0, 310.0]
      free_play_range_rad: [5.0e-4, 1.5e-3]
      ic_scale_range: [2.0, 10.0]
    reward:
      oscillation: 10.0
      acceleration: 2.0
      accel_ref_g: 0.1
      effort: 0.3
      deadband: 0.05
      cap: 20.0
shimmy_env:
  bound_actions: true
  algo: ppo
  seed: 0
  vec_env: batched
  max_episode_steps: 1000
  init_action: 1.0
  checkpoint_freq: auto
  max_wall_time_s: 1800.0
  eval:
    freq: 1000000
    speeds_kmh: [10.0, 150.0, 300.0]
    free_plays_rad: [5.0e-4, 1.0e-2]
    ic_scales: [1.0, -5.0]
