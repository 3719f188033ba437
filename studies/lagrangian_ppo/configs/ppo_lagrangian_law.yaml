# Constrained PPO (Lagrange multipliers on the env's two costs), limits: law.
# Study: studies/lagrangian_ppo/README.md (the rule was written before any run of it).
# Train:    shimmy-env train --config studies/lagrangian_ppo/configs/ppo_lagrangian_law.yaml --seed S
# Evaluate: shimmy-env evaluate --env NLGShimmyRealistic-v0 --grid tuning --controllers RUN/model.zip
# Numbers in YAML: write 1.0e+6, not 1e6 (PyYAML reads 1e6 as a string).
#
# What differs from ppo_realistic and why:
# * shimmy_env.constrained (shimmy_env/train/constrained.py): the training reward is
#   reward - lambda_c * cost_contact - lambda_h * cost_hub_accel_excess (the env's per-step costs:
#   contact beyond the free play, an indicator; the hub acceleration over 0.4 g, a hinge), and
#   after each rollout lambda <- clip(lambda + 5 * (rate - limit), 0, 20), the rate being the cost
#   per env-step over every env's last 5-s episode.  Limits [per step]: contact 2.5e-3, hub
#   acceleration excess 1.2e-2, the base law's own rates on the training episodes (measured: 2.49e-3 and 1.20e-2).
# * reward oscillation 0 and acceleration 0: the fixed weights the multipliers replace (the
#   oscillation term prices the swivel amplitude rho = max|theta| / theta_fp above 0.5, i.e. the
#   approach to and the contact with the stops: cost_contact's job; the acceleration term prices
#   every hub acceleration linearly up to 1 g: cost_hub_accel_excess's job above 0.4 g).  What is
#   left of the env's reward is the effort term (0.75 C_Sh / c_max) and the failure penalty.
# * learning_rate 1.0e-4 (ppo_realistic: 2.5e-5): with fixed weights 1e-4 gave up LCO-freedom for
#   effort (90.3 % on the tuning grid, ppo_realistic's notes); the multipliers are what should
#   hold the limits at that step size.
# A delta over the packaged ppo_realistic config (shimmy_env/configs/ppo_realistic.yaml):
# everything else (the imitation warm start and critic warm-up, init_action, 4 sensor frames,
# gamma 0.998, 5-s episodes, 2.5e6 env-steps) is ppo_realistic's.
base: ppo_realistic
NLGShimmy-v0:
  learning_rate: 1.0e-4
  env_kwargs:
    reward:
      oscillation: 0.0
      acceleration: 0.0
shimmy_env:
  constrained:
    costs:
      cost_contact: {limit: 2.5e-3}
      cost_hub_accel_excess: {limit: 1.2e-2}
    lr_lambda: 5.0
    lambda_init: 1.0
    lambda_max: 20.0
