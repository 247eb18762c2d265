# Issue 44's development study on Pendulum, stated before any of its runs: what a planner that
# chooses how long each decision lasts (TAWMPlanner durations=DurationSearch) needs, and at which
# cost per decision it keeps TD-MPC2's return, so that the final study's design can fix both
# before it runs on fresh seeds and states.
asks: >-
  Which training draw and which cost per decision let TAWM-Euler's planner choose its own step on
  Pendulum: not below TD-MPC2 at its 0.05 s with fewer decisions, and above TD-MPC2 at 0.1 s when
  no decision may last less than 0.1 s.
development: >-
  The development seeds (0-2) and initial states: it chooses the training draw and the cost that
  the final study of the chosen durations fixes in its design.
env: pendulum
overrides: []
episode_set: dev
states: shared
training_seeds: [0, 1, 2]
# model configs: the recipe's TAWM-Euler (Δt uniform per episode, Pendulum's draw), the same with
# Δt redrawn log-uniformly at every decision (a model that has seen steps of different lengths
# strung together, as the duration search plans them), and TD-MPC2
arms:
  tawm-euler: tawm-euler
  tawm-euler-loguniform-per-step: tawm-euler-loguniform-per-step
  baseline: baseline
eval_dts: [0.01, 0.02, 0.05, 0.1, 0.2]
# every arm 8000 steps and 8001 updates; the durations are evaluated on the trained models:
#   search [0.01, 0.2] s at costs 0, 0.01, 0.03, 0.1 and 0.3 per decision, paired with the sweep's
#   episodes at 0.05 s; search [0.1, 0.2] s (a budget of 10 decisions per second) at cost 0,
#   paired with the sweep's episodes at 0.1 s (examples/durations_sweep.py)
budgets: {steps: 8000, updates: 8001, episodes_per_seed_and_dt: 10}
margin: 0.118
specialists: {}
# The one family (Holm over all 14): for each TAWM arm, its chosen durations in [0.01, 0.2] s not
# below TD-MPC2 at 0.05 s at each cost, and its chosen durations in [0.1, 0.2] s clearly above
# both TD-MPC2 variants at 0.1 s. The decisions per second each cost makes are measured beside
# (durations.md), not claimed.
# The rule the final design takes from it: the training draw is the arm with more claims shown
# (a tie: the higher mean reward of its durations at cost 0 against TD-MPC2 at 0.05 s); the cost
# is the largest whose claim holds for that arm (none: the final study claims at cost 0 alone).
claims:
  - [tawm-euler-chosen0.01-0.2-c0, baseline-repeat, 0.05]
  - [tawm-euler-chosen0.01-0.2-c0.01, baseline-repeat, 0.05]
  - [tawm-euler-chosen0.01-0.2-c0.03, baseline-repeat, 0.05]
  - [tawm-euler-chosen0.01-0.2-c0.1, baseline-repeat, 0.05]
  - [tawm-euler-chosen0.01-0.2-c0.3, baseline-repeat, 0.05]
  - [tawm-euler-chosen0.1-0.2-c0, baseline-repeat, 0.1]
  - [tawm-euler-chosen0.1-0.2-c0, baseline-adjusted, 0.1]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.2-c0, baseline-repeat, 0.05]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.2-c0.01, baseline-repeat, 0.05]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.2-c0.03, baseline-repeat, 0.05]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.2-c0.1, baseline-repeat, 0.05]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.2-c0.3, baseline-repeat, 0.05]
  - [tawm-euler-loguniform-per-step-chosen0.1-0.2-c0, baseline-repeat, 0.1]
  - [tawm-euler-loguniform-per-step-chosen0.1-0.2-c0, baseline-adjusted, 0.1]
