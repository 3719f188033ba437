# Residual policy on the speed-scheduled ramp, correction scale 0.25.
# Study: studies/residual_policy/README.md (the rule was written before any run of it).
# Train:    shimmy-env train --config studies/residual_policy/configs/residual_s0.25.yaml --seed S
# Evaluate: shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid tuning --controllers RUN/model.zip
# Numbers in YAML: write 1.0e+6, not 1e6 (PyYAML reads 1e6 as a string).
#
# What differs from ppo_realistic and why:
# * shimmy_env.residual: env action = clip(law + 0.25 * clip(policy, -1, 1), -1, 1) with the law
#   ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200 (the ramp tuned on the
#   realistic tuning grid by studies.ramp_tuning with the speed schedule; held out 0.442 effort at a
#   0.380 g steady peak, the law that dominates ppo_realistic).  The policy's action output layer
#   starts at zero, so the untrained policy is the law exactly; the correction moves C_Sh by at most
#   22.5 N m s/rad.
# * critic_env_steps 1e6 (as ppo_realistic's warm-up): the critic first learns the law's returns
#   with the actor frozen, so the first actor updates follow a fitted value function.
# * no pretrain (the residual starts as its law; no cloning) and no init_action (the output is zero).
# Everything else (reward, 4 sensor frames, gamma 0.998, 5-s episodes, lr 2.5e-5, 2.5e6 env-steps)
# is ppo_realistic's.
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml): `base`
# below, then only what differs; null removes the base's warm start and initial action, which a
# residual policy does not take (merge rule: shimmy_env/train/config_file.py).
base: ppo_realistic
shimmy_env:
  init_action: null
  pretrain: null
  residual:
    controller: "ramp:deadband=0.0175,saturation=0.0325,speed_exponent=4,ref_speed_kmh=200"
    scale: 0.25
    critic_env_steps: 1.0e+6
