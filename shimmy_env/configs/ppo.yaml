# PPO on NLGShimmy-v0: the default config (the shipped policy ppo_default, make demo); by name: --config ppo.
# rl-zoo3 layout: python -m rl_zoo3.train --algo ppo --env NLGShimmy-v0 --gym-packages shimmy_env --conf-file shimmy_env/configs/ppo.yaml
# Numbers in YAML: write 1.0e+6, not 1e6 (PyYAML reads 1e6 as a string).
#
# Tuning notes (default evaluation grid, 900 episodes; see the repository's studies/v0_seeds/README.md):
# * reward: the oscillation term must dominate wherever the wheel is outside the band,
#   the effort term decides only inside it.  oscillation 10 with cap 20 (rho = 20 theta_fp
#   saturates) keeps a gradient on large limit cycles (the paper IC x 5 starts at rho ~ 20-30;
#   with the env's cap 3 the reward is flat there and PPO never learned to leave them);
#   deadband 0.05 (< the 0.25 suppression criterion) because the policy does not observe
#   theta_fp and must keep small free plays well inside the band.
# * acceleration 2 with accel_ref_g 0.1 g: the hub-acceleration term is the one penalty that
#   does not depend on theta_fp (which the policy cannot observe), so it pushes the absolute
#   swivel amplitude down at every free play; without it (acceleration 0) the policy kept
#   ~1e-3 rad oscillations that are harmless at theta_fp = 1e-2 but a large limit cycle at
#   5e-4, and missed the +-5 x IC points at theta_fp <= 1e-3 above ~230 km/h (97.7 %, effort
#   0.280); with it 99.8 % at effort 0.405 (studies/v0_seeds/README.md lists the other attempts).
# * speed_range_kmh [10, 310]: the grid's top speed (300 km/h) is then inside the training
#   range rather than at its edge; with [10, 300] the policy held C_Sh ~ 185 instead of 200
#   at 300 km/h and missed the two +-5 x IC points at theta_fp 5e-4 there (99.8 %); [10, 310]
#   suppresses all 900 at effort 0.401; [10, 320] also 100 % but at effort 0.513 (more damping
#   above 300 km/h than the grid needs).
# * shimmy_env.init_action: 1.0 starts PPO from the passive C_max damper (suppresses
#   everywhere) so the effort term pulls damping down from a safe policy (v5 -> v7 in the
#   notes: 89.6 % -> 94.6 % suppression at 6e6 steps).
# * 32 batched envs x 256 steps, gamma 0.99 (0.995 was no better), 2 s training episodes.
# * 6e6 steps (~4 min here): 18e6 steps with a linearly decaying learning rate was not better
#   (93.4 % vs 97.7 % suppression on the grid at effort 0.263 vs 0.280).
NLGShimmy-v0:
  n_timesteps: 6.0e+6
  policy: MlpPolicy
  n_envs: 32
  frame_stack: 4
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 256
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
  env_kwargs:
    speed_range_kmh: [10.0, 310.0]
    reward:
      oscillation: 10.0
      acceleration: 2.0
      accel_ref_g: 0.1
      effort: 0.3
      deadband: 0.05
      cap: 20.0
    focus:
      fraction: 0.25
      speed_range_kmh: [250.0, 310.0]
      free_play_range_rad: [5.0e-4, 0.0015]
      ic_scale_range: [2.0, 10.0]
shimmy_env:
  algo: ppo
  seed: 0
  vec_env: batched
  max_episode_steps: 1000
  init_action: 1.0
  checkpoint_freq: auto
  max_wall_time_s: 1800.0
  bound_actions: true
  eval:
    freq: 1000000
    speeds_kmh: [10.0, 150.0, 300.0]
    free_plays_rad: [5.0e-4, 1.0e-2]
    ic_scales: [1.0, -5.0]
