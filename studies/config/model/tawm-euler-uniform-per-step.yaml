# Coverage arm (issue 26, docs/decisions.md "The Δt sampler"): TAWM-Euler with Δt redrawn
# uniformly at every decision (dt config uniform-segments, segment_steps 1) instead of the env
# config's per-episode draw.
defaults:
  - tawm
  - override /dt@_global_.dt: uniform-segments
  - _self_
name: tawm-euler-uniform-per-step
