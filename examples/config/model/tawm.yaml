# The time-aware world model: dynamics, reward, Q and policy prior take Δt. The tawm-* configs
# extend this one; an entry left null takes make_tawm's own default.
name: tawm-${model.integrator}
time_aware: true
integrator: euler        # euler | rk4 | rk4_classic
preset: cpu              # tiny | cpu | 1M | 5M
dt_encoding: null        # raw | log10 | tau: how Δt enters the networks
simnorm: null            # state | increment (the published code's): where the latent is normalized
discount_dt_ref: null    # seconds: discount as a rate in time, gamma**(dt/dt_ref)
plan_dt: ${oc.select:env.plan_dt,null}  # seconds: the shortest model step MPPI takes (TAWMPlanner.plan_dt); the env config's
fixed_dt: null           # a number trains at that one Δt instead of the dt group
overrides: {}            # any make_tawm keyword, e.g. {num_samples: 256}
