# Realistic-track ablation 'ppo_realistic_from_cmax' (studies/realistic_rounds/README.md, tuning grid): the
# packaged ppo_realistic config before the imitation warm start: PPO started from passive C_max
# (init_action 1.0), gamma 0.99, 2-s training episodes, learning rate 3e-4.  The other ablation files
# are variants of this one.
# Train: shimmy-env train --config studies/realistic_ablation/configs/ppo_realistic_from_cmax.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0: {gamma: 0.99, learning_rate: 3.0e-4}
shimmy_env:
  max_episode_steps: 1000
  pretrain: {controller: null, critic_env_steps: 300000, target_scale: 1.0}
