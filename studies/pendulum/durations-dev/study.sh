#!/bin/bash
# Asks: Which training draw and cost per decision let TAWM's planner choose its own step on Pendulum (development)?
# The design is design.yaml beside this script (arms, seeds, budgets, margin, the one family of 14
# claims and the rule the final design takes from it), committed before any of its runs. On the
# development seeds 0-2 and initial states. One session on the 2-core machine (runs/ does not
# outlive it): training about 25 min (each arm's three seeds in one process), the Δt sweeps
# about 15 min, the durations about 30 min (both TAWM arms side by side, one core each).
# Run from the repository root in the README's environment.
set -euo pipefail
OUT=${OUT:-results/pendulum/durations-dev}
RUNS=${RUNS:-runs/pendulum_durations_dev}
DESIGN=studies/pendulum/durations-dev/design.yaml
python studies/tools/design.py "$DESIGN"
start=$(date +%s)
python examples/main_job.py --config-dir studies/config \
    --variants tawm-euler tawm-euler-loguniform-per-step baseline --batch-seeds --seeds 0 1 2 \
    --episodes 10 --episode-set dev --jobs 2 --resume --out "$OUT/sweep" --runs "$RUNS"
echo "trained and swept $(( $(date +%s) - start ))s"
durations() {  # the arm's three seeds choosing their durations: in [0.01, 0.2] s at five costs,
    # paired with the sweep at 0.05 s, and in [0.1, 0.2] s at cost 0, paired at 0.1 s
    local arm=$1
    python examples/durations_sweep.py "$RUNS/$arm-seed0" "$RUNS/$arm-seed1" "$RUNS/$arm-seed2" \
        --low 0.01 --high 0.2 --costs 0 0.01 0.03 0.1 0.3 --episodes 10 --episode-set dev \
        --sweep "$OUT/sweep/sweep.csv" --out "$OUT/durations/$arm"
    python examples/durations_sweep.py "$RUNS/$arm-seed0" "$RUNS/$arm-seed1" "$RUNS/$arm-seed2" \
        --low 0.1 --high 0.2 --costs 0 --paired-dt 0.1 --episodes 10 --episode-set dev \
        --sweep "$OUT/sweep/sweep.csv" --out "$OUT/budget/$arm"
}
durations tawm-euler > "$OUT/durations-tawm-euler.log" 2>&1 &
first=$!
durations tawm-euler-loguniform-per-step
wait $first
echo "durations $(( $(date +%s) - start ))s"
python studies/tools/merge_sweeps.py "$OUT/sweep/sweep.csv" "$OUT"/durations/*/durations.csv \
    "$OUT"/budget/*/durations.csv --out "$OUT" --design "$DESIGN" \
    --title "Pendulum-v1: the planner choosing its step (development, 3 seeds)"
