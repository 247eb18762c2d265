# Δt drawn once per episode so that the *transitions* are log-uniform in [env.dt_min, env.dt_max]:
# an episode at Δt holds T/Δt decisions, so the episodes' Δt are weighted by 1/decisions
# (torchrl_tawm.TransitionBalancedDt, the env config's episode limits). With T/Δt decisions this
# is a uniform draw of the episodes.
kind: loguniform
per_step: false
balanced: true
