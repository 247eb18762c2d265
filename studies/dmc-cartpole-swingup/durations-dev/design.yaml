# Issue 44's development study on DMC cartpole-swingup, stated before any of its runs: the
# questions studies/pendulum/durations-dev asked on Pendulum (which training draw and which cost
# per decision a planner that chooses its own step needs), asked again on cartpole, so that the
# cartpole test of the chosen durations fixes both before it runs on fresh seeds and states.
asks: >-
  Which training draw and which cost per decision let TAWM-Euler's planner choose its own step on
  cartpole-swingup: not below TD-MPC2 at its 0.02 s, and above TD-MPC2 at 0.04 s when no
  decision may last less than 0.04 s?
development: >-
  The development seeds (0-2) and initial states: it chooses the training draw and the cost that
  the cartpole test of the chosen durations fixes in its design.
env: dmc-cartpole-swingup
overrides: []
episode_set: dev
states: shared
training_seeds: [0, 1, 2]
# model configs: the env config's TAWM-Euler (one Δt per episode, episodes balanced so that the
# transitions are log-uniform), the same with Δt redrawn log-uniformly at every decision (Pendulum's
# development choice), and TD-MPC2 at 0.02 s
arms:
  tawm-euler: tawm-euler
  tawm-euler-loguniform-per-step: tawm-euler-loguniform-per-step
  baseline: baseline
eval_dts: [0.01, 0.02, 0.04, 0.08, 0.16]
# every arm 8000 steps and 8001 updates; the durations are evaluated on the trained models:
#   search [0.01, 0.16] s at costs 0, 0.0006, 0.002, 0.006 and 0.02 per decision, paired with the
#   sweep's episodes at 0.02 s; search [0.04, 0.16] s (a budget of 25 decisions per second) at
#   cost 0, paired with the sweep's episodes at 0.04 s (examples/durations_sweep.py). The costs
#   are Pendulum's development costs (0.01, 0.03, 0.1, 0.3), scaled by what TD-MPC2 gains over
#   random actions here against there (0.3697 / 5.9015, the env configs' margin notes), and
#   rounded: a cost is in reward units of one decision.
budgets: {steps: 8000, updates: 8001, episodes_per_seed_and_dt: 10}
margin: 0.0074
specialists: {}
# The one family (Holm over all 14): for each TAWM arm, its chosen durations in [0.01, 0.16] s
# not below TD-MPC2 at 0.02 s at each cost, and its chosen durations in [0.04, 0.16] s clearly
# above both TD-MPC2 variants at 0.04 s. The decisions per second each cost makes are measured
# beside (durations.md), not claimed.
# The rule the cartpole test takes from it (Pendulum's): the training draw is the arm with more
# claims shown (a tie: the higher mean reward of its durations at cost 0 against TD-MPC2 at
# 0.02 s); the cost is the largest whose claim holds for that arm (none: the test claims at cost
# 0 alone).
claims:
  - [tawm-euler-chosen0.01-0.16-c0, baseline-repeat, 0.02]
  - [tawm-euler-chosen0.01-0.16-c0.0006, baseline-repeat, 0.02]
  - [tawm-euler-chosen0.01-0.16-c0.002, baseline-repeat, 0.02]
  - [tawm-euler-chosen0.01-0.16-c0.006, baseline-repeat, 0.02]
  - [tawm-euler-chosen0.01-0.16-c0.02, baseline-repeat, 0.02]
  - [tawm-euler-chosen0.04-0.16-c0, baseline-repeat, 0.04]
  - [tawm-euler-chosen0.04-0.16-c0, baseline-adjusted, 0.04]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.16-c0, baseline-repeat, 0.02]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.16-c0.0006, baseline-repeat, 0.02]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.16-c0.002, baseline-repeat, 0.02]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.16-c0.006, baseline-repeat, 0.02]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.16-c0.02, baseline-repeat, 0.02]
  - [tawm-euler-loguniform-per-step-chosen0.04-0.16-c0, baseline-repeat, 0.04]
  - [tawm-euler-loguniform-per-step-chosen0.04-0.16-c0, baseline-adjusted, 0.04]
