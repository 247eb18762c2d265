#!/bin/bash
# Asks: Which training draw and cost per decision let TAWM's planner choose its own step on DMC cartpole-swingup (development)?
# The design is design.yaml beside this script (arms, seeds, budgets, margin, the one family of 14
# claims and the rule the cartpole test takes from it), committed before any of its runs. On the
# development seeds 0-2 and initial states; studies/pendulum/durations-dev's procedure on this
# task's Δt. One session on the 2-core machine (runs/ does not outlive it): training and sweeps
# about 45 min (the 2-arm cartpole development sweep took 1800 s before seeds were batched, and a
# third arm adds half), the durations an estimated 30 min (both TAWM arms side by side).
# Run from the repository root in the README's environment with the dmc extra.
set -euo pipefail
OUT=${OUT:-results/dmc-cartpole-swingup/durations-dev}
RUNS=${RUNS:-runs/dmc-cartpole-swingup_durations_dev}
DESIGN=studies/dmc-cartpole-swingup/durations-dev/design.yaml
python studies/tools/design.py "$DESIGN"
start=$(date +%s)
python examples/main_job.py --config-dir studies/config env=dmc-cartpole-swingup \
    --variants tawm-euler tawm-euler-loguniform-per-step baseline --batch-seeds --seeds 0 1 2 \
    --episodes 10 --episode-set dev --jobs 2 --resume --out "$OUT/sweep" --runs "$RUNS"
echo "trained and swept $(( $(date +%s) - start ))s"
durations() {  # the arm's three seeds choosing their durations: in [0.01, 0.16] s at five costs,
    # paired with the sweep at 0.02 s, and in [0.04, 0.16] s at cost 0, paired at 0.04 s
    local arm=$1
    python examples/durations_sweep.py "$RUNS/$arm-seed0" "$RUNS/$arm-seed1" "$RUNS/$arm-seed2" \
        --low 0.01 --high 0.16 --costs 0 0.0006 0.002 0.006 0.02 --episodes 10 --episode-set dev \
        --sweep "$OUT/sweep/sweep.csv" --out "$OUT/durations/$arm"
    python examples/durations_sweep.py "$RUNS/$arm-seed0" "$RUNS/$arm-seed1" "$RUNS/$arm-seed2" \
        --low 0.04 --high 0.16 --costs 0 --paired-dt 0.04 --episodes 10 --episode-set dev \
        --sweep "$OUT/sweep/sweep.csv" --out "$OUT/budget/$arm"
}
durations tawm-euler > "$OUT/durations-tawm-euler.log" 2>&1 &
first=$!
durations tawm-euler-loguniform-per-step
wait $first
echo "durations $(( $(date +%s) - start ))s"
python studies/tools/merge_sweeps.py "$OUT/sweep/sweep.csv" "$OUT"/durations/*/durations.csv \
    "$OUT"/budget/*/durations.csv --out "$OUT" --wall-time $(( $(date +%s) - start )) --env dmc-cartpole-swingup --design "$DESIGN" \
    --title "dmc-cartpole-swingup: the planner choosing its step (development, 3 seeds)"
