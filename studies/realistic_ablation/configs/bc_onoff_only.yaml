# Realistic-track ablation 'bc_onoff_only' (studies/realistic_rounds/README.md, tuning grid): the
# ppo_realistic_from_cmax config (ppo_realistic before the warm start) with: pretrain from onoff:threshold=0.02 and no policy update (8192 env-steps, one
# PPO update with the actor frozen): the cloned law itself, the starting point of the bc_onoff runs.
# Train: shimmy-env train --config studies/realistic_ablation/configs/bc_onoff_only.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0: {n_timesteps: 8192, gamma: 0.99, learning_rate: 3.0e-4}
shimmy_env:
  max_episode_steps: 1000
  checkpoint_freq: null
  pretrain:
    controller: "onoff:threshold=0.02"
    critic_env_steps: 8191
    target_scale: 1.0
