# Realistic-track ablation 'bc_onoff_speed2_capped_speed320' (studies/realistic_rounds/README.md, fourth round,
# tuning grid): bc_onoff_gamma0.998_5s_lr5e-5 (the packaged ppo_realistic config of the third round:
# warm start from onoff:threshold=0.02, lr 5e-5) warm-started from
# onoff:threshold=0.02,speed_exponent=2,ref_speed_kmh=150,max_threshold=0.02 (the on-off threshold
# lowered as (150 km/h / V)^2 above 150 km/h), with training speeds up to 320 km/h (310).
# Train: shimmy-env train --config studies/realistic_ablation/configs/bc_onoff_speed2_capped_speed320.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0:
  learning_rate: 5.0e-5
  env_kwargs:
    speed_range_kmh: [10.0, 320.0]
shimmy_env:
  pretrain: {target_scale: 1.0}
