# Δt drawn log-uniformly in [env.dt_min, env.dt_max] and redrawn within the episode, piecewise
# constant: every `segment_steps` decisions (1: at every decision), or once a segment has lasted
# `segment_time` seconds (set segment_steps to null then). With segment_time, balanced: true
# weighs each segment by its decisions so that the transitions are log-uniform.
kind: loguniform
per_step: false
segment_steps: 1
segment_time: null
balanced: false
