# Realistic-track ablation 'fs16_effort1.0_deadband0.35' (pretrained/realistic_study.md, tuning grid): the
# ppo_realistic_from_cmax config (ppo_realistic before the warm start) with: frame_stack: 16; effort: 1.0; deadband: 0.35.
# Train: shimmy-env train --config configs/realistic_ablation/fs16_effort1.0_deadband0.35.yaml --seed S
NLGShimmy-v0:
  n_timesteps: 2.5e+6
  policy: MlpPolicy
  n_envs: 32
  frame_stack: 16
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
    actuator_tau_s: 0.015
    c_min: 20.0
    observation_mode: sensor
    encoder_bits: 16
    sensor_noise:
      hub_accel_g: 0.005
      theta_rad: 5.0e-5
      theta_dot_radps: 3.0e-3
    track_rms_m: 3.0e-5
    track_length_m: 1.0
    speed_range_kmh: [10.0, 310.0]
    reward:
      oscillation: 10.0
      acceleration: 2.0
      accel_ref_g: 1.0
      effort: 1.0
      deadband: 0.35
      cap: 3.0
shimmy_env:
  algo: ppo
  seed: 0
  vec_env: batched
  max_episode_steps: 1000
  init_action: 1.0
  checkpoint_freq: 1000000
  max_wall_time_s: 1800.0
  eval:
    freq: 1000000
    speeds_kmh: [10.0, 150.0, 300.0]
    free_plays_rad: [5.0e-4, 1.0e-2]
    ic_scales: [1.0, -5.0]
