# Coverage arm (issue 26, docs/decisions.md "The Δt sampler"): TAWM-Euler with Δt drawn once
# per episode, weighted by the episode's decisions so that the transitions are log-uniform (dt
# config loguniform-balanced) instead of the env config's sampler.
defaults:
  - tawm
  - override /dt@_global_.dt: loguniform-balanced
  - _self_
name: tawm-euler-loguniform-balanced
