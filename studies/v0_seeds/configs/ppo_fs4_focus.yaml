# v0 experiment (README "On the held-out grid"): configs/ppo_fs4.yaml plus a reset focus, a
# quarter of the training episodes drawn from 250-310 km/h x 5e-4-1.5e-3 rad x ICs 2-10x (the
# corner where ppo_fs4's seed 1 held C_Sh ~150 on the large limit cycle; about 1.5 % of the
# episodes without the focus).  Chosen by the rule "every seed >= 99.5 % on the default grid, then the lowest mean
# effort" among focus fractions 0.1 and 0.25 and 0.25 with gamma 0.998: the only config that passes.
# Default grid: 100 / 99.7 / 99.9 % for seeds 0 / 1 / 2 (effort 0.565 / 0.345 / 0.299);
# held-out: 100 / 99.6 / 100 % (0 / 3 / 0 missed, effort 0.559 / 0.353 / 0.301).
# Seeds 3-7, trained after the choice: 100 % on both grids, but seeds 5 and 6 never leave C_max
# (effort 1.000; held-out effort of seeds 3 / 4 / 7: 0.348 / 0.344 / 0.386).
# configs/ppo_fs4_focus_bounded.yaml (this config plus shimmy_env.bound_actions) fixes that.
# Not the packaged `ppo` config: the shipped ppo_default was trained by that one, and it stays.
# Train: shimmy-env train --config configs/ppo_fs4_focus.yaml --seed S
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
