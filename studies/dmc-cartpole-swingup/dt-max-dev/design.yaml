# Issue 44's comparison of the two ways of finding Δt_max on DMC cartpole-swingup, stated before
# any of its runs: studies/pendulum/dt-max-dev's procedure on this task. What the model-error probe
# (examples/dt_max.py) and the bandit over candidates (examples/dt_max_bandit.py, Chatterjee &
# Khardon's manner) propose, and what TAWM-Euler trained to each candidate scores, so that each
# proposal is judged against the candidates' own sweeps.
asks: >-
  Which Δt_max do the model-error probe and the bandit propose on cartpole-swingup, and which
  candidate Δt_max (0.04, 0.08, 0.16, 0.2 s) gives TAWM-Euler the most claims against TD-MPC2
  from 0.01 to 0.2 s?
development: >-
  The development seeds (0-2) and initial states: it chooses the Δt_max tool and the Δt_max of
  the cartpole test of the chosen durations, before that study runs on fresh seeds and states.
env: dmc-cartpole-swingup
# 0.2 s joins the sweep: the top candidate is trained for it. Candidates go an octave down from the
# env config's 0.16 s twice, and up to 0.2 s, the top of the range DMControlDtAdapter accepts
# for cartpole (20 control timesteps): no octave above 0.16 s fits it
overrides: ["env.eval_dts=[0.01,0.02,0.04,0.08,0.16,0.2]"]
episode_set: dev
states: shared
training_seeds: [0, 1, 2]
# TAWM-Euler with the env config's draw (one Δt per episode, balanced so that the transitions are
# log-uniform) in [0.01, Δt_max] at each candidate (tawm-euler is the env config's 0.16 s), and
# TD-MPC2 at 0.02 s
arms:
  tawm-euler-dt-max0.04: tawm-euler-dt-max0.04
  tawm-euler-dt-max0.08: tawm-euler-dt-max0.08
  tawm-euler: tawm-euler
  tawm-euler-dt-max0.2: tawm-euler-dt-max0.2
  baseline: baseline
eval_dts: [0.01, 0.02, 0.04, 0.08, 0.16, 0.2]
# every arm 8000 steps and 8001 updates, each arm's three seeds in one process. The proposers,
# per training seed: the probe on the seed's tawm-euler-dt-max0.2 run (dt_max.py --dts 0.02 0.04
# 0.08 0.16 0.2 --tolerance 0.5, reference the default 0.02 s, 4 episodes per Δt); the bandit
# with the candidates as arms, 8000 steps in all (one run's budget), 1000 a pull, 4 score
# episodes, its defaults otherwise (dt_max_bandit.py --seed s). Each proposer's proposal is the
# median of its three seeds'.
budgets: {steps: 8000, updates: 8001, episodes_per_seed_and_dt: 10, bandit_steps: 8000}
margin: 0.0074
specialists: {}
# The one family (Holm over all 40): each candidate clearly above both TD-MPC2 variants at 0.04,
# 0.08, 0.16 and 0.2 s, and not below it at 0.02 and 0.01 s.
# The rule the cartpole test takes from it (Pendulum's): the best candidate is the one with the
# most claims shown (a tie: the higher mean over the six Δt of its seed-mean reward); the test's
# Δt_max tool is the proposer whose proposal lies fewer octaves from the best candidate (a tie:
# the probe, which needs one run where the bandit needs one per candidate), and its Δt_max is
# that proposer's proposal.
claims:
  - [tawm-euler-dt-max0.04, baseline-repeat, 0.04]
  - [tawm-euler-dt-max0.04, baseline-adjusted, 0.04]
  - [tawm-euler-dt-max0.04, baseline-repeat, 0.08]
  - [tawm-euler-dt-max0.04, baseline-adjusted, 0.08]
  - [tawm-euler-dt-max0.04, baseline-repeat, 0.16]
  - [tawm-euler-dt-max0.04, baseline-adjusted, 0.16]
  - [tawm-euler-dt-max0.04, baseline-repeat, 0.2]
  - [tawm-euler-dt-max0.04, baseline-adjusted, 0.2]
  - [tawm-euler-dt-max0.04, baseline-repeat, 0.02]
  - [tawm-euler-dt-max0.04, baseline-repeat, 0.01]
  - [tawm-euler-dt-max0.08, baseline-repeat, 0.04]
  - [tawm-euler-dt-max0.08, baseline-adjusted, 0.04]
  - [tawm-euler-dt-max0.08, baseline-repeat, 0.08]
  - [tawm-euler-dt-max0.08, baseline-adjusted, 0.08]
  - [tawm-euler-dt-max0.08, baseline-repeat, 0.16]
  - [tawm-euler-dt-max0.08, baseline-adjusted, 0.16]
  - [tawm-euler-dt-max0.08, baseline-repeat, 0.2]
  - [tawm-euler-dt-max0.08, baseline-adjusted, 0.2]
  - [tawm-euler-dt-max0.08, baseline-repeat, 0.02]
  - [tawm-euler-dt-max0.08, baseline-repeat, 0.01]
  - [tawm-euler, baseline-repeat, 0.04]
  - [tawm-euler, baseline-adjusted, 0.04]
  - [tawm-euler, baseline-repeat, 0.08]
  - [tawm-euler, baseline-adjusted, 0.08]
  - [tawm-euler, baseline-repeat, 0.16]
  - [tawm-euler, baseline-adjusted, 0.16]
  - [tawm-euler, baseline-repeat, 0.2]
  - [tawm-euler, baseline-adjusted, 0.2]
  - [tawm-euler, baseline-repeat, 0.02]
  - [tawm-euler, baseline-repeat, 0.01]
  - [tawm-euler-dt-max0.2, baseline-repeat, 0.04]
  - [tawm-euler-dt-max0.2, baseline-adjusted, 0.04]
  - [tawm-euler-dt-max0.2, baseline-repeat, 0.08]
  - [tawm-euler-dt-max0.2, baseline-adjusted, 0.08]
  - [tawm-euler-dt-max0.2, baseline-repeat, 0.16]
  - [tawm-euler-dt-max0.2, baseline-adjusted, 0.16]
  - [tawm-euler-dt-max0.2, baseline-repeat, 0.2]
  - [tawm-euler-dt-max0.2, baseline-adjusted, 0.2]
  - [tawm-euler-dt-max0.2, baseline-repeat, 0.02]
  - [tawm-euler-dt-max0.2, baseline-repeat, 0.01]
