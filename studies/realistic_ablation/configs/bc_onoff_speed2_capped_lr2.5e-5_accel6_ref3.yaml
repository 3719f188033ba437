# Realistic-track ablation 'bc_onoff_speed2_capped_lr2.5e-5_accel6_ref3' (studies/realistic_rounds/README.md,
# fourth round, tuning grid): bc_onoff_gamma0.998_5s_lr5e-5 (the packaged ppo_realistic config of the
# third round: warm start from onoff:threshold=0.02, lr 5e-5) warm-started from
# onoff:threshold=0.02,speed_exponent=2,ref_speed_kmh=150,max_threshold=0.02 (the on-off threshold
# lowered as (150 km/h / V)^2 above 150 km/h), with learning_rate 2.5e-5 and acceleration 6.0 with
# accel_ref_g 3.0 (same slope, saturating at 3 g instead of 1 g).
# Train: shimmy-env train --config studies/realistic_ablation/configs/bc_onoff_speed2_capped_lr2.5e-5_accel6_ref3.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0:
  env_kwargs:
    reward: {acceleration: 6.0, accel_ref_g: 3.0}
shimmy_env:
  pretrain: {target_scale: 1.0}
