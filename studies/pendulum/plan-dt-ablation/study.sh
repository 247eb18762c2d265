#!/bin/bash
# Asks: plan_dt on Pendulum: trained and evaluated with or without it.
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh.
# Issue 13's ablation of plan_dt on Pendulum: TAWM-Euler trained with plan_dt = 0.05 s (the
# default between issue 13's two changes) or without it, and evaluated with or without it; 3 seeds x 10 episodes
# per Δt, 8000 environment steps and updates per model, the same initial states for every model.
# Run from the repository root.
# Made with the defaults of commit 766fb3d, when Pendulum's plan_dt was 0.05 s (since then it is
# 0.1 s: results/pendulum/plan-dt-reach-ablation/); run it again at that commit
# (git checkout 766fb3d), where results/pendulum/dev-seeds/ is the 3-seed study it compares with.
set -euo pipefail
out=results/pendulum/plan-dt-ablation
# 1. trained and evaluated with plan_dt, and the baseline: the 3-seed study
python examples/main_job.py --config-dir studies/config --variants tawm-euler baseline --seeds 0 1 2 --episodes 10 \
    --out results/pendulum/dev-seeds --runs runs/pendulum_seeds --resume
# 2. trained with plan_dt, evaluated without it, at the Δt where it acts (below 0.05 s)
for seed in 0 1 2; do
    python examples/evaluate.py runs/pendulum_seeds/tawm-euler-seed$seed --out $out/runs \
        --dts 0.01 0.02 --episodes 10 --num-envs 10 --threads 1 --plan-dt off \
        --name tawm-euler-seed$seed-plan_dt-off
done
# 3. trained without plan_dt: the 3-seed study of commit 5bcdfad, made before plan_dt was a
#    default (its TAWM is what model=tawm-euler-no-plan-dt trains: the same code path, and its
#    baseline rows equal today's study's row for row), with its evaluation-only plan_dt runs
#    (results/pendulum_plan_dt of that commit); its baseline rows are left out (step 1 has them)
#    and its TAWM models renamed after the config that trains them
git show 5bcdfad:results/pendulum_plan_dt/sweep.csv | python -c '
import csv, sys
rows = csv.DictReader(sys.stdin)
out = csv.DictWriter(sys.stdout, rows.fieldnames, lineterminator="\n")
out.writeheader()
for row in rows:
    if row["integrator"] != "none":
        row["model"] = row["model"].replace("tawm-euler", "tawm-euler-no-plan-dt", 1)
        out.writerow(row)
' > $out/runs/trained-without.csv
#    and the same weights (the study of commit 5bcdfad run again there, bit for bit) evaluated
#    with plan_dt = 0.02 s at 0.01 and 0.02 s: at commit 5bcdfad, for seed in 0 1 2,
#      python examples/evaluate.py runs/pendulum_seeds/tawm-euler-seed$seed --out out \
#          --dts 0.01 0.02 --episodes 10 --num-envs 10 --threads 1 --plan-dt 0.02 \
#          --name tawm-euler-seed$seed-plan0.02
#    the three CSVs joined, their model renamed tawm-euler-no-plan-dt-plan_dt0.02, are
#    $out/runs/trained-without-plan_dt0.02.csv
python studies/tools/merge_sweeps.py results/pendulum/dev-seeds/sweep.csv $out/runs/*.csv --out $out \
    --title "Pendulum-v1: TAWM-Euler trained and evaluated with or without plan_dt (3 seeds)" \
    --reference tawm-euler
