# Issue 28: TAWM-Euler trained on a loop that jitters and commands that arrive late (timing
# config jitter-latency), training and planning with the latency (docs/transforms.md).
defaults:
  - tawm
  - override /timing@_global_.timing: jitter-latency
  - _self_
name: tawm-euler-timing
