# Ablation: Δt enters the networks through the log-time map instead of as seconds.
defaults:
  - tawm
  - _self_
name: tawm-euler-dt-tau
dt_encoding: tau
