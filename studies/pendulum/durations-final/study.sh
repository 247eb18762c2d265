#!/bin/bash
# Asks: The planner choosing its own step on Pendulum (issue 44's test): at TD-MPC2's return with fewer decisions, and above TD-MPC2 under a budget of 10 decisions per second, on 20 fresh seeds and states.
# The design is design.yaml beside this script (arms, seeds, states, budgets, margin, the one
# family of 4 claims), committed before any of its runs; nothing here may change it. A test: the
# durations set (studies/test-sets.yaml, pendulum-durations-300-319), spent by this study alone.
# Its settings come from the development studies (studies/pendulum/durations-dev, dt-max-dev),
# by the rules their designs stated. Two parts, both in one session (the durations need the
# trained runs, and runs/ does not outlive a session; --resume keeps whatever is on record):
#   1. the two arms, 8000 steps and 8001 updates, each arm's 20 seeds in one process
#      (--batch-seeds), the two processes side by side, then their Δt sweeps: the five
#      evaluation Δt, 10 episodes per seed and Δt, each training seed its own initial states;
#   2. each TAWM seed's planner choosing its durations on the same seeds' initial states: in
#      [0.01, 0.2] s at cost 0, paired with the sweep at 0.05 s, and in [0.1, 0.2] s at
#      cost 0, paired at 0.1 s (examples/durations_sweep.py);
#   verdict: the design's family on the merged records.
# Cost, from the Pendulum final test's part 1 (5895 s for two arms' 20 seeds, on cores shared
# with other work) and the development durations (about 10 s a seed and setting): about 100 min.
# Run from the repository root in the README's environment.
set -euo pipefail
OUT=${OUT:-results/pendulum/durations-final}
RUNS=${RUNS:-runs/pendulum_durations_final}
DESIGN=studies/pendulum/durations-final/design.yaml
python studies/tools/design.py "$DESIGN"
ARM=tawm-euler-loguniform-per-step
SEEDS=$(seq -s ' ' 300 319)
part=${1:-all}
start=$(date +%s)
if [ "$part" = all ] || [ "$part" = 1 ]; then
    python examples/main_job.py --config-dir studies/config --variants "$ARM" baseline \
        --batch-seeds --seeds $SEEDS --episodes 10 --episode-set durations --states per-seed \
        --jobs 2 --resume --out "$OUT/sweep" --runs "$RUNS"
    echo "part 1 done $(( $(date +%s) - start ))s"
fi
durations() {  # <out folder> <durations_sweep.py options...>: every seed's run
    local folder=$1
    shift
    python examples/durations_sweep.py $(for s in $SEEDS; do echo "$RUNS/$ARM-seed$s"; done) \
        "$@" --episodes 10 --episode-set durations --states per-seed \
        --sweep "$OUT/sweep/sweep.csv" --out "$OUT/$folder"
}
if [ "$part" = all ] || [ "$part" = 2 ]; then
    durations chosen --low 0.01 --high 0.2 --costs 0 > "$OUT/durations-chosen.log" 2>&1 &
    first=$!
    durations budget --low 0.1 --high 0.2 --costs 0 --paired-dt 0.1
    wait $first
    echo "part 2 done $(( $(date +%s) - start ))s"
fi
if [ "$part" = all ] || [ "$part" = verdict ]; then
    python studies/tools/merge_sweeps.py "$OUT/sweep/sweep.csv" "$OUT"/chosen/durations.csv \
        "$OUT"/budget/durations.csv --out "$OUT" --design "$DESIGN" \
        --title "Pendulum-v1: the planner choosing its step (20 seeds, fresh initial states)"
fi
