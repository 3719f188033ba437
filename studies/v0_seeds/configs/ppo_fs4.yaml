# v0 experiment (docs/results/v0.md "The held-out grid"): the packaged ppo config with 4 stacked observation
# frames (frame_stack: 4; 8 ms of history, from which contact and the in-gap motion can be told apart)
# and a 1800 s wall-time cap.  Not adopted: default grid 100 / 99.1 / 100 % for seeds 0 / 1 / 2
# (the rule: every seed >= 99.5 %); held-out 100 / 99.0 / 100 % (default config: 100 / 95.8 / 98.4 %).
# Train: shimmy-env train --config studies/v0_seeds/configs/ppo_fs4.yaml --seed S
# The packaged ppo config gained frame_stack 4, a reset focus and bound_actions on 2026-12-24; this
# delta sets them back (focus: null, bound_actions: false) so that it trains what it trained before.
# A delta over the packaged ppo config (shimmy_env/configs/ppo.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo
NLGShimmy-v0:
  env_kwargs: {focus: null}
shimmy_env: {bound_actions: false}
