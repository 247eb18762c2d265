#!/bin/bash
# Asks: TAWM-RK4 against TD-MPC2 on Burgers, development seeds (before the protocol; judged again).
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh.
# The Burgers study (issue 18), run from the repository root in the environment of the README's
# commands: TAWM-RK4 against TD-MPC2, 8000 steps and updates per model, 4 environments per
# collector batch, 3 seeds, 10 episodes per seed and Δt. Burgers integrates with h = 1e-3 and
# the Courant guard (docs/pde.md, "The integration step").
set -e
python examples/main_job.py --config-dir studies/config env=pde-burgers num_envs=4 --variants tawm-rk4 baseline \
    --seeds 0 1 2 --episodes 10 --out results/pde-burgers/dev-seeds --runs runs/pde-burgers --resume
# the zero-action reference on the same episodes
python studies/tools/reference_sweep.py env=pde-burgers --out results/pde-burgers/dev-seeds/runs --episodes 10
# one report of all three (the reference left out of the verdict)
python studies/tools/merge_sweeps.py results/pde-burgers/dev-seeds/runs/*.csv --env pde-burgers \
    --out results/pde-burgers/dev-seeds --reference zero-action --title "PDE Burgers Δt sweep (3 seeds)"
