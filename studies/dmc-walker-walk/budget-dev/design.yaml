# Issue 43's walker-walk, second development study, stated before any of its runs. At the
# recipe's 8000 steps neither model walks (results/dmc-walker-walk/dev-seeds: both about 0.15 per
# step at 0.05 s against 0.038 for random actions, the training return still rising), so a final
# there would compare two models that have not learned the task. This study trains the same two
# arms, on the same development seeds and initial states, for three times the steps, and
# measures what the walker final needs: whether 24000 steps is a budget where TD-MPC2 has
# learned to walk, the margin the rule gives at that budget (2 % of what TD-MPC2 gains over
# random actions at 0.05 s; the random-action sweep on these states is on record,
# results/all-tasks/margins/dmc-walker-walk-random-action.csv), and the cost of a seed.
asks: >-
  On DMC walker-walk at 24000 steps, does TAWM-Euler keep TD-MPC2's return at and below 0.05 s
  and beat it above, and what margin and cost per seed does that budget give the final study?
development: >-
  The development seeds (0-2) and initial states, spent by dev-seeds before it: it chooses the
  walker final's budget and measures its margin, for a final that runs on fresh seeds and states.
env: dmc-walker-walk
# the margin the env config states is the rule's at 8000 steps; at 24000 it is measured here, so
# until then "not below" needs the interval above zero
overrides: [total_steps=24000, env.margin=0.0]
episode_set: dev
states: shared
training_seeds: [0, 1, 2]
arms:
  tawm-euler: tawm-euler
  baseline: baseline
eval_dts: [0.025, 0.05, 0.1, 0.2, 0.4]
# both arms 24000 steps and 24001 updates, each arm's three seeds in one process, side by side;
# 10 episodes per seed and Δt from the dev initial states
budgets: {steps: 24000, updates: 24001, episodes_per_seed_and_dt: 10}
margin: 0.0
specialists: {}
# The one family (Holm over all 8), dev-seeds' at the larger budget: clearly above both TD-MPC2
# variants at 0.1, 0.2 and 0.4 s; not below at 0.05 s (training) and 0.025 s.
claims:
  - [tawm-euler, baseline-repeat, 0.1]
  - [tawm-euler, baseline-adjusted, 0.1]
  - [tawm-euler, baseline-repeat, 0.2]
  - [tawm-euler, baseline-adjusted, 0.2]
  - [tawm-euler, baseline-repeat, 0.4]
  - [tawm-euler, baseline-adjusted, 0.4]
  - [tawm-euler, baseline-repeat, 0.05]
  - [tawm-euler, baseline-repeat, 0.025]
