#!/bin/bash
# Asks: The final test on DMC cartpole-swingup: one TAWM-Euler model against TD-MPC2 at every Δt under three budgets, and against TD-MPC2 trained at each Δt, on 20 fresh seeds and states.
# The design is design.yaml beside this script (arms, seeds, states, budgets, margin, the one
# family of 28 claims), committed before any of its runs; nothing here may change it. A test:
# the final set (studies/test-sets.yaml, dmc-cartpole-swingup-final-200-219), spent by this study
# alone. The procedure is studies/pendulum/final/study.sh's on this task's budgets (TD-MPC2's 8000
# steps at 0.02 s span 160 s of simulated time):
#   1. equal-steps: TAWM-Euler and TD-MPC2, 8000 steps and 8001 updates, each variant's seeds in
#      one process (--batch-seeds), the two processes side by side;
#   2. specialists at 0.01 and 0.04 s, 3. specialists at 0.08 and 0.16 s: 8000 steps, batched,
#      each part in a folder of its own (a part's report is of what it ran);
#   4. equal-time-equal-updates: TAWM-Euler for the steps its draws need to span 160 s, with
#      TD-MPC2's 8001 updates (--equal-updates); each seed its own step count, so solo runs;
#   5. equal-time: the same steps with one update per step.
# A cartpole sweep costs several times its training (10 s episodes of up to 1000 decisions), so a
# part may not fit one session: SEEDS="200 ... 209" runs a part for those seeds alone, and the
# same part for the rest later; --resume keeps every seed whose sweep and coverage are on record
# (runs/ does not outlive a session: commit $OUT after each run). Seeds change no seed's result:
# a batched seed draws what its solo run draws (docs/batched-seeds.md).
# Every sweep: the five evaluation Δt, 10 episodes per seed and Δt from the final initial states,
# each training seed its own (--states per-seed). Then the verdict on the merged sweeps, judged
# by the design's family (merge_sweeps.py --design), and the three budgets side by side.
# Run from the repository root in the README's environment with the dmc extra.
set -e
OUT=${OUT:-results/dmc-cartpole-swingup/final}
RUNS=${RUNS:-runs/dmc-cartpole-swingup_final}
DESIGN=studies/dmc-cartpole-swingup/final/design.yaml
python studies/tools/design.py "$DESIGN"
SEEDS=${SEEDS:-$(seq -s ' ' 200 219)}
COMMON="--config-dir studies/config env=dmc-cartpole-swingup --seeds $SEEDS --episodes 10 \
--episode-set final --states per-seed --jobs 2 --resume"
part=${1:-all}
start=$(date +%s)
source studies/tools/parts.sh  # run <part> <out folder> <main_job.py options...>
run 1 equal-steps --variants tawm-euler baseline --batch-seeds
run 2 specialists-0.01-0.04 --variants specialist-dt0.01 specialist-dt0.04 --batch-seeds
run 3 specialists-0.08-0.16 --variants specialist-dt0.08 specialist-dt0.16 --batch-seeds
run 4 equal-time-equal-updates --variants tawm-euler-time-updates --simulated-time 160 --equal-updates
run 5 equal-time --variants tawm-euler-time-matched --simulated-time 160
if [ "$part" = all ] || [ "$part" = verdict ]; then
    python studies/tools/merge_sweeps.py "$OUT"/equal-steps/runs/*.csv "$OUT"/specialists-*/runs/*.csv \
        "$OUT"/equal-time-equal-updates/runs/*.csv "$OUT"/equal-time/runs/*.csv --out "$OUT" \
        --env dmc-cartpole-swingup --design "$DESIGN" \
        --title "dmc-cartpole-swingup: the final test (20 seeds, final initial states)"
    python studies/tools/budgets_report.py \
        "equal steps=$OUT/sweep.csv:tawm-euler" \
        "equal time, equal updates=$OUT/sweep.csv:tawm-euler-time-updates" \
        "equal time, one update per step=$OUT/sweep.csv:tawm-euler-time-matched" \
        --out "$OUT" --design "$DESIGN"
fi
