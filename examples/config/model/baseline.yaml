# Plain TD-MPC2 (TorchRL's own), trained at one fixed Δt: the environment's default.
name: baseline
time_aware: false
integrator: none         # no Δt, no integrator: what the sweep records and the verdict reads
preset: cpu
dt_encoding: null
simnorm: null
discount_dt_ref: null
plan_dt: null            # a fixed-rate model has one model step: its training Δt
fixed_dt: ${env.default_dt}   # overrides the dt group: the baseline sees one Δt only
overrides: {}
