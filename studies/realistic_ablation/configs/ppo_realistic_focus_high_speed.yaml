# Realistic-track ablation 'ppo_realistic_focus_high_speed' (pretrained/realistic_study.md "A fifth look"): the packaged
# ppo_realistic config (the fourth round's) with a reset focus, a quarter of the training episodes
# drawn from 250-310 km/h x 3e-3-1e-2 rad (where the worst steady peaks are), ICs as usual.
# A diagnostic declared before its runs, not a candidate for shipping: does training emphasis there
# lower the per-episode peak against passive C_max?  Tuning grid: 100 / 100 / 100 % at effort
# 0.465 / 0.464 / 0.459 (packaged: 0.472 / 0.479 / 0.470), worst steady peak 0.36 / 0.35 / 0.36 g;
# median per-episode peak / passive C_max's 1.08 / 1.06 / 1.09 (packaged 1.06 / 1.06 / 1.07): no.
# Train: shimmy-env train --config configs/realistic_ablation/ppo_realistic_focus_high_speed.yaml --seed S
NLGShimmy-v0:
  n_timesteps: 2.5e+6
  policy: MlpPolicy
  n_envs: 32
  frame_stack: 4
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.998
  gae_lambda: 0.95
  learning_rate: 2.5e-5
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
    focus:
      fraction: 0.25
      speed_range_kmh: [250.0, 310.0]
      free_play_range_rad: [3.0e-3, 1.0e-2]
      ic_scale_range: [0.05, 5.0]
    reward:
      oscillation: 10.0
      acceleration: 2.0
      accel_ref_g: 1.0
      effort: 0.75
      deadband: 0.5
      cap: 3.0
shimmy_env:
  algo: ppo
  seed: 0
  vec_env: batched
  max_episode_steps: 2500
  init_action: 1.0
  checkpoint_freq: 1000000
  max_wall_time_s: 1800.0
  eval:
    freq: 1000000
    speeds_kmh: [10.0, 150.0, 300.0]
    free_plays_rad: [5.0e-4, 1.0e-2]
    ic_scales: [1.0, -5.0]
  pretrain:
    controller: "onoff:threshold=0.02,speed_exponent=2,ref_speed_kmh=150,max_threshold=0.02"
    critic_env_steps: 1.0e+6
    target_scale: 1.5
