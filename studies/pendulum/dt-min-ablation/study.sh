#!/bin/bash
# Asks: Does training only on Δt ≥ plan_dt change Pendulum's sweep?
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh.
# Issue 13's probe of the training range: TAWM-Euler trained with Δt uniform per episode in
# [0.05, 0.2] s (env.dt_min = plan_dt: with plan_dt = 0.05 the planner never queries the model
# below 0.05 s, and the default range puts 40 % of the transitions there), 3 seeds, 8000 steps
# and updates, 10 episodes per seed and Δt; compared with results/pendulum/dev-seeds/ (the default
# range [0.01, 0.2] s and TD-MPC2, the same seeds and episodes). Rejected: docs/decisions.md,
# "Pendulum's TAWM plans with model steps of at least 0.1 s", its first change. Run from the repository root.
# Made with the defaults of commit 766fb3d, when Pendulum's plan_dt was 0.05 s (since then it is
# 0.1 s: results/pendulum/plan-dt-reach-ablation/); run it again at that commit
# (git checkout 766fb3d), where results/pendulum/dev-seeds/ is the 3-seed study it compares with.
set -e
python examples/main_job.py --config-dir studies/config env.dt_min=0.05 --variants tawm-euler --seeds 0 1 2 --episodes 10 \
    --out results/pendulum_dt_from_plan --runs runs/pendulum_dt_from_plan --resume
out=results/pendulum/dt-min-ablation
mkdir -p $out/runs
for seed in 0 1 2; do
    sed 's/^tawm-euler,/tawm-euler-dt0.05-0.2,/' results/pendulum_dt_from_plan/runs/tawm-euler-seed$seed.csv \
        > $out/runs/tawm-euler-dt0.05-0.2-seed$seed.csv
done
python studies/tools/merge_sweeps.py results/pendulum/dev-seeds/sweep.csv $out/runs/*.csv --out $out \
    --reference tawm-euler --title "Pendulum-v1: TAWM trained on Δt in [0.05, 0.2] s (3 seeds)"
