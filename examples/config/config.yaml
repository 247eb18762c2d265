# TAWM / TD-MPC2 training recipe. Compose with config groups, e.g.
#   python examples/train.py model=baseline
#   python examples/train.py env=pde-burgers model=tawm-rk4
defaults:
  - dt: loguniform       # the paper's; an env config may choose another (before env: it can)
  - env: pendulum
  - timing: none         # deployment timing in training (a model config may choose its own)
  - model: tawm-euler    # a model config may choose its own dt too (after env: it wins)
  - log: csv
  - collector: single  # single | multi | ray (docs/scale-out.md)
  - _self_

seed: 0
# a list trains those seeds in this process, lockstep, with one stacked update (each seed the
# run seed=s would be, in its own run_dir: docs/batched-seeds.md); null trains `seed` alone
seeds: null
# The protocol's two sets (docs/results.md, "How a claim is judged"). Settings are chosen on the
# development training seeds and initial states; a headline study trains fresh seeds (the first
# n of test_seeds) and is evaluated once on the test initial states, used for nothing else.
# Episode i of a sweep's k-th evaluation Δt starts from the seed episode_seeds.<set> + 1000 k + i
# (evaluate.py / main_job.py --episode-set); training environments are seeded with `seed`.
dev_seeds: [0, 1, 2]
test_seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109]
# the final set (issue 43): seeds and initial states no study has used (studies/test-sets.yaml)
final_seeds: [200, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216, 217, 218, 219]
# the set of the planner choosing its step (issue 44), as fresh as the final set and apart from it
durations_seeds: [300, 301, 302, 303, 304, 305, 306, 307, 308, 309, 310, 311, 312, 313, 314, 315, 316, 317, 318, 319]
episode_seeds:
  dev: 12345
  test: 7100000
  final: 9300000
  durations: 11500000
device: cpu
threads: null            # torch threads; null: 1 for the tiny and cpu presets (faster), else torch's default
total_steps: 8000        # environment steps (decisions); docs/decisions.md, "8000 steps and 30 episodes"
eval_episodes: 30        # episodes per model and Δt in the main job's sweep (same section)
seed_steps: 1000         # random-action steps before learning starts
seed_updates: ${seed_steps}  # updates run in one burst when the seed phase ends (TD-MPC2's)
# null: the seed actions are uniform in the bounds (TD-MPC2's); uniform: each one is also scaled
# by a factor drawn uniformly in [0, 1] at every step, so that the data holds small actions too
# (in 8 dimensions a uniform draw is never near zero). On Wave it did not help: docs/pde.md.
seed_action_scale: null
updates_per_step: 1
num_envs: 1              # environments per collector (per worker with collector=multi or ray)
collect_chunk: 16        # steps per environment per collector batch when num_envs > 1 or workers > 1
batch_size: null         # sub-trajectories per update; null: the preset's
buffer_size: ${total_steps}  # TD-MPC2 keeps every transition of the run
collect_with: planner    # planner | prior (act from the policy prior alone)
optim:
  lr: 3.0e-4
  encoder_lr_scale: 0.3
  grad_clip: 20.0
  target_tau: 0.01
checkpoint:
  interval: 1000         # steps between checkpoints, each at the next episode boundary (docs/reliability.md)
  keep_last: 2
  include_replay_buffer: true   # false: smaller checkpoints; a resumed run refills its buffer first
resume: false            # true: continue run_dir's last checkpoint
run_dir: runs/${env.name}/${model.name}-seed${seed}
progress: true
log_interval: 250
