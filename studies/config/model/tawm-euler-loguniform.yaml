# Ablation: TAWM-Euler trained with Δt drawn log-uniformly per episode instead of the env
# config's sampler (docs/decisions.md, "The Δt sampler").
defaults:
  - tawm
  - override /dt@_global_.dt: loguniform
  - _self_
name: tawm-euler-loguniform
