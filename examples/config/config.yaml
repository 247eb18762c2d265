# TAWM / TD-MPC2 training recipe. Compose with config groups, e.g.
#   python examples/train.py model=baseline
#   python examples/train.py env=pde-burgers model=tawm model.integrator=rk4
defaults:
  - env: pendulum
  - model: tawm
  - dt: loguniform
  - log: csv
  - _self_

seed: 0
device: cpu
threads: null            # torch threads; null: 1 for the tiny and cpu presets (faster), else torch's default
total_steps: 6000        # environment steps (decisions)
seed_steps: 1000         # random-action steps before learning starts
seed_updates: ${seed_steps}  # updates run in one burst when the seed phase ends (TD-MPC2's)
updates_per_step: 1
num_envs: 1
collect_chunk: 16        # steps per environment per collector batch when num_envs > 1
batch_size: null         # sub-trajectories per update; null: the preset's
buffer_size: ${total_steps}  # TD-MPC2 keeps every transition of the run
collect_with: planner    # planner | prior (act from the policy prior alone)
optim:
  lr: 3.0e-4
  encoder_lr_scale: 0.3
  grad_clip: 20.0
  target_tau: 0.01
checkpoint:
  interval: 1000         # steps between checkpoints
  keep_last: 2
  include_replay_buffer: true   # false: smaller checkpoints; a resumed run refills its buffer first
resume: false            # true: continue run_dir's last checkpoint
run_dir: runs/${env.name}/${model.name}-seed${seed}
progress: true
log_interval: 250
