# The paper's per-episode log-uniform draw (as tawm-euler-loguniform), given the baseline's
# simulated time instead of its steps: the other budget unit of a coverage study (issue 26;
# docs/results.md, "Both budgets"). Train it with `main_job.py --simulated-time SECONDS`.
defaults:
  - tawm
  - override /dt@_global_.dt: loguniform
  - _self_
name: tawm-euler-loguniform-time-matched
