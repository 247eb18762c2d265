# TAWM with the Euler integrator: the recipe's default model (tawm.yaml as it is).
defaults:
  - tawm
  - _self_
