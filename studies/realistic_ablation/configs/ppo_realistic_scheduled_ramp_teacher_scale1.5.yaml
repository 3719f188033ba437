# Realistic-track ablation 'ppo_realistic_scheduled_ramp_teacher_scale1.5' (studies/realistic_rounds/README.md "A sixth round", tuning
# grid): ppo_realistic_scheduled_ramp_teacher with the clone fitted to 1.5 x the scheduled ramp's actions.
# Tuning grid: 100 / 100 / 99.9 % at effort 0.430 / 0.429 / 0.426, worst steady peak 0.401 / 0.368 /
# 0.587 g (seed 2 above passive C_max's 0.521 g: not adopted).  Held-out (reported after the choice):
# 100 % each at 0.432 / 0.431 / 0.428 with 0.381 / 0.377 / 0.378 g.
# Train: shimmy-env train --config studies/realistic_ablation/configs/ppo_realistic_scheduled_ramp_teacher_scale1.5.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
shimmy_env:
  pretrain:
    controller: "ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200"
