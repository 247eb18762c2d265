#!/bin/bash
# Asks: The final test on Meta-World faucet-open: one TAWM-Euler model against TD-MPC2 at every Δt under three budgets, on 10 fresh seeds and states, at 100k steps.
# The design is design.yaml beside this script (arms, seeds, states, budgets, margins, the one
# family of 36 claims), committed before any of its runs; nothing here may change it. A test:
# the final set (studies/test-sets.yaml, metaworld-<task>-final-200-209), spent by this study
# alone. The procedure is studies/pendulum/final/study.sh's on this task's budgets (TD-MPC2's
# 100k steps at 2.5 ms span 2500 s of simulated time):
#   1. equal-steps: TAWM-Euler and TD-MPC2, 100k steps and updates, each seed's two runs side by
#      side (a 100k-step run takes about 76 min on a shared core, results/metaworld-*/sweep; K
#      seeds batched in one process would outlast a session);
#   2. equal-time-equal-updates: TAWM-Euler for the steps its draws need to span 2500 s, with
#      TD-MPC2's 100k updates (--equal-updates);
#   3. equal-time: the same steps with one update per step.
# SEEDS="200 201" runs a part for those seeds alone (a session finishes about two seeds of part
# 1); --resume keeps every seed whose sweep and coverage are on record (runs/ does not outlive a
# session: commit $OUT after each run). Every sweep: the seven evaluation Δt, 10 episodes per
# seed and Δt from the final initial states, each training seed its own (--states per-seed).
# Then the verdict on the merged sweeps, judged by the design's family on success (rate
# interval, success margin) and on return, and the three budgets side by side.
# Run from the repository root in the README's environment with the metaworld extra
# (studies/metaworld-box-close/final/study.sh runs this with TASK=box-close).
set -e
TASK=${TASK:-faucet-open}
OUT=${OUT:-results/metaworld-$TASK/final}
RUNS=${RUNS:-runs/metaworld-${TASK}_final}
DESIGN=studies/metaworld-$TASK/final/design.yaml
python studies/tools/design.py "$DESIGN"
SEEDS=${SEEDS:-$(seq -s ' ' 200 209)}
ENV="env=metaworld env.task=$TASK env.dt_max_schedule=null total_steps=100000"
COMMON="--config-dir studies/config $ENV --seeds $SEEDS --episodes 10 --episode-set final \
--states per-seed --jobs 2 --resume"
part=${1:-all}
start=$(date +%s)
source studies/tools/parts.sh  # run <part> <out folder> <main_job.py options...>
run 1 equal-steps --variants tawm-euler baseline
run 2 equal-time-equal-updates --variants tawm-euler-time-updates \
    --simulated-time 2500 --equal-updates
run 3 equal-time --variants tawm-euler-time-matched --simulated-time 2500
if [ "$part" = all ] || [ "$part" = verdict ]; then
    python studies/tools/merge_sweeps.py "$OUT"/equal-steps/runs/*.csv \
        "$OUT"/equal-time-equal-updates/runs/*.csv "$OUT"/equal-time/runs/*.csv --out "$OUT" \
        --env metaworld --overrides env.task=$TASK env.dt_max_schedule=null --design "$DESIGN" \
        --title "metaworld-$TASK: the final test (10 seeds, final initial states)"
    python studies/tools/budgets_report.py \
        "equal steps=$OUT/sweep.csv:tawm-euler" \
        "equal time, equal updates=$OUT/sweep.csv:tawm-euler-time-updates" \
        "equal time, one update per step=$OUT/sweep.csv:tawm-euler-time-matched" \
        --out "$OUT" --design "$DESIGN"
fi
