# SAC on NLGShimmy-v0 (not tuned to the issue's target; PPO is the default).
# rl-zoo3 layout: python -m rl_zoo3.train --algo sac --env NLGShimmy-v0 --gym-packages shimmy_env --conf-file shimmy_env/configs/sac.yaml
# Numbers in YAML: write 1.0e+6, not 1e6 (PyYAML reads 1e6 as a string).
# Off-policy updates dominate the wall time (~35 env-steps/s with one env and one gradient
# step per step): 16 batched envs per vector step share 2 gradient steps.
NLGShimmy-v0:
  n_timesteps: 1.0e+6
  policy: MlpPolicy
  n_envs: 16
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: 3.0e-4
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
  env_kwargs:
    reward:
      oscillation: 2.0
      acceleration: 0.0
      effort: 0.3
      deadband: 0.05
      cap: 20.0
shimmy_env:
  algo: sac
  seed: 0
  vec_env: batched
  max_episode_steps: 1000
  checkpoint_freq: 100000
  max_wall_time_s: 900.0
  eval:
    freq: 100000
    speeds_kmh: [10.0, 60.0, 150.0, 250.0, 300.0]
    free_plays_rad: [5.0e-4, 3.0e-3, 1.0e-2]
    ic_scales: [0.1, -1.0, 5.0]
