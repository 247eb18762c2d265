# Ablation: TAWM-Euler planning with model steps of at least 0.05 s (the task's default Δt) in
# training and evaluation, instead of Pendulum's 0.1 s: the recipe's default between issue 13's
# two changes (docs/decisions.md, "Pendulum's TAWM plans with model steps of at least 0.1 s").
defaults:
  - tawm
  - _self_
name: tawm-euler-plan-dt0.05
plan_dt: 0.05
