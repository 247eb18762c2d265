# Issue 44's comparison of the two ways of finding Δt_max, on Pendulum, stated before any of its
# runs: what the model-error probe (examples/dt_max.py) and the bandit over candidates
# (examples/dt_max_bandit.py, Chatterjee & Khardon's manner) propose, and what TAWM-Euler trained
# to each candidate scores, so that each proposal is judged against the candidates' own sweeps.
asks: >-
  Which Δt_max do the model-error probe and the bandit propose on Pendulum, and which candidate
  Δt_max (0.1, 0.2, 0.4, 0.8 s) gives TAWM-Euler the most claims against TD-MPC2 from 0.01 to
  0.4 s?
development: >-
  The development seeds (0-2) and initial states: it chooses which Δt_max tool the final study
  of the chosen durations uses, before that study runs on fresh seeds and states.
env: pendulum
# 0.4 s joins the sweep: the candidates above the env config's top (0.2 s) are trained for it
overrides: ["env.eval_dts=[0.01,0.02,0.05,0.1,0.2,0.4]"]
episode_set: dev
states: shared
training_seeds: [0, 1, 2]
# TAWM-Euler with Δt uniform per episode in [0.01, Δt_max] (Pendulum's draw) at each candidate
# (tawm-euler is the env config's 0.2 s), and TD-MPC2 at 0.05 s
arms:
  tawm-euler-dt-max0.1: tawm-euler-dt-max0.1
  tawm-euler: tawm-euler
  tawm-euler-dt-max0.4: tawm-euler-dt-max0.4
  tawm-euler-dt-max0.8: tawm-euler-dt-max0.8
  baseline: baseline
eval_dts: [0.01, 0.02, 0.05, 0.1, 0.2, 0.4]
# every arm 8000 steps and 8001 updates, each arm's three seeds in one process. The proposers,
# per training seed: the probe on the seed's tawm-euler-dt-max0.8 run (dt_max.py --dts 0.05 0.1
# 0.2 0.4 0.8 --tolerance 0.5, reference the default 0.05 s, 4 episodes per Δt); the bandit
# with the candidates as arms, 8000 steps in all (one run's budget), 1000 a pull, 4 score
# episodes, its defaults otherwise (dt_max_bandit.py --seed s). Each proposer's proposal is the
# median of its three seeds'.
budgets: {steps: 8000, updates: 8001, episodes_per_seed_and_dt: 10, bandit_steps: 8000}
margin: 0.118
specialists: {}
# The one family (Holm over all 36): each candidate clearly above both TD-MPC2 variants at 0.1,
# 0.2 and 0.4 s, and not below it at 0.05, 0.02 and 0.01 s.
# The rule the final design takes from it: the best candidate is the one with the most claims
# shown (a tie: the higher mean over the six Δt of its seed-mean reward); the final study's
# Δt_max tool is the proposer whose proposal lies fewer octaves from the best candidate (a tie:
# the probe, which needs one run where the bandit needs one per candidate).
claims:
  - [tawm-euler-dt-max0.1, baseline-repeat, 0.1]
  - [tawm-euler-dt-max0.1, baseline-adjusted, 0.1]
  - [tawm-euler-dt-max0.1, baseline-repeat, 0.2]
  - [tawm-euler-dt-max0.1, baseline-adjusted, 0.2]
  - [tawm-euler-dt-max0.1, baseline-repeat, 0.4]
  - [tawm-euler-dt-max0.1, baseline-adjusted, 0.4]
  - [tawm-euler-dt-max0.1, baseline-repeat, 0.05]
  - [tawm-euler-dt-max0.1, baseline-repeat, 0.02]
  - [tawm-euler-dt-max0.1, baseline-repeat, 0.01]
  - [tawm-euler, baseline-repeat, 0.1]
  - [tawm-euler, baseline-adjusted, 0.1]
  - [tawm-euler, baseline-repeat, 0.2]
  - [tawm-euler, baseline-adjusted, 0.2]
  - [tawm-euler, baseline-repeat, 0.4]
  - [tawm-euler, baseline-adjusted, 0.4]
  - [tawm-euler, baseline-repeat, 0.05]
  - [tawm-euler, baseline-repeat, 0.02]
  - [tawm-euler, baseline-repeat, 0.01]
  - [tawm-euler-dt-max0.4, baseline-repeat, 0.1]
  - [tawm-euler-dt-max0.4, baseline-adjusted, 0.1]
  - [tawm-euler-dt-max0.4, baseline-repeat, 0.2]
  - [tawm-euler-dt-max0.4, baseline-adjusted, 0.2]
  - [tawm-euler-dt-max0.4, baseline-repeat, 0.4]
  - [tawm-euler-dt-max0.4, baseline-adjusted, 0.4]
  - [tawm-euler-dt-max0.4, baseline-repeat, 0.05]
  - [tawm-euler-dt-max0.4, baseline-repeat, 0.02]
  - [tawm-euler-dt-max0.4, baseline-repeat, 0.01]
  - [tawm-euler-dt-max0.8, baseline-repeat, 0.1]
  - [tawm-euler-dt-max0.8, baseline-adjusted, 0.1]
  - [tawm-euler-dt-max0.8, baseline-repeat, 0.2]
  - [tawm-euler-dt-max0.8, baseline-adjusted, 0.2]
  - [tawm-euler-dt-max0.8, baseline-repeat, 0.4]
  - [tawm-euler-dt-max0.8, baseline-adjusted, 0.4]
  - [tawm-euler-dt-max0.8, baseline-repeat, 0.05]
  - [tawm-euler-dt-max0.8, baseline-repeat, 0.02]
  - [tawm-euler-dt-max0.8, baseline-repeat, 0.01]
