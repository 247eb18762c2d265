# Δt drawn once per episode, uniformly in [env.dt_min, env.dt_max].
kind: uniform
per_step: false
