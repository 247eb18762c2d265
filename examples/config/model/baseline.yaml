# Plain TD-MPC2 (TorchRL's own), trained at one fixed Δt: the environment's default.
name: baseline
time_aware: false
integrator: none
preset: cpu
dt_encoding: raw
simnorm: increment
discount_dt_ref: null
fixed_dt: ${env.default_dt}   # overrides the dt group: the baseline sees one Δt only
overrides: {}
