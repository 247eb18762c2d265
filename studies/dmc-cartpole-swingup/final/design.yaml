# The final test on DMC cartpole-swingup (issue 43), stated before any of its runs. A test: the
# final set's 20 training seeds (200-219) and initial states (episode_seeds.final, each training
# seed its own: --states per-seed), which no study has used (studies/test-sets.yaml). The
# recipe's defaults as they stand at the commit that adds this file (TAWM draws balanced
# log-uniform episodes in [0.01, 0.16] s, the env config's default): nothing is tuned on this set.
asks: >-
  The final test on DMC cartpole-swingup: one TAWM-Euler model against TD-MPC2 at every Δt of the
  sweep under three budgets, and against TD-MPC2 trained at each Δt, on 20 fresh seeds and states.
development: false
env: dmc-cartpole-swingup
overrides: []
episode_set: final
states: per-seed
training_seeds: [200, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216, 217, 218, 219]
# model configs (examples/config/model and studies/config/model); each arm's budget below
arms:
  tawm-euler: tawm-euler
  tawm-euler-time-updates: tawm-euler-time-updates
  tawm-euler-time-matched: tawm-euler-time-matched
  baseline: baseline
  specialist-dt0.01: specialist-dt0.01
  specialist-dt0.04: specialist-dt0.04
  specialist-dt0.08: specialist-dt0.08
  specialist-dt0.16: specialist-dt0.16
eval_dts: [0.01, 0.02, 0.04, 0.08, 0.16]
# TD-MPC2's 8000 steps at 0.02 s span 160 s of simulated time and make 8001 updates.
budgets:
  equal-steps: {arms: [tawm-euler, baseline, specialists], steps: 8000, updates: 8001}
  equal-time-equal-updates: {arms: [tawm-euler-time-updates], simulated_time: 160, updates: 8001}
  equal-time: {arms: [tawm-euler-time-matched], simulated_time: 160, updates_per_step: 1}
  episodes_per_seed_and_dt: 10
margin: 0.0074
# each specialist's own policy (its repeat variant: at its own Δt both variants are one policy)
specialists:
  specialist-dt0.01-repeat: 0.01
  specialist-dt0.04-repeat: 0.04
  specialist-dt0.08-repeat: 0.08
  specialist-dt0.16-repeat: 0.16
# The one family (Holm over all 28): for each TAWM arm, clearly above both TD-MPC2 variants
# at 0.04, 0.08 and 0.16 s, not below TD-MPC2 (one policy there) at 0.02 and 0.01 s; and the
# equal-steps TAWM not below each specialist at the specialist's Δt.
claims:
  - [tawm-euler, baseline-repeat, 0.04]
  - [tawm-euler, baseline-adjusted, 0.04]
  - [tawm-euler, baseline-repeat, 0.08]
  - [tawm-euler, baseline-adjusted, 0.08]
  - [tawm-euler, baseline-repeat, 0.16]
  - [tawm-euler, baseline-adjusted, 0.16]
  - [tawm-euler, baseline-repeat, 0.02]
  - [tawm-euler, baseline-repeat, 0.01]
  - [tawm-euler-time-updates, baseline-repeat, 0.04]
  - [tawm-euler-time-updates, baseline-adjusted, 0.04]
  - [tawm-euler-time-updates, baseline-repeat, 0.08]
  - [tawm-euler-time-updates, baseline-adjusted, 0.08]
  - [tawm-euler-time-updates, baseline-repeat, 0.16]
  - [tawm-euler-time-updates, baseline-adjusted, 0.16]
  - [tawm-euler-time-updates, baseline-repeat, 0.02]
  - [tawm-euler-time-updates, baseline-repeat, 0.01]
  - [tawm-euler-time-matched, baseline-repeat, 0.04]
  - [tawm-euler-time-matched, baseline-adjusted, 0.04]
  - [tawm-euler-time-matched, baseline-repeat, 0.08]
  - [tawm-euler-time-matched, baseline-adjusted, 0.08]
  - [tawm-euler-time-matched, baseline-repeat, 0.16]
  - [tawm-euler-time-matched, baseline-adjusted, 0.16]
  - [tawm-euler-time-matched, baseline-repeat, 0.02]
  - [tawm-euler-time-matched, baseline-repeat, 0.01]
  - [tawm-euler, specialist-dt0.01-repeat, 0.01]
  - [tawm-euler, specialist-dt0.04-repeat, 0.04]
  - [tawm-euler, specialist-dt0.08-repeat, 0.08]
  - [tawm-euler, specialist-dt0.16-repeat, 0.16]
