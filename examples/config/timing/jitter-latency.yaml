# Issue 28's training timing: each decision's Δt jittered by σ = 0.25 (truncated at 1.9
# standard deviations, as in the study's evaluation, where σ = 0.5 must keep Δt positive) and
# commands late by ℓ / Δt drawn uniformly in [0.01, 0.75] once per episode, which covers the
# evaluation's ℓ / Δt of 0.25, 0.5 and 0.75.
defaults:
  - none
  - _self_
jitter: 0.25
jitter_bound: 1.9
latency: [0.01, 0.75]
