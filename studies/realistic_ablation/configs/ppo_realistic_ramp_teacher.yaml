# Realistic-track ablation 'ppo_realistic_ramp_teacher' (studies/realistic_rounds/README.md "A sixth round", tuning grid): the
# packaged ppo_realistic config with the demonstrator ramp:deadband=0.0175,saturation=0.0325 (the
# ramp law of least effort with every episode LCO-free and a peak <= passive C_max's on the tuning
# grid, studies.ramp_tuning) cloned onto 1.0 x its actions (pretrain.target_scale 1.0).
# Tuning grid: 99.9 / 100 / 100 % at effort 0.379 / 0.377 / 0.387, worst steady peak 0.519 / 0.528 /
# 0.506 g (seed 1 above passive C_max's 0.521 g: not adopted).  Held-out: 100 % each at 0.383 / 0.381 /
# 0.390 with 0.53-0.59 g.
# Train: shimmy-env train --config studies/realistic_ablation/configs/ppo_realistic_ramp_teacher.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
shimmy_env:
  pretrain:
    controller: "ramp:deadband=0.0175,saturation=0.0325"
    target_scale: 1.0
