# v0 experiment (docs/results/v0.md "The held-out grid"): the packaged ppo config with training initial
# conditions up to 10x the paper IC (ic_scale_range [0.05, 10]; default [0.05, 5]) and a 1800 s wall-time cap.
# Not adopted: 3 seeds reach 98.1-98.7 % of C_max's held-out suppression (default config: 95.8-100 %).
# Train: shimmy-env train --config studies/v0_seeds/configs/ppo_ic10.yaml --seed S
# The packaged ppo config gained frame_stack 4, a reset focus and bound_actions on 2026-12-24; this
# delta sets them back (frame_stack: 1, focus: null, bound_actions: false) so that it trains what it trained before.
# A delta over the packaged ppo config (shimmy_env/configs/ppo.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo
NLGShimmy-v0:
  frame_stack: 1
  env_kwargs:
    ic_scale_range: [0.05, 10.0]
    focus: null
shimmy_env: {bound_actions: false}
