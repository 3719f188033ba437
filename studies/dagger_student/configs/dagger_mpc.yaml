# mpc_oracle (its defaults when the study ran, written out) distilled by DAgger into a sensor-history student (4 sensor frames).
# Study: studies/dagger_student/README.md (the rule was written before any run of it).
# Train:    shimmy-env train --config studies/dagger_student/configs/dagger_mpc.yaml --seed S
# Evaluate: shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid tuning --controllers RUN/model.zip
# Numbers in YAML: write 1.0e+6, not 1e6 (PyYAML reads 1e6 as a string).
#
# What differs from ppo_realistic and why:
# * shimmy_env.dagger (shimmy_env/train/dagger.py): 5 rollouts of 6.4e4 env-steps (32 envs x 2000
#   steps, 4 s each) on the training envs, the teacher's share beta_i = 0.5 ** i (rollout 0 the
#   teacher's alone); every visited state is labelled with mpc_oracle's action (it plans from the
#   true state of the env core); after each rollout the PPO actor mean is fitted (mse, 20 epochs,
#   Adam 1e-3) to all labels so far.  3.2e5 labels: ~1,000-1,300 labels/s on the shared machine,
#   so ~5 min of labelling per seed, inside the issue's 10 min.
# * no PPO afterwards (finetune false: n_timesteps is not used), no cloning of a law (pretrain),
#   no init_action (the fit sets the output).
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): everything
# else (env, reward, 4 sensor frames, VecNormalize, the 64-64 network) is its.
base: ppo_realistic
shimmy_env:
  init_action: null
  pretrain: null
  dagger:
    teacher: "mpc_oracle:horizon=50,samples=32,iterations=2"  # the planner's defaults of 2026-12-24 14:16
    iterations: 5
    steps_per_iteration: 6.4e+4
    beta0: 1.0
    beta_decay: 0.5
    epochs: 20
    batch_size: 2048
    learning_rate: 1.0e-3
    finetune: false
