# Δt redrawn every second of simulated time within the episode (piecewise constant), each
# segment's draw weighted by its decisions so that the transitions are log-uniform in
# [env.dt_min, env.dt_max] (loguniform-segments with segment_time 1 s and balanced draws).
defaults:
  - loguniform-segments
  - _self_
segment_steps: null
segment_time: 1.0
balanced: true
