#!/bin/bash
# The Pendulum study at the current defaults (since issue 13 TAWM plans with model steps of at
# least 0.05 s, env/pendulum.yaml's plan_dt): 3 seeds of TAWM-Euler and TD-MPC2, 8000 steps and
# updates per model, 10 episodes per seed and Δt. Run from the repository root in the
# environment of the README's commands. The main job (results/pendulum_main) evaluates this
# study's seed-0 runs: the same configuration and seed, so the same weights.
set -e
start=$(date +%s)
python examples/main_job.py --variants tawm-euler baseline --seeds 0 1 2 --episodes 10 \
    --out results/pendulum_seeds --runs runs/pendulum_seeds --resume
# The report again with the verdict of commit f1b9c67 (claims at every Δt), from the same rows
# (the study ran at commit d4d6dc9, whose verdict reported the Δt below 0.05 s as no claims):
python examples/merge_sweeps.py results/pendulum_seeds/sweep.csv --out results/pendulum_seeds \
    --title "Pendulum-v1 Δt sweep (3 seeds)"
# The main job on seed 0 (30 episodes per Δt)
mkdir -p runs/pendulum_main
cp -r runs/pendulum_seeds/tawm-euler-seed0 runs/pendulum_seeds/baseline-seed0 runs/pendulum_main/
python examples/main_job.py --skip-training
echo "done $(( $(date +%s) - start ))s"
