# Issue 43's walker-walk: the development study that comes before its final design, stated before
# any of its runs. Its task is new to the package (no setting was chosen on it), so it runs the
# defaults as they stand: the recipe's TAWM-Euler with the global Δt draw (log-uniform per
# episode over [0.025, 0.4] s) and TD-MPC2 at its 0.05 s, at the recipe's 8000 steps. It measures
# the margin δ by the rule every task follows (studies/tools/margins.py: 2 % of what TD-MPC2
# gains over random actions at 0.05 s on these seeds and states), which the env config then
# states before the final design is written, and how much a seed costs on this task.
asks: >-
  On DMC walker-walk at 8000 steps, does TAWM-Euler keep TD-MPC2's return at and below 0.05 s
  and beat it above, and what margin does the rule give the final study?
development: >-
  The development seeds (0-2) and initial states: it measures walker-walk's margin and cost for
  its final design, which runs on fresh seeds and states.
env: dmc-walker-walk
overrides: []
episode_set: dev
states: shared
training_seeds: [0, 1, 2]
arms:
  tawm-euler: tawm-euler
  baseline: baseline
eval_dts: [0.025, 0.05, 0.1, 0.2, 0.4]
# both arms 8000 steps and 8001 updates, each arm's three seeds in one process, side by side;
# 10 episodes per seed and Δt from the dev initial states; random actions at 0.05 s, 10 episodes
budgets: {steps: 8000, updates: 8001, episodes_per_seed_and_dt: 10}
# the env config states none yet: this study measures it; until then not below needs the
# interval above zero
margin: 0.0
specialists: {}
# The one family (Holm over all 8): clearly above both TD-MPC2 variants at 0.1, 0.2 and 0.4 s;
# not below at 0.05 s (training) and 0.025 s, where the two variants are the one policy.
claims:
  - [tawm-euler, baseline-repeat, 0.1]
  - [tawm-euler, baseline-adjusted, 0.1]
  - [tawm-euler, baseline-repeat, 0.2]
  - [tawm-euler, baseline-adjusted, 0.2]
  - [tawm-euler, baseline-repeat, 0.4]
  - [tawm-euler, baseline-adjusted, 0.4]
  - [tawm-euler, baseline-repeat, 0.05]
  - [tawm-euler, baseline-repeat, 0.025]
