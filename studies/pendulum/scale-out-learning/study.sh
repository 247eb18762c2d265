#!/bin/bash
# Asks: Does training with two collector workers learn as the single collector does?
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh
# (no claim: both models are time-aware, the report gives multi's paired difference from single).
# Issue 16's learning check: TAWM-Euler on Pendulum trained with collector=multi (2 worker
# processes) against the single collector, the same 8000 environment steps (the single collector
# makes 8001 updates, multi's come in batches of 32: 8008; the record keeps no budgets), seed 0,
# both evaluated on the same 30 dev initial states per Δt. Run from the repository root.
# Made at commit e6a4d32, when Pendulum's plan_dt was 0.05 s (env.plan_dt=0.05 below; the env
# config's is 0.1 s since issue 13's second change). The single run was not trained for this study:
# it is seed 0 of the 3-seed study of that commit (git show e6a4d32:results/pendulum_seeds/),
# copied in place of training it again; the same model, retrained bit for bit, is
# tawm-euler-plan-dt0.05 of results/pendulum/plan-dt-reach-ablation, whose step-lengths/ record
# holds the single run's 90 episodes at 0.01-0.05 s row for row. Wall time not recorded.
set -e
python examples/train.py seed=0 env.plan_dt=0.05 run_dir=runs/scale-out/single threads=1
python examples/train.py seed=0 env.plan_dt=0.05 collector=multi collector.workers=2 \
    model.name=tawm-euler-multi2 run_dir=runs/scale-out/multi2 threads=1
python examples/evaluate.py runs/scale-out/single runs/scale-out/multi2 \
    --out results/pendulum/scale-out-learning --episodes 30 --num-envs 30 --threads 1
