# A reference, not a competitor: TD-MPC2 trained at 0.1 s, the best a fixed-rate model does
# there. main_job.py sweeps it and leaves it out of the verdict (reference: true).
defaults:
  - baseline
  - _self_
name: oracle-dt0.1
fixed_dt: 0.1
reference: true
