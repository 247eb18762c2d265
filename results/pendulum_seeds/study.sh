#!/bin/bash
# The Pendulum study at the current defaults (SimNorm on the state, `cpu` preset, the main job's
# 8000 steps and updates per model): 3 seeds of TAWM-Euler and TD-MPC2, 10 episodes per seed
# and Δt (TAWM-RK4 at these settings was started and stopped for time; add tawm-rk4 to
# --variants to run it; docs/decisions.md has it at 6000 steps, from
# results/steps6000/pendulum_seeds at commit 4c3decf). Run from the repository root in the
# environment of the README's commands. Seed 0 of tawm-euler and baseline are the main job's
# runs (copied from runs/pendulum_main; --resume keeps finished runs).
set -e
start=$(date +%s)
if [ -e runs/pendulum_seeds ]; then
    echo "runs/pendulum_seeds exists: its finished runs would be kept; move it away first" >&2
    exit 1
fi
mkdir -p runs/pendulum_seeds
cp -r runs/pendulum_main/. runs/pendulum_seeds/
python examples/main_job.py --variants tawm-euler baseline --seeds 0 1 2 --episodes 10 \
    --out results/pendulum_seeds --runs runs/pendulum_seeds --resume
echo "done $(( $(date +%s) - start ))s"
