# TAWM with the paper's RK4 integrator.
defaults:
  - tawm
  - _self_
integrator: rk4
