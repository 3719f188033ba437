# Realistic-track ablation 'lstm' (studies/realistic_rounds/README.md, tuning grid): the
# ppo_realistic_from_cmax config (ppo_realistic before the warm start) as sb3-contrib's RecurrentPPO: policy MlpLstmPolicy (LSTM 64) instead of 4 stacked
# frames, n_epochs 5 (10 in ppo_realistic_from_cmax).
# Train: shimmy-env train --config studies/realistic_ablation/configs/lstm.yaml --seed S
# The packaged ppo config gained frame_stack 4, a reset focus and bound_actions on 2026-12-24; this
# delta sets them back (frame_stack: 1, focus: null, bound_actions: false) so that it trains what it trained before.
# A delta over the packaged ppo config (shimmy_env/configs/ppo.yaml): `base` below, then
# only what differs (merge rule: shimmy_env/train/config_file.py; the run's config.yaml is the resolved config).
base: ppo
NLGShimmy-v0:
  n_timesteps: 2.5e+6
  policy: MlpLstmPolicy
  n_epochs: 5
  policy_kwargs: "dict(net_arch=[64, 64], lstm_hidden_size=64, log_std_init=-1.0)"
  env_kwargs:
    actuator_tau_s: 0.015
    c_min: 20.0
    observation_mode: sensor
    encoder_bits: 16
    sensor_noise: {hub_accel_g: 0.005, theta_rad: 5.0e-5, theta_dot_radps: 0.003}
    track_rms_m: 3.0e-5
    track_length_m: 1.0
    reward: {accel_ref_g: 1.0, effort: 0.75, deadband: 0.5, cap: 3.0}
    focus: null
  frame_stack: 1
shimmy_env: {algo: ppo_lstm, checkpoint_freq: 1000000, max_wall_time_s: 1800.0, bound_actions: false}
