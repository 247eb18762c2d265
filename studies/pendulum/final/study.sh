#!/bin/bash
# Asks: The final test on Pendulum: one TAWM-Euler model against TD-MPC2 at every Δt under three budgets, and against TD-MPC2 trained at each Δt, on 20 fresh seeds and states.
# The design is design.yaml beside this script (arms, seeds, states, budgets, margin, the one
# family of 25 claims), committed before any of its runs; nothing here may change it. A test:
# the final set (studies/test-sets.yaml), spent by this study alone.
# Parts, each a whole run of the main job that a session finishes and commits under $OUT before
# the next starts (runs/ does not outlive a session; --resume skips what is on record):
#   1. equal-steps: TAWM-Euler and TD-MPC2, 8000 steps and 8001 updates, each variant's 20 seeds
#      in one process (--batch-seeds), the two processes side by side;
#   2. specialists: TD-MPC2 at 0.01, 0.02, 0.1 and 0.2 s, 8000 steps each, batched the same way;
#   3. equal-time-equal-updates: TAWM-Euler for the steps its draws need to span TD-MPC2's 400 s,
#      with TD-MPC2's 8001 updates (--equal-updates); each seed its own step count, so solo runs;
#   4. equal-time: the same steps with one update per step.
# Every sweep: the five evaluation Δt, 10 episodes per seed and Δt from the final initial states,
# each training seed its own (--states per-seed). Then the verdict on the merged sweeps, judged
# by the design's family (merge_sweeps.py --design), and the three budgets side by side.
# Cost, from the rates measured on the 2-core machine (benchmarks/bench_seeds.txt: about 80
# seed-steps/s a core at 20 seeds; 55 solo; a sweep about 50 s a model): part 1 about 35 min,
# part 2 about 70 min, parts 3-4 about 75 min, the sweeps about 70 min: three to four sessions.
# Run from the repository root in the README's environment.
set -e
OUT=${OUT:-results/pendulum/final}
RUNS=${RUNS:-runs/pendulum_final}
DESIGN=studies/pendulum/final/design.yaml
python studies/tools/design.py "$DESIGN"
SEEDS=$(seq -s ' ' 200 219)
COMMON="--config-dir studies/config --seeds $SEEDS --episodes 10 --episode-set final --states per-seed --jobs 2 --resume"
part=${1:-all}
start=$(date +%s)
if [ "$part" = all ] || [ "$part" = 1 ]; then
    python examples/main_job.py --variants tawm-euler baseline --batch-seeds $COMMON \
        --out "$OUT/equal-steps" --runs "$RUNS/equal-steps"
    echo "part 1 done $(( $(date +%s) - start ))s"
fi
if [ "$part" = all ] || [ "$part" = 2 ]; then
    python examples/main_job.py --variants specialist-dt0.01 specialist-dt0.02 specialist-dt0.1 \
        specialist-dt0.2 --batch-seeds $COMMON --out "$OUT/specialists" --runs "$RUNS/specialists"
    echo "part 2 done $(( $(date +%s) - start ))s"
fi
if [ "$part" = all ] || [ "$part" = 3 ]; then
    python examples/main_job.py --variants tawm-euler-time-updates --simulated-time 400 \
        --equal-updates $COMMON --out "$OUT/equal-time-equal-updates" --runs "$RUNS/equal-time-equal-updates"
    echo "part 3 done $(( $(date +%s) - start ))s"
fi
if [ "$part" = all ] || [ "$part" = 4 ]; then
    python examples/main_job.py --variants tawm-euler-time-matched --simulated-time 400 $COMMON \
        --out "$OUT/equal-time" --runs "$RUNS/equal-time"
    echo "part 4 done $(( $(date +%s) - start ))s"
fi
if [ "$part" = all ] || [ "$part" = verdict ]; then
    python studies/tools/merge_sweeps.py "$OUT"/equal-steps/sweep.csv "$OUT"/specialists/sweep.csv \
        "$OUT"/equal-time-equal-updates/sweep.csv "$OUT"/equal-time/sweep.csv --out "$OUT" \
        --design "$DESIGN" --title "Pendulum-v1: the final test (20 seeds, final initial states)"
    python studies/tools/budgets_report.py \
        "equal steps=$OUT/sweep.csv:tawm-euler" \
        "equal time, equal updates=$OUT/sweep.csv:tawm-euler-time-updates" \
        "equal time, one update per step=$OUT/sweep.csv:tawm-euler-time-matched" \
        --out "$OUT" --design "$DESIGN"
fi
