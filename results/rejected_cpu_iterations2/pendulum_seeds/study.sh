#!/bin/bash
# The Pendulum study at the current defaults (SimNorm on the state, `cpu` preset with 2 MPPI
# iterations): 3 seeds of TAWM-Euler, TAWM-RK4 and TD-MPC2, then 3 seeds of TAWM-Euler with
# SimNorm on the increment (the published code's), merged against the default. Run from the
# repository root in the environment of the README's commands. Seed 0 of tawm-euler and
# baseline are the main job's runs (copied from runs/pendulum_main; --resume keeps finished runs).
set -e
start=$(date +%s)
mkdir -p runs/pendulum_seeds
cp -rn runs/pendulum_main/. runs/pendulum_seeds/ 2>/dev/null || true
python examples/main_job.py --variants tawm-euler tawm-rk4 baseline --seeds 0 1 2 --episodes 10 \
    --out results/pendulum_seeds --runs runs/pendulum_seeds --resume
echo "seeds done $(( $(date +%s) - start ))s"
python examples/main_job.py --variants tawm-euler-simnorm-increment --seeds 0 1 2 --episodes 10 \
    --out results/pendulum_options --runs runs/pendulum_seeds --resume
echo "options done $(( $(date +%s) - start ))s"
python examples/merge_sweeps.py results/pendulum_seeds/runs/tawm-euler-seed*.csv \
    results/pendulum_options/runs/tawm-euler-simnorm-increment-seed*.csv \
    --out results/pendulum_options/three_seeds
echo "all done $(( $(date +%s) - start ))s"
