# Realistic-track ablation 'bc_onoff_lr1e-4' (studies/realistic_rounds/README.md, tuning grid): the
# ppo_realistic_from_cmax config (ppo_realistic before the warm start) with: pretrain from onoff:threshold=0.02 with a 1e6-step critic warm-up; learning_rate: 1.0e-4.
# Train: shimmy-env train --config studies/realistic_ablation/configs/bc_onoff_lr1e-4.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0: {gamma: 0.99, learning_rate: 1.0e-4}
shimmy_env:
  max_episode_steps: 1000
  pretrain:
    controller: "onoff:threshold=0.02"
    target_scale: 1.0
