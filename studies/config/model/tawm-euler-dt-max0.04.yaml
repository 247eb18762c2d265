# @package _global_
# An arm of the Δt_max development study on cartpole (issue 44,
# studies/dmc-cartpole-swingup/dt-max-dev): TAWM-Euler as trained by default, on Δt up to 0.04 s
# (env.dt_max) instead of the env config's top. A model config sets the range because a study's
# arms are model configs, each named by its runs; the package is global so that it reaches
# env.dt_max (the model group comes after env: it wins).
defaults:
  - /model/tawm-euler@model
  - _self_
model:
  name: tawm-euler-dt-max0.04
env:
  dt_max: 0.04
