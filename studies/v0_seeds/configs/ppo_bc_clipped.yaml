# v0 experiment (issue #11's v0 seed target; not adopted): the packaged ppo config warm-started from the
# full-state clipped-optimal law (shimmy_env.pretrain: controller clipped, 4e5 demonstration env-steps,
# 3e5 critic warm-up steps), max_wall_time_s 1800.  Default grid, seeds 0 / 1: 97.6 / 95.3 % suppressed at
# effort 0.258 / 0.265 (the cloning fit is poor: 29 % of the actions within 5 % of the law's).
# Train: shimmy-env train --config configs/ppo_bc_clipped.yaml --seed S
NLGShimmy-v0:
  n_timesteps: 6.0e+6
  policy: MlpPolicy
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
  pretrain:
    controller: clipped
