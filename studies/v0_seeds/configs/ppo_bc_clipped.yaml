# v0 experiment (issue #11's v0 seed target; not adopted): the packaged ppo config warm-started from the
# full-state clipped-optimal law (shimmy_env.pretrain: controller clipped, 4e5 demonstration env-steps,
# 3e5 critic warm-up steps), max_wall_time_s 1800.  Default grid, seeds 0 / 1: 97.6 / 95.3 % suppressed at
# effort 0.258 / 0.265 (the cloning fit is poor: 29 % of the actions within 5 % of the law's).
# Train: shimmy-env train --config studies/v0_seeds/configs/ppo_bc_clipped.yaml --seed S
# The packaged ppo config gained frame_stack 4, a reset focus and bound_actions on 2026-12-24; this
# delta sets them back (frame_stack: 1, focus: null, bound_actions: false) so that it trains what it trained before.
# A delta over the packaged ppo config (shimmy_env/configs/ppo.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo
NLGShimmy-v0:
  frame_stack: 1
  env_kwargs: {focus: null}
shimmy_env:
  bound_actions: false
  pretrain: {controller: clipped}
