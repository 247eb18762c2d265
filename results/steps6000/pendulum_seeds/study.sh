#!/bin/bash
# The Pendulum study at the current defaults (SimNorm on the state, `cpu` preset): 3 seeds of
# TAWM-Euler, TAWM-RK4 and TD-MPC2, 10 episodes per seed and Δt. Run from the repository root
# in the environment of the README's commands. Seed 0 of tawm-euler and baseline are the main
# job's runs (copied from runs/pendulum_main; --resume keeps finished runs).
set -e
start=$(date +%s)
if [ -e runs/pendulum_seeds ]; then
    echo "runs/pendulum_seeds exists: its finished runs would be kept; move it away first" >&2
    exit 1
fi
mkdir -p runs/pendulum_seeds
cp -r runs/pendulum_main/. runs/pendulum_seeds/
python examples/main_job.py --variants tawm-euler tawm-rk4 baseline --seeds 0 1 2 --episodes 10 \
    --out results/pendulum_seeds --runs runs/pendulum_seeds --resume
echo "done $(( $(date +%s) - start ))s"
