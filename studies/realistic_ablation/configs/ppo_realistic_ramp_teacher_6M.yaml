# Realistic-track ablation 'ppo_realistic_ramp_teacher_6M' (studies/realistic_rounds/README.md "How far 10 % below the ramp is",
# tuning grid): ppo_realistic_ramp_teacher with 6e6 PPO env-steps instead of 2.5e6.
# Seventh round, one seed (rule: more seeds only if seed 0 is >= 99.5 % LCO-free at effort <= 0.370):
# 99.4 % at 0.361, worst steady peak 14.4 g (a limit cycle).  Not run on the held-out grid.
# Train: shimmy-env train --config studies/realistic_ablation/configs/ppo_realistic_ramp_teacher_6M.yaml --seed S
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo_realistic
NLGShimmy-v0: {n_timesteps: 6.0e+6}
shimmy_env:
  pretrain:
    controller: "ramp:deadband=0.0175,saturation=0.0325"
    target_scale: 1.0
