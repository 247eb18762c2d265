#!/bin/bash
# The Pendulum study: 3 seeds of TAWM-Euler, TAWM-RK4 and the baseline; the options and the
# 0.1-s oracle at seed 0. Run from the repository root.
set -e
. /work/venv/bin/activate
start=$(date +%s)
python examples/main_job.py --variants tawm-euler tawm-rk4 baseline --seeds 0 1 2 --episodes 10 \
    --out results/pendulum_seeds --runs runs/pendulum_seeds --resume
echo "A done $(( $(date +%s) - start ))s"
python examples/main_job.py --variants tawm-euler-simnorm-state tawm-euler-dt-tau \
    tawm-euler-discount-rate oracle-dt0.1 --seeds 0 --jobs 2 --episodes 10 \
    --out results/pendulum_options --runs runs/pendulum_seeds --resume
echo "B done $(( $(date +%s) - start ))s"
