#!/bin/bash
# The main job's report (README, "The main job"): TAWM-Euler and TD-MPC2 of seed 0, 30 episodes
# per Δt from the dev initial states. Its runs are the seed-0 runs of results/pendulum/dev-seeds
# (the same configuration and seed, so the same weights); that folder's study.sh trains them and
# runs this folder's sweep as its last step (main_job.py --skip-training --resume). The report
# was then written by merge_sweeps, whose notes say how the sweep ran (at commit cc7f087, 132 s
# for the sweep alone). Run from the repository root in the README's environment.
set -e
bash studies/pendulum/dev-seeds/study.sh
python studies/tools/merge_sweeps.py results/pendulum/main/sweep.csv --out results/pendulum/main --commit cc7f087 --wall-time 132 --title 'Pendulum-v1 Δt sweep' --notes 'The main job (python examples/main_job.py --config-dir studies/config --skip-training --resume on the runs of seed 0 of results/pendulum/dev-seeds): 8000 environment steps and updates per model, preset cpu, seed 0, 30 episodes per Δt from the dev initial states; tawm-euler trained with Δt ~ uniform per episode in [0.01, 0.2] s, planning with model steps of at least 0.1 s (plan_dt); baseline at 0.05 s. Wall time of the sweep alone.'
