# The final test on Meta-World box-close (issue 43), stated before any of its runs. A test: the
# final set's first 10 training seeds (200-209) and initial states (episode_seeds.final, each
# training seed its own: --states per-seed), which no study has used (studies/test-sets.yaml).
# The recipe's defaults as they stand at the commit that adds this file, with the widening of
# Δt_max switched off (env.dt_max_schedule=null, as results/metaworld-box-close/sweep ran: at 100k steps
# it would leave 30 and 50 ms, two of the seven evaluation Δt, outside the training range).
# Success (at an episode's last step) is the primary metric: the family below is judged on
# success with the rate interval and env/metaworld.yaml's success margin, and on return with
# the env config's return margin, each Holm over its 36 claims.
asks: >-
  The final test on Meta-World box-close: one TAWM-Euler model against TD-MPC2 at every Δt of the
  sweep under three budgets, on 10 fresh seeds and states, at 100k steps.
development: false
env: metaworld
overrides: [env.task=box-close, env.dt_max_schedule=null, total_steps=100000]
episode_set: final
states: per-seed
training_seeds: [200, 201, 202, 203, 204, 205, 206, 207, 208, 209]
arms:
  tawm-euler: tawm-euler
  tawm-euler-time-updates: tawm-euler-time-updates
  tawm-euler-time-matched: tawm-euler-time-matched
  baseline: baseline
eval_dts: [0.001, 0.0025, 0.005, 0.01, 0.02, 0.03, 0.05]
# TD-MPC2's 100k steps at 2.5 ms span 2500 s of simulated time (a decision spans 10 Δt) and
# make 100k updates. 10 episodes per seed and Δt: 100 per Δt over the seeds, the unit of the
# intervals being the seed (the sweep study needed 30 per seed at 3 seeds; at 10 it does not).
budgets:
  equal-steps: {arms: [tawm-euler, baseline], steps: 100000, updates: 100000}
  equal-time-equal-updates: {arms: [tawm-euler-time-updates], simulated_time: 2500, updates: 100000}
  equal-time: {arms: [tawm-euler-time-matched], simulated_time: 2500, updates_per_step: 1}
  episodes_per_seed_and_dt: 10
margin: 0.0
specialists: {}
# The one family: for each TAWM arm, clearly above both TD-MPC2 variants at 5 to 50 ms, not
# below TD-MPC2 (one policy there) at its 2.5 ms and at 1 ms.
claims:
  - [tawm-euler, baseline-repeat, 0.005]
  - [tawm-euler, baseline-adjusted, 0.005]
  - [tawm-euler, baseline-repeat, 0.01]
  - [tawm-euler, baseline-adjusted, 0.01]
  - [tawm-euler, baseline-repeat, 0.02]
  - [tawm-euler, baseline-adjusted, 0.02]
  - [tawm-euler, baseline-repeat, 0.03]
  - [tawm-euler, baseline-adjusted, 0.03]
  - [tawm-euler, baseline-repeat, 0.05]
  - [tawm-euler, baseline-adjusted, 0.05]
  - [tawm-euler, baseline-repeat, 0.0025]
  - [tawm-euler, baseline-repeat, 0.001]
  - [tawm-euler-time-updates, baseline-repeat, 0.005]
  - [tawm-euler-time-updates, baseline-adjusted, 0.005]
  - [tawm-euler-time-updates, baseline-repeat, 0.01]
  - [tawm-euler-time-updates, baseline-adjusted, 0.01]
  - [tawm-euler-time-updates, baseline-repeat, 0.02]
  - [tawm-euler-time-updates, baseline-adjusted, 0.02]
  - [tawm-euler-time-updates, baseline-repeat, 0.03]
  - [tawm-euler-time-updates, baseline-adjusted, 0.03]
  - [tawm-euler-time-updates, baseline-repeat, 0.05]
  - [tawm-euler-time-updates, baseline-adjusted, 0.05]
  - [tawm-euler-time-updates, baseline-repeat, 0.0025]
  - [tawm-euler-time-updates, baseline-repeat, 0.001]
  - [tawm-euler-time-matched, baseline-repeat, 0.005]
  - [tawm-euler-time-matched, baseline-adjusted, 0.005]
  - [tawm-euler-time-matched, baseline-repeat, 0.01]
  - [tawm-euler-time-matched, baseline-adjusted, 0.01]
  - [tawm-euler-time-matched, baseline-repeat, 0.02]
  - [tawm-euler-time-matched, baseline-adjusted, 0.02]
  - [tawm-euler-time-matched, baseline-repeat, 0.03]
  - [tawm-euler-time-matched, baseline-adjusted, 0.03]
  - [tawm-euler-time-matched, baseline-repeat, 0.05]
  - [tawm-euler-time-matched, baseline-adjusted, 0.05]
  - [tawm-euler-time-matched, baseline-repeat, 0.0025]
  - [tawm-euler-time-matched, baseline-repeat, 0.001]
