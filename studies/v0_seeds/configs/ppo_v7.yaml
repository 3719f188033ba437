# The packaged ppo config until 2026-12-24 (the tuning notes' round "v7"): it trained the previous
# shipped ppo_default (seed 0, at commit c2fd0ea), whose held-out row docs/results/v0.md keeps,
# labelled "before 2026-12-24".  No frame stack, no reset focus, no pull of the action mean into
# the box, an 880 s wall-time cap; everything else is the packaged ppo config's.
# Default grid: seed 0 100 % at effort 0.401 (seeds 1 / 2: 96.9 / 99.0 %); held-out, the three seeds
# of docs/results/v0.md (trained before the block driver ran for every batch size, 2026-12-24):
# 100 / 95.8 / 98.4 % of C_max's suppression at effort 0.400 / 0.303 / 0.552
# (studies/v0_seeds/README.md records how it was tuned).
# Train: shimmy-env train --config studies/v0_seeds/configs/ppo_v7.yaml --seed S
# A delta over the packaged ppo config (shimmy_env/configs/ppo.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo
NLGShimmy-v0:
  frame_stack: 1
  env_kwargs: {focus: null}
shimmy_env: {bound_actions: false, max_wall_time_s: 880.0}
