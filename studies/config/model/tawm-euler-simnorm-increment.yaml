# Ablation: SimNorm on the dynamics' increment (the published code's) instead of the state.
defaults:
  - tawm
  - _self_
name: tawm-euler-simnorm-increment
simnorm: increment
