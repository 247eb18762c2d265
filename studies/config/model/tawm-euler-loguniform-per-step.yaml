# Coverage arm (issue 26, docs/decisions.md "The Δt sampler"): TAWM-Euler with Δt redrawn
# log-uniformly at every decision (dt config loguniform-segments, segment_steps 1) instead of the
# env config's sampler.
defaults:
  - tawm
  - override /dt@_global_.dt: loguniform-segments
  - _self_
name: tawm-euler-loguniform-per-step
