# DeepMind Control walker-walk through TorchRL's DMControlEnv (the dmc extra). Δt is the
# control interval: each decision integrates floor(Δt / 2.5 ms) physics steps at the task's own
# 2.5 ms timestep plus one at the remainder (torchrl_tawm.envs.dmc.DMControlDtAdapter, accepted
# range [0.25 ms, 500 ms]). dm_control's time limit (1000 control steps) is lifted: episodes
# last episode_time seconds of simulated time at every Δt.
# Built by torchrl_tawm.envs.dmc.make_dmc_env(domain, task, seed=...) (a flat float64
# "observation", actions in [-1, 1]), wrapped in VariableDtTransform(sampler,
# max_time=episode_time); the numbers below are torchrl_tawm.envs.dmc.recipe_dts(domain, task,
# action_repeat=action_repeat) and default_episode_time(domain, task) (tests/test_dmc.py checks).
name: dmc-walker-walk
kind: dmc
domain: walker
task: walk
control_timestep: 0.025 # dm_control's control_timestep() for the task, s
action_repeat: 2        # TD-MPC2's on DMC: the baseline decides every 2 control steps
default_dt: 0.05        # control_timestep × action_repeat: the baseline's training Δt, s
dt_min: 0.025           # 0.5 × default_dt: the TAWM training range (docs/dmc.md says why)
dt_max: 0.4             # 8 × default_dt
eval_dts: [0.025, 0.05, 0.1, 0.2, 0.4]  # octaves across the training range
episode_time: 25.0      # dm_control's episode: 1000 control steps of 25 ms (500 decisions at default_dt)
published_steps: 4000000   # the budget a study's note compares its steps with (main_job.py)
published_by: TD-MPC2 on DMC (its results/tdmpc2/*.csv run to 4M steps)
# The practical-equivalence margin δ of the verdict's "not below" (docs/results.md, "How a claim
# is judged"), by the one rule of every task: 2 % of what the fixed-Δt baseline gains over
# random actions at its training Δt on the development set, at the recipe's 8000 steps
# (results/all-tasks/margins: baseline 0.1478 over dev seeds 0-2, random 0.0379, 10 episodes each;
# results/dmc-walker-walk/dev-seeds, whose design stated 0 before it measured this). A study at
# another budget states the margin the rule gives at its budget (env.margin=... in its design).
margin: 0.0022
