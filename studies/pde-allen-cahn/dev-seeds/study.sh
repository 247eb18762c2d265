#!/bin/bash
# Asks: TAWM-RK4 against TD-MPC2 on Allen-Cahn, development seeds (before the protocol; judged again).
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh.
# The Allen-Cahn study (issue 18), run from the repository root in the environment of the
# README's commands: TAWM-RK4 against TD-MPC2, 8000 steps and updates per model, 4 environments
# per collector batch, 3 seeds, 10 episodes per seed and Δt (5622 s on the two shared cores).
set -e
python examples/main_job.py --config-dir studies/config env=pde-allen-cahn num_envs=4 --variants tawm-rk4 baseline \
    --seeds 0 1 2 --episodes 10 --out results/pde-allen-cahn/dev-seeds --runs runs/pde-allen-cahn --resume
# the zero-action reference on the same episodes
python studies/tools/reference_sweep.py env=pde-allen-cahn --out results/pde-allen-cahn/dev-seeds/runs --episodes 10
# one report of all three (the reference left out of the verdict)
python studies/tools/merge_sweeps.py results/pde-allen-cahn/dev-seeds/runs/*.csv --env pde-allen-cahn \
    --out results/pde-allen-cahn/dev-seeds --reference zero-action --title "PDE Allen-Cahn Δt sweep (3 seeds)"
