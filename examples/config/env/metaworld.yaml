# Meta-World, the TAWM paper's convention: Δt is the MuJoCo timestep (default 2.5 ms) and one
# decision spans 10·Δt (two action repeats over Meta-World's frame skip of 5).
# Built by torchrl_tawm.envs.metaworld.make_metaworld_env(task, seed=...), wrapped in
# VariableDtTransform(sampler, max_steps=EPISODE_DECISIONS) (torchrl_tawm.envs.metaworld).
# Usage (once the recipe lands): python examples/train.py env=metaworld env.task=assembly
name: metaworld-${env.task}
kind: metaworld
task: assembly          # one of the paper's nine: assembly, basketball, box-close, faucet-open,
                        # hammer, handle-pull, lever-pull, pick-out-of-hole, sweep-into
default_dt: 0.0025      # Meta-World's own timestep, s (used during the seed phase)
dt_sampler: log-uniform # the paper's default
dt_min: 0.001
dt_max: 0.05
dt_max_schedule:        # training steps -> Δt_max, widening over the first 200k steps
  0: 0.02
  100000: 0.03
  200000: 0.05
eval_dts: [0.001, 0.0025, 0.005, 0.01, 0.02, 0.03, 0.05]
episode_decisions: 100
decision_span: 10       # a decision spans 10·Δt of simulated time (recipe.envs.decision_span; the
                        # training records' simulated time counts it)
action_repeat: 2
preset: 5M
total_steps: 1500000
published_steps: 1500000   # the budget a study's note compares its steps with (main_job.py)
published_by: the TAWM paper per Meta-World task
# The margin δ of the "not below" claims on success (the verdict's rate interval), by the rule of
# every task (docs/results.md, "How a claim is judged"): 2 % of what TD-MPC2 gains over random
# actions at 2.5 ms, here TD-MPC2's published success at the studies' 100k steps (faucet-open
# 0.933, box-close 0.833; results/all-tasks/margins/metaworld-tdmpc2-published.csv) against random actions
# on the dev initial states (0 and 0, results/all-tasks/margins). A task not named is judged with 0. Return
# keeps margin null (0): no baseline of ours was trained on the development seeds.
success_margins:
  faucet-open: 0.0187
  box-close: 0.0167
