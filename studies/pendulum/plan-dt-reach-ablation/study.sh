#!/bin/bash
# Asks: Model steps of at least 0.1 s against 0.05 s in Pendulum's planner, and other step lengths at evaluation.
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh.
# Issue 13's second change on Pendulum: TAWM-Euler's planner takes model steps of at least 0.1 s
# (env/pendulum.yaml's plan_dt, the default now) instead of 0.05 s (the default before, as
# model=tawm-euler-plan-dt0.05 trains it), in training and evaluation; 3 seeds x 10 episodes per
# Δt, 8000 environment steps and updates per model, the same initial states for every model.
# Read by docs/decisions.md, "Pendulum's TAWM plans with model steps of at least 0.1 s". Run from
# the repository root after studies/pendulum/dev-seeds/study.sh (the 0.1-s models and TD-MPC2).
set -euo pipefail
out=results/pendulum/plan-dt-reach-ablation
# 1. trained and evaluated with 0.05-s steps (the 3-seed study of commit 766fb3d: its runs were
#    trained by the code of that commit, whose default this config is)
python examples/main_job.py --config-dir studies/config --variants tawm-euler-plan-dt0.05 --seeds 0 1 2 --episodes 10 \
    --out $out --runs runs/pendulum_seeds --resume
# 2. each trained with one and evaluated with the other, below 0.1 s (where they differ)
for seed in 0 1 2; do
    python examples/evaluate.py runs/pendulum_seeds/tawm-euler-plan-dt0.05-seed$seed \
        --out $out/runs --dts 0.01 0.02 0.05 --episodes 10 --num-envs 10 --threads 1 \
        --plan-dt 0.1 --name trained-0.05-evaluated-0.1-seed$seed
    python examples/evaluate.py runs/pendulum_seeds/tawm-euler-seed$seed \
        --out $out/runs --dts 0.01 0.02 0.05 --episodes 10 --num-envs 10 --threads 1 \
        --plan-dt 0.05 --name trained-0.1-evaluated-0.05-seed$seed
done
# 3. TD-MPC2 planning as far ahead (two 0.05-s model steps per action, 0.3 s), evaluation only:
#    a reference for what the reach alone buys a fixed-rate model
for seed in 0 1 2; do
    python examples/evaluate.py runs/pendulum_seeds/baseline-seed$seed --out $out/runs \
        --dts 0.01 0.02 0.05 --episodes 10 --num-envs 10 --threads 1 \
        --baseline-variants adjusted --baseline-plan-steps 2 --name baseline-plan_steps2-seed$seed
done
python studies/tools/merge_sweeps.py results/pendulum/dev-seeds/sweep.csv $out/runs/*-seed?.csv \
    --out $out --reference tawm-euler \
    --title "Pendulum-v1: TAWM-Euler planning with model steps of at least 0.1 s or 0.05 s (3 seeds)"
# 4. other step lengths, evaluation only, on the 0.05-s model of seed 0 with the main job's 30
#    episodes, beside the main job's models (results/pendulum/main/sweep.csv, the same episodes)
for plan_dt in 0.05 0.07 0.1 0.15 0.2; do
    python examples/evaluate.py runs/pendulum_seeds/tawm-euler-plan-dt0.05-seed0 \
        --out $out/step-lengths/runs --dts 0.01 0.02 0.05 --episodes 30 --num-envs 30 \
        --threads 1 --plan-dt $plan_dt --name plan_dt$plan_dt
done
python examples/evaluate.py runs/pendulum_main/baseline-seed0 --out $out/step-lengths/runs \
    --dts 0.01 0.02 0.05 --episodes 30 --num-envs 30 --threads 1 \
    --baseline-variants adjusted --baseline-plan-steps 2 --name baseline-plan_steps2
python studies/tools/merge_sweeps.py results/pendulum/main/sweep.csv $out/step-lengths/runs/*.csv \
    --out $out/step-lengths --reference tawm-euler-plan-dt0.05 \
    --title "Pendulum-v1, seed 0: TAWM-Euler trained with 0.05-s plan steps, evaluated with others"
