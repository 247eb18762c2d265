# Δt drawn uniformly in [env.dt_min, env.dt_max] and redrawn within the episode, piecewise
# constant: every `segment_steps` decisions (1: at every decision), or once a segment has lasted
# `segment_time` seconds (set segment_steps to null then), as loguniform-segments.
kind: uniform
per_step: false
segment_steps: 1
segment_time: null
balanced: false
