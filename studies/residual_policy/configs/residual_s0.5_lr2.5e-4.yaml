# Residual policy on the speed-scheduled ramp, correction scale 0.5, learning rate 2.5e-4 (10 x
# ppo_realistic's; the study's third variant, added by the rule's amendment): a delta candidate of the
# packaged ppo_realistic (shimmy_env/configs/ppo_realistic.yaml), written out in full.
# Study: studies/residual_policy/README.md (the rule was written before any run of it).
# Train:    shimmy-env train --config studies/residual_policy/configs/residual_s0.5_lr2.5e-4.yaml --seed S
# Evaluate: shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid tuning --controllers RUN/model.zip
# Numbers in YAML: write 1.0e+6, not 1e6 (PyYAML reads 1e6 as a string).
#
# What differs from ppo_realistic and why:
# * shimmy_env.residual: env action = clip(law + 0.5 * clip(policy, -1, 1), -1, 1) with the law
#   ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200 (the ramp tuned on the
#   realistic tuning grid by agents.ramp_tuning with the speed schedule; held out 0.442 effort at a
#   0.380 g steady peak, the law that dominates ppo_realistic).  The policy's action output layer
#   starts at zero, so the untrained policy is the law exactly; the correction moves C_Sh by at most
#   45 N m s/rad.
# * critic_env_steps 1e6 (as ppo_realistic's warm-up): the critic first learns the law's returns
#   with the actor frozen, so the first actor updates follow a fitted value function.
# * no pretrain (the residual starts as its law; no cloning) and no init_action (the output is zero).
# * learning_rate 2.5e-4: with 2.5e-5 the validation effort of seed 0 of both other variants moved
#   from 0.431 (the law) to 0.434 in 1.5e6 env-steps after the warm-up, i.e. the correction hardly
#   grew from zero.
# Everything else (reward, 4 sensor frames, gamma 0.998, 5-s episodes, 2.5e6 env-steps) is
# ppo_realistic's.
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
  learning_rate: 2.5e-4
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
      effort: 0.75
      deadband: 0.5
      cap: 3.0
shimmy_env:
  algo: ppo
  seed: 0
  vec_env: batched
  max_episode_steps: 2500
  checkpoint_freq: 1000000
  max_wall_time_s: 1800.0
  eval:
    freq: 1000000
    speeds_kmh: [10.0, 150.0, 300.0]
    free_plays_rad: [5.0e-4, 1.0e-2]
    ic_scales: [1.0, -5.0]
  residual:
    controller: "ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200"
    scale: 0.5
    critic_env_steps: 1.0e+6
