# Δt drawn once per episode, log-uniformly in [env.dt_min, env.dt_max] (the paper's default).
kind: loguniform
per_step: false
