# Ablation: TAWM-Euler planning with model steps of the control Δt at every Δt (no plan_dt),
# in training and evaluation: the recipe's default before issue 13 (docs/decisions.md).
defaults:
  - tawm
  - _self_
name: tawm-euler-no-plan-dt
plan_dt: null
