# Realistic-track ablation 'ppo_realistic_ramp_teacher_effort1.0' (studies/realistic_rounds/README.md, "How far 10 % below
# the ramp is", tuning grid): ppo_realistic_ramp_teacher with the reward's effort weight 1.0 instead of 0.75.
# Seventh round, one seed (rule: more seeds only if seed 0 is >= 99.5 % LCO-free at effort <= 0.370):
# 99.9 % at 0.375, worst steady peak 0.549 g.  Not run on the held-out grid.
# Train: shimmy-env train --config studies/realistic_ablation/configs/ppo_realistic_ramp_teacher_effort1.0.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0:
  env_kwargs:
    reward: {effort: 1.0}
shimmy_env:
  pretrain:
    controller: "ramp:deadband=0.0175,saturation=0.0325"
    target_scale: 1.0
