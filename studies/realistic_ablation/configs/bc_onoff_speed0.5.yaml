# Realistic-track ablation 'bc_onoff_speed0.5' (studies/realistic_rounds/README.md, tuning grid): the packaged
# ppo_realistic config warm-started from onoff:threshold=0.02,speed_exponent=0.5 (the on-off threshold
# scheduled as (150 km/h / V)^0.5) instead of onoff:threshold=0.02.
# Train: shimmy-env train --config studies/realistic_ablation/configs/bc_onoff_speed0.5.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0: {learning_rate: 5.0e-5}
shimmy_env:
  pretrain:
    controller: "onoff:threshold=0.02,speed_exponent=0.5"
    target_scale: 1.0
