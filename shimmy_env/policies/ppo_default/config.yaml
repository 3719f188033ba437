NLGShimmy-v0:
  n_timesteps: 6000000
  policy: MlpPolicy
  n_envs: 32
  normalize: '{''norm_obs'': True, ''norm_reward'': False}'
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=-1.0)
  env_kwargs:
    speed_range_kmh:
    - 10.0
    - 310.0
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
  checkpoint_freq: 1000000
  max_wall_time_s: 880.0
  runs_dir: runs
  progress_bar: true
  eval:
    freq: 1000000
    speeds_kmh:
    - 10.0
    - 150.0
    - 300.0
    free_plays_rad:
    - 0.0005
    - 0.01
    ic_scales:
    - 1.0
    - -5.0
