# Realistic-track ablation 'bc_onoff_gamma0.998_5s_lr5e-5' (studies/realistic_rounds/README.md): the packaged
# ppo_realistic config of the third round (its shipped seed 0 was the policy before the fourth round):
# ppo_realistic_from_cmax warm-started from onoff:threshold=0.02 (4e5 demonstration env-steps, a 1e6-step
# critic warm-up), learning_rate 5e-5, gamma 0.998, 5-s training episodes.  The fourth round's
# variants (bc_onoff_accel*, bc_onoff_excess4, bc_onoff_speed2_capped*) start from this one.
# Train: shimmy-env train --config studies/realistic_ablation/configs/bc_onoff_gamma0.998_5s_lr5e-5.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0: {learning_rate: 5.0e-5}
shimmy_env:
  pretrain:
    controller: "onoff:threshold=0.02"
    target_scale: 1.0
