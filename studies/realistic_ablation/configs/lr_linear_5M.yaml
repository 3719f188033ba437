# Realistic-track ablation 'lr_linear_5M' (studies/realistic_rounds/README.md, tuning grid): the
# ppo_realistic_from_cmax config (ppo_realistic before the warm start) with: n_timesteps: 5.0e+6; learning_rate: lin_3.0e-4.
# Train: shimmy-env train --config studies/realistic_ablation/configs/lr_linear_5M.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0: {n_timesteps: 5.0e+6, gamma: 0.99, learning_rate: lin_3.0e-4}
shimmy_env:
  max_episode_steps: 1000
  pretrain: {controller: null, critic_env_steps: 300000, target_scale: 1.0}
