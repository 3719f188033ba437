# PPO on NLGShimmy-v0: the default config (make demo, pretrained/).
# rl-zoo3 layout: python -m rl_zoo3.train --algo ppo --env NLGShimmy-v0 --gym-packages shimmy_env --conf-file configs/ppo.yaml
# Numbers in YAML: write 1.0e+6, not 1e6 (PyYAML reads 1e6 as a string).
NLGShimmy-v0:
  n_timesteps: 1.0e+6
  policy: MlpPolicy
  n_envs: 32
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 128
  batch_size: 1024
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
  env_kwargs:
    reward:
      oscillation: 1.0
      acceleration: 0.0
      effort: 0.3
shimmy_env:
  algo: ppo
  seed: 0
  vec_env: batched
  checkpoint_freq: 100000
  max_wall_time_s: 900.0
  eval:
    freq: 100000
    speeds_kmh: [60.0, 150.0, 250.0]
    free_plays_rad: [5.0e-4, 3.0e-3]
    ic_scales: [1.0, -5.0]
