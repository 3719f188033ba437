# Realistic-track ablation 'ppo_realistic_scheduled_ramp_teacher' (studies/realistic_rounds/README.md "A sixth round", tuning grid):
# ppo_realistic_ramp_teacher with a speed-scheduled demonstrator,
# ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200 (both rates lowered as
# (200 km/h / V)^4 above 200 km/h; the schedule of least effort with every episode LCO-free and a peak
# <= 0.40 g on the tuning grid, studies.ramp_tuning: 0.440 with 0.35 g), clone on 1.0 x its actions.
# Tuning grid: 100 / 99.7 / 99.3 % at effort 0.401 / 0.394 / 0.399, worst steady peak 0.415 / 0.404 /
# 0.933 g (seed 2 below 99.5 % and above passive C_max's 0.521 g: not adopted).  Held-out (reported
# after the choice): 100 % each at 0.403 / 0.396 / 0.401 with 0.415 / 0.443 / 0.459 g.
# Train: shimmy-env train --config studies/realistic_ablation/configs/ppo_realistic_scheduled_ramp_teacher.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
shimmy_env:
  pretrain:
    controller: "ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200"
    target_scale: 1.0
