# v0 experiment (docs/results/v0.md "The held-out grid"): studies/v0_seeds/configs/ppo_fs4.yaml plus a reset focus, a
# quarter of the training episodes drawn from 250-310 km/h x 5e-4-1.5e-3 rad x ICs 2-10x (the
# corner where ppo_fs4's seed 1 held C_Sh ~150 on the large limit cycle; about 1.5 % of the
# episodes without the focus).  Chosen by the rule "every seed >= 99.5 % on the default grid, then the lowest mean
# effort" among focus fractions 0.1 and 0.25 and 0.25 with gamma 0.998: the only config that passes.
# Default grid: 100 / 99.7 / 99.9 % for seeds 0 / 1 / 2 (effort 0.565 / 0.345 / 0.299);
# held-out: 100 / 99.6 / 100 % (0 / 3 / 0 missed, effort 0.559 / 0.353 / 0.301).
# Seeds 3-7, trained after the choice: 100 % on both grids, but seeds 5 and 6 never leave C_max
# (effort 1.000; held-out effort of seeds 3 / 4 / 7: 0.348 / 0.344 / 0.386).
# ppo_fs4_focus_bounded (this config plus shimmy_env.bound_actions; the packaged ppo config since
# 2026-12-24) fixes that.
# Not the packaged `ppo` config: the shipped ppo_default was trained by that one, and it stays.
# Train: shimmy-env train --config studies/v0_seeds/configs/ppo_fs4_focus.yaml --seed S
# The packaged ppo config gained frame_stack 4, a reset focus and bound_actions on 2026-12-24; this
# delta sets them back (bound_actions: false) so that it trains what it trained before.
# A delta over the packaged ppo config (shimmy_env/configs/ppo.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo
shimmy_env: {bound_actions: false}
