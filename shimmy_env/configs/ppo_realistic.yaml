# PPO on the realistic track (NLGShimmyRealistic-v0's settings spelled out as NLGShimmy-v0 env_kwargs,
# so the model card records every value): by name --config ppo_realistic.
# Evaluate with: shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid heldout --controllers PATH/model.zip
# Numbers in YAML: write 1.0e+6, not 1e6 (PyYAML reads 1e6 as a string).
#
# What differs from the v0 recipe as it stood when this config was tuned (ppo.yaml until 2026-12-24;
# since then ppo.yaml also stacks 4 frames, with a reset focus and bound_actions) and why (the
# repository's docs/results/realistic.md and studies/realistic_rounds/README.md):
# * env_kwargs: the NLGShimmyRealistic-v0 preset (shimmy_env/envs/realistic.py): MR damper lag
#   15 ms, c_min 20, sensor observations (16-bit encoder, gyro, accelerometer noise), runway track
#   irregularity 3e-5 m rms.  A test checks that these stay equal to the preset.
# * frame_stack 4: the sensors give no y, y', Delta and the lag hides the applied damping's effect
#   for ~15 ms; four 2 ms frames let the policy see the oscillation's phase and growth.
# * reward deadband 0.5 (v0: 0.05): under the runway excitation even passive C_max keeps a forced
#   swivel response of a few tenths of theta_fp; with v0's deadband that response is penalised
#   everywhere and more damping always lowers it, so the v0 recipe holds C_max (the issue's run:
#   mean effort 0.997).  The LCO criterion is sustained contact (|theta| > theta_fp), not 0.25 theta_fp.
# * cap 3 (v0: 20) and acceleration 2: a contact limit cycle (rho ~ 1.2-2) must cost far more than
#   C_max's effort term; with cap 20 and acceleration 0.5 (pilot, 1.5e6 steps) PPO settled on low
#   damping with limit cycles at 70-160 km/h (70 % LCO-free on the tuning grid, effort 0.575).
#   init_action 1.0 (the output bias before the cloning) starts from passive C_max.
# * effort 0.75 (tuning grid, 3 seeds x 2.5e6 steps each; effort, LCO-free): 0.5 -> 0.640-0.766,
#   100 %; 0.75 -> 0.532-0.643, 100 %; 1.0 -> 0.414-0.487, 98.8-100 % (misses at theta_fp = 5e-4,
#   which the policy cannot observe); 1.0 with deadband 0.7 -> 0.379-0.413, 94.7-99.6 %.
# * the imitation warm start (shimmy_env.pretrain; studies/realistic_rounds/README.md, "A third
#   round"): scored by this
#   reward on these training episodes, the tuned laws beat every seed of PPO started from passive
#   C_max (python -m studies.training_reward), so PPO stopped short of the reward's better solutions.
#   In the third round the policy first cloned onoff:threshold=0.02 (4e5 demonstration env-steps),
#   the critic learnt for 1e6 env-steps with the actor frozen, then PPO fine-tuned with learning_rate 5e-5
#   (3e-4 and 1e-4 gave up LCO-freedom for effort: 82.6-84.0 % and 90.3 % on the tuning grid),
#   gamma 0.998 and 5-s training episodes (max_episode_steps 2500: a 1-s discount horizon instead
#   of 0.2 s, against limit cycles that grow over seconds).  Chosen on the tuning grid, 3 seeds:
#   every seed >= 99.5 % LCO-free, then the lowest mean effort: 99.9 / 100 / 100 % at 0.416 /
#   0.397 / 0.417 (PPO from C_max, studies/realistic_ablation/configs/ppo_realistic_from_cmax.yaml:
#   100 / 100 / 100 % at 0.532 / 0.643 / 0.564).  That config is now
#   studies/realistic_ablation/configs/bc_onoff_gamma0.998_5s_lr5e-5.yaml.
# * fourth round (studies/realistic_rounds/README.md, "A fourth round"): the warm-started policy
#   kept the on-off law's steady
#   peaks (1.27 / 0.54 / 0.49 g on the tuning grid against passive C_max's 0.52 g), all at
#   280-300 km/h with large free plays, where the in-gap dynamics need C_Sh near C_max all the
#   time.  Now the demonstrator is onoff:threshold=0.02,speed_exponent=2,ref_speed_kmh=150,
#   max_threshold=0.02 (the threshold lowered as (150 km/h / V)^2 above 150 km/h only; tuning grid
#   100 % at 0.478 with a 0.35 g peak), the clone is fitted to 1.5 x the law's actions
#   (pretrain.target_scale: fitted to the +-1 law on the noisy gyro rate, the fine-tuned policies
#   held C_Sh ~ 180 at 300 km/h, where an in-gap oscillation of 1-1.6 g survives) and PPO
#   fine-tunes with learning_rate 2.5e-5.  Rule, written after 8 of the round's 31 runs and before
#   any run of this config: every seed >= 99.5 % LCO-free and with a steady peak <= passive
#   C_max's (0.521 g) on the tuning grid, then the
#   lowest mean effort: 100 / 100 / 100 % at 0.472 / 0.479 / 0.470 with 0.39 / 0.38 / 0.34 g.
#   The other variants (hub-acceleration weights, the accel_excess hinge, training speeds to
#   320 km/h, lr 5e-5, target scale 1 or 1.25) each have a seed above 0.521 g or below 99.5 %.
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
