# Realistic-track ablation 'bc_onoff_gamma0.998_5s_lr5e-5_std0.08' (studies/realistic_rounds/README.md, tuning grid): the
# ppo_realistic_from_cmax config (ppo_realistic before the warm start) with: pretrain from onoff:threshold=0.02 with a 1e6-step critic warm-up; learning_rate: 5.0e-5; gamma: 0.998; 5-s training episodes (max_episode_steps: 2500);
# log_std_init -2.5 (exploration std 0.08 instead of 0.37).
# Train: shimmy-env train --config studies/realistic_ablation/configs/bc_onoff_gamma0.998_5s_lr5e-5_std0.08.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0:
  learning_rate: 5.0e-5
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.5)"
shimmy_env:
  pretrain:
    controller: "onoff:threshold=0.02"
    target_scale: 1.0
