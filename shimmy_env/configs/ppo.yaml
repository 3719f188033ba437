# PPO on NLGShimmy-v0: the default config (the shipped policy ppo_default, make demo); by name: --config ppo.
# rl-zoo3 layout: python -m rl_zoo3.train --algo ppo --env NLGShimmy-v0 --gym-packages shimmy_env --conf-file shimmy_env/configs/ppo.yaml
# (rl-zoo3 reads the NLGShimmy-v0 section only: frame_stack and the focus, not the shimmy_env section's
# init_action or bound_actions.)
# Numbers in YAML: write 1.0e+6, not 1e6 (PyYAML reads 1e6 as a string).
#
# Since 2026-12-24 this is the former repository config ppo_fs4_focus_bounded: the packaged
# ppo config before it plus frame_stack 4, the reset focus and bound_actions (each below) and a 1800 s
# wall-time cap (880 s).  The config before is the repository's studies/v0_seeds/configs/ppo_v7.yaml,
# which trained the ppo_default shipped until 2026-12-24.
# Seeds 0-7 with the code of 2026-12-24 (rule: the repository's studies/v0_seeds/README.md, "Rule:
# the packaged ppo config and ppo_default from 2026-12-24"): held-out 99.7-100.0 % of C_max's
# suppression (8 of 8 >= 99.5 %), effort 0.346-0.386 (mean 0.363); default grid
# 99.7-100.0 %, effort 0.343-0.385.  The shipped ppo_default is seed 4, the median by
# default-grid effort: held-out 99.7 % at effort 0.355.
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
#   above 300 km/h than the grid needs).  (These three notes were measured without the frame
#   stack, focus and bound_actions below.)
# * frame_stack 4 (8 ms of history, from which contact and the in-gap motion can be told apart):
#   without it every seed's misses were large limit cycles at high speed and small free play,
#   where one observation does not tell a large free play with the wheel in the gap from a small
#   one on the stops; 4 frames alone: default grid 100 / 99.1 / 100 % (seeds 0-2).
# * focus: a quarter of the training episodes drawn from 250-310 km/h x 5e-4-1.5e-3 rad x ICs
#   2-10x, the corner of every miss (about 1.5 % of the episodes without it); fraction 0.25 was
#   the only one of 0.1, 0.25 and 0.25 with gamma 0.998 with every seed >= 99.5 % on the default grid.
# * shimmy_env.bound_actions: pulls PPO's action mean back into [-1, 1] after every update;
#   without it 2 of 8 seeds never left C_max (their mean sat at 1.5-1.7, every sample was clipped
#   to C_max and the policy gradient was noise).  It costs 16-23 % more time while it acts.
# * shimmy_env.init_action: 1.0 starts PPO from the passive C_max damper (suppresses
#   everywhere) so the effort term pulls damping down from a safe policy (v5 -> v7 in the
#   notes: 89.6 % -> 94.6 % suppression at 6e6 steps).
# * 32 batched envs x 256 steps, gamma 0.99 (0.995 was no better), 2 s training episodes.
# * 6e6 steps (286-313 s per seed before the driver change, two runs sharing otherwise idle 2 cores;
#   257-2952 s on 2026-12-24 on a loaded machine, 2 runs past the 1800 s max_wall_time_s, resumed):
#   18e6 steps with a linearly decaying learning rate was not better (without the frame stack,
#   focus and bound_actions: 93.4 % vs 97.7 % suppression on the grid at effort 0.263 vs 0.280).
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
