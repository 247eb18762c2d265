# A specialist of the final test (issue 43) on DMC cartpole-swingup: TD-MPC2 trained at 0.16 s, the
# evaluation Δt it is judged at, as if the task ran at that rate: its discount is TD-MPC2's
# heuristic for an episode of about 62 decisions (0.95), not the default Δt's. A reference (reference:
# true): beside the claims against the baseline, the claim that one TAWM model is not below it
# at 0.16 s.
defaults:
  - baseline
  - _self_
name: specialist-dt0.16
fixed_dt: 0.16
discount: 0.95
reference: true
