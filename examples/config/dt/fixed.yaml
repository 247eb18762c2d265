# Δt held at the environment's default: how a fixed-rate baseline is trained.
kind: fixed
per_step: false
