# Realistic-track robustness experiment (docs/results/realistic.md "Robustness"):
# the packaged ppo_realistic config trained with a 5-step (10 ms) measurement delay
# (env_kwargs.measurement_delay_steps: 5), nothing else.  A report: nothing was chosen from it.
# Held-out grid under the same delay (shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid heldout
# --env-kwargs '{"measurement_delay_steps": 5}' --controllers RUN/model.zip), seeds 0 / 1 / 2:
# 100 % LCO-free each at effort 0.581 / 0.581 / 0.588, worst steady peak 0.478 / 0.472 / 0.441 g: the
# same as the packaged policies trained without the delay and run with it (0.581-0.589, 0.446-0.480 g).
# Training: 166-183 s per seed (2.5e6 PPO env-steps plus the 4e5-step demonstration and the cloning).
# Train: shimmy-env train --config studies/realistic_robustness/configs/ppo_realistic_delay5.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0:
  env_kwargs: {measurement_delay_steps: 5}
