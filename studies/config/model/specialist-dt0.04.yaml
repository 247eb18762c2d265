# A specialist of the final test (issue 43) on DMC cartpole-swingup: TD-MPC2 trained at 0.04 s, the
# evaluation Δt it is judged at, as if the task ran at that rate: its discount is TD-MPC2's
# heuristic for an episode of 250 decisions (0.98), not the default Δt's. A reference (reference:
# true): beside the claims against the baseline, the claim that one TAWM model is not below it
# at 0.04 s.
defaults:
  - baseline
  - _self_
name: specialist-dt0.04
fixed_dt: 0.04
discount: 0.98
reference: true
