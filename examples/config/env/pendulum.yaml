# Gymnasium Pendulum-v1: its `dt` is the control interval (default 0.05 s); actions are
# rescaled to [-1, 1] (torchrl.envs.ActionScaling). Episodes last 10 s of physical time at
# every Δt.
defaults:
  # TAWM draws Δt uniformly per episode here: an episode at Δt holds 10/Δt transitions, so
  # uniform episodes make the transitions log-uniform in Δt, which did better at 0.2 s than
  # log-uniform episodes (docs/decisions.md, "TAWM on Pendulum draws the time step uniformly per
  # episode").
  - override /dt@_global_.dt: uniform
kind: gym
name: Pendulum-v1
default_dt: 0.05
dt_min: 0.01
dt_max: 0.2
episode_time: 10.0
# TAWM's planner searches with model steps of at least 0.1 s (TAWMPlanner.plan_dt), twice the
# task's default Δt: 3 steps look 0.3 s ahead where TD-MPC2 at 0.05 s looks 0.15 s. At 0.01 s a
# 3-step search at the control Δt looks 0.03 s ahead and lost to TD-MPC2; 0.05-s steps closed
# most of that gap, 0.1-s steps put TAWM above the baseline at and below 0.05 s (docs/decisions.md,
# "Pendulum's TAWM plans with model steps of at least 0.1 s").
plan_dt: 0.1
eval_dts: [0.01, 0.02, 0.05, 0.1, 0.2]
# The practical-equivalence margin δ of the verdict's "not below" (docs/results.md, "How a claim
# is judged"), by the one rule of every task: 2 % of what the fixed-Δt baseline gains over
# random actions at its training Δt on the development set, stated before the test studies ran
# (results/all-tasks/margins: baseline −0.3025 over dev seeds 0-2, random −6.2040, 10 episodes each).
margin: 0.118
