# Ablation: the discount as a rate in time, gamma**(Δt/Δt_ref), with Δt_ref the env's default.
defaults:
  - tawm
  - _self_
name: tawm-euler-discount-rate
discount_dt_ref: ${env.default_dt}
