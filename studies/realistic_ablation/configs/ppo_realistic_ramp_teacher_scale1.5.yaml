# Realistic-track ablation 'ppo_realistic_ramp_teacher_scale1.5' (studies/realistic_rounds/README.md "A sixth round", tuning grid):
# ppo_realistic_ramp_teacher with the clone fitted to 1.5 x the ramp's actions (as the packaged config
# does for its on-off demonstrator).  Tuning grid: 100 / 100 / 100 % at effort 0.387 / 0.384 / 0.387,
# worst steady peak 0.584 / 0.644 / 0.557 g (every seed above passive C_max's 0.521 g: not adopted).
# Held-out: 100 % each at 0.392 / 0.389 / 0.392 with 0.54-0.60 g.
# Train: shimmy-env train --config studies/realistic_ablation/configs/ppo_realistic_ramp_teacher_scale1.5.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
shimmy_env:
  pretrain:
    controller: "ramp:deadband=0.0175,saturation=0.0325"
