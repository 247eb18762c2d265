#!/bin/bash
# Asks: Pendulum's per-episode Δt draw against a redraw at every decision.
# Issue 26 on Pendulum: its uniform per-episode draw in [0.01, 0.2] s (the env config's, chosen
# by the sampler study of commit 478aad9: docs/decisions.md, "TAWM on Pendulum draws the time step
# uniformly per episode") against the within-episode redraw, uniform at
# every decision (tawm-euler-uniform-per-step), 8000 environment steps and updates each.
#
# Development (seeds 0 1, dev initial states, 10 episodes per seed and Δt). The rule, stated
# before any arm ran: the arm's score is its time-averaged reward averaged over the five eval Δt
# and the seeds 0 and 1 (studies/tools/choose_arm.py); the per-episode draw's comes from
# results/pendulum/dev-seeds (the same seeds, dev initial states, 8000 steps), checked against a run
# of the per-episode arm at this study's code (dev-check). The per-step arm is chosen if it
# beats the per-episode draw by more than the env's margin 0.118.
# Test (only if it is chosen): training seeds 100-104 on the test initial states, against the
# TAWM-Euler and TD-MPC2 runs of results/pendulum/test (the same seeds, steps and episodes).
# Two runs at a time; each finished pair's sweeps and coverage land under $OUT before the next
# starts, and a rerun skips what is there. Run from the repository root in the README's
# environment.
set -e
OUT=${OUT:-results/pendulum/coverage}
RUNS=${RUNS:-runs/pendulum-coverage}
ARM=tawm-euler-uniform-per-step
start=$(date +%s)

pair() {  # pair SET OUTDIR VARIANT SEED...
    local set=$1 out=$2 variant=$3; shift 3
    local missing=0
    for s in "$@"; do
        [ -f "$out/runs/$variant-seed$s.csv" ] && [ -f "$out/coverage/$variant-seed$s.csv" ] || missing=1
    done
    if [ $missing -eq 0 ]; then echo "$variant seeds $* ($set): committed, skipped"; return; fi
    python examples/main_job.py --config-dir studies/config --variants "$variant" --seeds "$@" --episodes 10 \
        --episode-set "$set" --out "$out" --runs "$RUNS/$set" --resume --jobs 2
    echo "$variant seeds $* ($set) done $(( $(date +%s) - start ))s"
}

pair dev "$OUT/dev" "$ARM" 0 1
pair dev "$OUT/dev-check" tawm-euler 0 1
python studies/tools/merge_sweeps.py "$OUT"/dev/runs/*.csv results/pendulum/dev-seeds/sweep.csv \
    --env pendulum --out "$OUT/dev" --budgets "$OUT/dev/coverage/budgets.csv" \
    --title "Pendulum-v1 coverage arm (development: seeds 0-1, dev initial states)"
chosen=$(python studies/tools/choose_arm.py "$OUT"/dev/runs/*.csv results/pendulum/dev-seeds/sweep.csv \
    --seeds 0 1 --default tawm-euler --margin 0.118 --out "$OUT/dev/choice.md")
echo "chosen: $chosen"
if [ "$chosen" != tawm-euler ]; then
    for seeds in "100 101" "102 103" "104"; do pair test "$OUT/test" "$chosen" $seeds; done
    python studies/tools/merge_sweeps.py "$OUT"/test/runs/*.csv \
        results/pendulum/test/runs/{tawm-euler,baseline}-seed10[0-4].csv --env pendulum \
        --out "$OUT/test" --budgets "$OUT/test/coverage/budgets.csv" --reference tawm-euler \
        --title "Pendulum-v1 coverage: $chosen against the per-episode draw and TD-MPC2 (5 test seeds, test initial states)"
fi
echo "done $(( $(date +%s) - start ))s"
