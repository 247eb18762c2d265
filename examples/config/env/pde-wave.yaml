# control-gym's wave as a batched torch environment (torchrl_tawm.envs.make_pde_env).
# The recipe calls make_pde_env(task, num_envs=..., device=..., seed=..., default_dt=...)
# and adds VariableDtTransform(sampler, max_time=episode_time, min_steps=..., max_steps=...).
defaults:
  # TAWM redraws Δt every 1 s of simulated time within the episode, each draw weighted by its
  # decisions so that the transitions are log-uniform: chosen on development seeds by the rule
  # of results/pde-wave/coverage, reported on its test seeds (docs/decisions.md, "The Δt draw
  # of each family"); dt=loguniform is the paper's per-episode draw
  - override /dt@_global_.dt: loguniform-segments-1s
name: pde-wave
kind: pde
task: wave
default_dt: 0.1          # control-gym's default sample time, s
dt_min: 0.01               # the paper's training range of Δt, s
dt_max: 1.0
eval_dts: [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 0.75, 1.0]
# episode length in decisions, as TAWM: clip(ceil(episode_time / Δt), episode_min_steps,
# episode_max_steps) (torchrl_tawm.envs.episode_steps, where the transform truncates;
# torchrl_tawm.envs.PDE_EPISODE_*); the env itself does not truncate
episode_time: 10.0
action_limit: 1.0        # actions clipped to [-action_limit, action_limit] (control-gym's 1); another
                         # value maps the planner's [-1, 1] onto it (ActionScaling)
episode_min_steps: 100
episode_max_steps: 500
num_envs: 1
published_steps: 1000000   # the budget a study's note compares its steps with (main_job.py)
published_by: the TAWM paper on Wave
# The practical-equivalence margin δ of the verdict's "not below" (docs/results.md, "How a claim
# is judged"), by the one rule of every task: 2 % of |baseline − random actions| at the training
# Δt on the development set (results/all-tasks/margins: baseline -2954.7026 over dev seeds 0-2, random
# -2007.6172, 10 episodes each), stated after this task's development study ran, before it was judged
# again by it.
# Here the baseline does worse than random actions: the rule takes the size of the gap, and the
# margin says how close TAWM must come to a baseline that has learned nothing useful.
margin: 18.9417
