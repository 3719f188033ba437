# Realistic-track ablation 'ppo_realistic_ramp_teacher_6M_focus' (studies/realistic_rounds/README.md, "How far 10 % below
# the ramp is", tuning grid): ppo_realistic_ramp_teacher_6M plus the v0 reset focus (a quarter of the training
# episodes from 250-310 km/h x 5e-4-1.5e-3 rad x ICs 2-10x), where the 6M run's limit cycles were.
# Seventh round, seeds 0 and 1 (rule: seed 2 only if both are >= 99.5 % LCO-free at effort <= 0.370):
# 99.9 / 100 % at 0.393 / 0.381, worst steady peak 0.525 / 0.485 g.  Not run on the held-out grid.
# Train: shimmy-env train --config studies/realistic_ablation/configs/ppo_realistic_ramp_teacher_6M_focus.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0:
  n_timesteps: 6.0e+6
  env_kwargs:
    focus:
      fraction: 0.25
      speed_range_kmh: [250.0, 310.0]
      free_play_range_rad: [5.0e-4, 0.0015]
      ic_scale_range: [2.0, 10.0]
shimmy_env:
  pretrain:
    controller: "ramp:deadband=0.0175,saturation=0.0325"
    target_scale: 1.0
