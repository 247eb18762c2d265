# TAWM-Euler as trained by default, given the baseline's simulated time instead of its steps: the
# other budget unit of a study (docs/results.md, "Both budgets"). Train it with
# `main_job.py --simulated-time SECONDS` (each run then takes the steps whose data span SECONDS
# of simulated time under its own Δt draws): on Pendulum TD-MPC2's 8000 steps at 0.05 s span
# 400 s, which TAWM's draws reach in fewer steps and updates (its transitions average more than
# 0.05 s).
defaults:
  - tawm
  - _self_
name: tawm-euler-time-matched
