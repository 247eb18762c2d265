# TAWM-Euler as trained by default, run for fewer environment steps so that its training data
# spans the baseline's simulated time: the other budget unit of a study (docs/results.md,
# "Both budgets"). The steps are the study's (main_job.py --steps): on Pendulum, TD-MPC2's
# 8000 steps at 0.05 s are 400 s, and TAWM's transitions (log-uniform in [0.01, 0.2] s,
# mean 0.19 / ln 20 = 0.0634 s) reach 400 s in about 6300 steps.
defaults:
  - tawm
  - _self_
name: tawm-euler-time-matched
