# Deployment timing in the training environments (docs/transforms.md: "A control loop that
# jitters", "Commands that arrive late"): none, every decision runs the drawn Δt at once. With
# latency, a time-aware model trains and plans with it (TAWMLoss / TAWMPlanner latency=True);
# with jitter, it plans with the nominal Δt.
jitter: null             # relative spread σ of each decision's Δt around the drawn one
jitter_bound: 2.0        # where the normal draws are truncated, in standard deviations
latency: null            # ℓ / Δt: a fraction in (0, 1), or [low, high] drawn uniformly
latency_per_step: false  # draw ℓ at every decision (else once per episode)
