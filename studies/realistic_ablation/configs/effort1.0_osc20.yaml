# Realistic-track ablation 'effort1.0_osc20' (studies/realistic_rounds/README.md, tuning grid): the
# ppo_realistic_from_cmax config (ppo_realistic before the warm start) with: oscillation: 20.0; effort: 1.0.
# Train: shimmy-env train --config studies/realistic_ablation/configs/effort1.0_osc20.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0:
  gamma: 0.99
  learning_rate: 3.0e-4
  env_kwargs:
    reward: {oscillation: 20.0, effort: 1.0}
shimmy_env:
  max_episode_steps: 1000
  pretrain: {controller: null, critic_env_steps: 300000, target_scale: 1.0}
