# Coverage arm (issue 26, docs/decisions.md "The Δt sampler"): TAWM-Euler with Δt redrawn
# every second of simulated time, each draw balanced over its decisions (dt config
# loguniform-segments-1s) instead of the env config's sampler.
defaults:
  - tawm
  - override /dt@_global_.dt: loguniform-segments-1s
  - _self_
name: tawm-euler-loguniform-segments
