# Issue 44's test on Pendulum, stated before any of its runs: the planner that chooses how long
# each decision lasts (TAWMPlanner durations=DurationSearch, examples/durations_sweep.py) against
# TD-MPC2. A test: the durations set's 20 training seeds (300-319) and initial states
# (episode_seeds.durations, each training seed its own: --states per-seed), which no study has
# used (studies/test-sets.yaml). Its settings were chosen on the development seeds and states, by
# the rules those studies' designs stated before they ran:
#   - the training draw, Δt redrawn log-uniformly at every decision, and the cost per decision,
#     0: studies/pendulum/durations-dev (results/pendulum/durations-dev/sweep.md);
#   - Δt_max, 0.2 s (the env config's): the proposal of the tool studies/pendulum/dt-max-dev chose
#     (results/pendulum/dt-max-dev/compare.md).
asks: >-
  On 20 fresh seeds and states of Pendulum, does TAWM's planner choosing its own step keep
  TD-MPC2's return at TD-MPC2's 0.05 s with fewer decisions per second, and beat TD-MPC2 at 0.1 s
  when no decision may last less than 0.1 s?
development: false
env: pendulum
overrides: []
episode_set: durations
states: per-seed
training_seeds: [300, 301, 302, 303, 304, 305, 306, 307, 308, 309, 310, 311, 312, 313, 314, 315, 316, 317, 318, 319]
# model configs: TAWM-Euler trained on Δt redrawn log-uniformly at every decision, and TD-MPC2
arms:
  tawm-euler-loguniform-per-step: tawm-euler-loguniform-per-step
  baseline: baseline
eval_dts: [0.01, 0.02, 0.05, 0.1, 0.2]
# both arms 8000 steps and 8001 updates (equal steps: the claims are of the planner on a model
# trained as TD-MPC2 is, issue 43's final tests weigh the budgets). The TAWM arm's planner then
# chooses its durations: in [0.01, 0.2] s at cost 0, paired with the sweep's episodes at 0.05 s;
# in [0.1, 0.2] s at cost 0 (at most 10 decisions per second), paired at 0.1 s. The Δt sweep
# of both arms at the five Δt is the Pareto plot's fixed-Δt points, beside the claims.
budgets: {steps: 8000, updates: 8001, episodes_per_seed_and_dt: 10}
margin: 0.118
specialists: {}
# The one family (Holm over all 4): at TD-MPC2's 0.05 s, the chosen durations not below TD-MPC2
# and making fewer decisions per second (the issue's "at TD-MPC2's return, fewer decisions");
# under at most 10 decisions per second, clearly above both TD-MPC2 variants at 0.1 s (the
# issue's "at a fixed decision budget, higher return").
claims:
  - [tawm-euler-loguniform-per-step-chosen0.01-0.2-c0, baseline-repeat, 0.05]
  - [tawm-euler-loguniform-per-step-chosen0.01-0.2-c0, baseline-repeat, 0.05, fewer-decisions]
  - [tawm-euler-loguniform-per-step-chosen0.1-0.2-c0, baseline-repeat, 0.1]
  - [tawm-euler-loguniform-per-step-chosen0.1-0.2-c0, baseline-adjusted, 0.1]
