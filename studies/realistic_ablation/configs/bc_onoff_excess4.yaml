# Realistic-track ablation 'bc_onoff_excess4' (studies/realistic_rounds/README.md, fourth round, tuning grid):
# bc_onoff_gamma0.998_5s_lr5e-5 (the packaged ppo_realistic config of the third round: warm start from
# onoff:threshold=0.02, lr 5e-5) with the hub-acceleration hinge accel_excess 4.0, accel_limit_g 0.25
# (cap 1).
# Train: shimmy-env train --config studies/realistic_ablation/configs/bc_onoff_excess4.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0:
  learning_rate: 5.0e-5
  env_kwargs:
    reward: {accel_excess: 4.0, accel_limit_g: 0.25}
shimmy_env:
  pretrain:
    controller: "onoff:threshold=0.02"
    target_scale: 1.0
