# Realistic-track ablation 'ppo_realistic_focus_high_speed' (studies/realistic_rounds/README.md "A fifth look"): the packaged
# ppo_realistic config (the fourth round's) with a reset focus, a quarter of the training episodes
# drawn from 250-310 km/h x 3e-3-1e-2 rad (where the worst steady peaks are), ICs as usual.
# A diagnostic declared before its runs, not a candidate for shipping: does training emphasis there
# lower the per-episode peak against passive C_max?  Tuning grid: 100 / 100 / 100 % at effort
# 0.465 / 0.464 / 0.459 (packaged: 0.472 / 0.479 / 0.470), worst steady peak 0.36 / 0.35 / 0.36 g;
# median per-episode peak / passive C_max's 1.08 / 1.06 / 1.09 (packaged 1.06 / 1.06 / 1.07): no.
# Train: shimmy-env train --config studies/realistic_ablation/configs/ppo_realistic_focus_high_speed.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0:
  env_kwargs:
    focus:
      fraction: 0.25
      speed_range_kmh: [250.0, 310.0]
      free_play_range_rad: [0.003, 0.01]
      ic_scale_range: [0.05, 5.0]
