#!/bin/bash
# Asks: Does shaping the training Δt to the range (balanced episodes, per-decision redraws, segments) help at its top?
# Development by the ledger (studies/test-sets.yaml): it reuses the test set dmc-cartpole-swingup-100-104,
# which dmc-cartpole-swingup/test spent first; it is no test (labelled so after it ran, issue 43).
# Issue 26 on DMC cartpole-swingup: does shaping the Δt of the training data to the range help
# at its top? Three arms against the paper's per-episode log-uniform draw in [0.01, 0.16] s,
# each 8000 environment steps and updates, preset cpu (0.20 % of TD-MPC2's 4M on DMC):
#   tawm-euler-loguniform-balanced  one Δt per episode, episodes weighted by their decisions
#   tawm-euler-loguniform-per-step  Δt redrawn at every decision
#   tawm-euler-loguniform-segments  Δt redrawn every 1 s of simulated time, balanced
#
# Development (seeds 0 1, dev initial states, 10 episodes per seed and Δt). The rule, stated
# before any arm ran: an arm's score is its time-averaged reward averaged over the five eval Δt
# and the seeds 0 and 1; the per-episode draw's score comes from results/dmc-cartpole-swingup/dev-seeds
# (the same seeds, dev initial states, 8000 steps). The arm with the highest score is chosen,
# and the per-episode draw is kept unless an arm beats it by more than the env's margin 0.0074.
# Test (only for a chosen arm): training seeds 100-104 on the test initial states, against the
# TD-MPC2 runs of results/dmc-cartpole-swingup/test (same seeds, steps and episodes).
# Two runs at a time; each finished pair's sweeps and coverage land under $OUT before the next
# starts, and a rerun skips what is there. Run from the repository root in the README's
# environment.
set -e
OUT=${OUT:-results/dmc-cartpole-swingup/coverage}
RUNS=${RUNS:-runs/dmc-cartpole-coverage}
ARMS="tawm-euler-loguniform-balanced tawm-euler-loguniform-per-step tawm-euler-loguniform-segments"
start=$(date +%s)

pair() {  # pair SET OUTDIR VARIANT SEED...
    local set=$1 out=$2 variant=$3; shift 3
    local missing=0
    for s in "$@"; do
        [ -f "$out/runs/$variant-seed$s.csv" ] && [ -f "$out/coverage/$variant-seed$s.csv" ] || missing=1
    done
    if [ $missing -eq 0 ]; then echo "$variant seeds $*: committed, skipped"; return; fi
    python examples/main_job.py --config-dir studies/config env=dmc-cartpole-swingup --variants "$variant" --seeds "$@" \
        --episodes 10 --episode-set "$set" --out "$out" --runs "$RUNS/$set" --resume --jobs 2
    for s in "$@"; do
        python studies/tools/coverage.py "$RUNS/$set/$variant-seed$s" --out "$out/coverage"
    done
    echo "$variant seeds $* ($set) done $(( $(date +%s) - start ))s"
}

for arm in $ARMS; do pair dev "$OUT/dev" "$arm" 0 1; done
python studies/tools/merge_sweeps.py "$OUT"/dev/runs/*.csv results/dmc-cartpole-swingup/dev-seeds/sweep.csv \
    --env dmc-cartpole-swingup --out "$OUT/dev" --budgets "$OUT/dev/coverage/budgets.csv" \
    --title "dmc-cartpole-swingup coverage arms (development: seeds 0-1, dev initial states)"
chosen=$(python studies/tools/choose_arm.py "$OUT"/dev/runs/*.csv results/dmc-cartpole-swingup/dev-seeds/sweep.csv \
    --seeds 0 1 --default tawm-euler --margin 0.0074 --out "$OUT/dev/choice.md")
echo "chosen: $chosen"
if [ "$chosen" != tawm-euler ]; then
    for seeds in "100 101" "102 103" "104"; do pair test "$OUT/test" "$chosen" $seeds; done
    python studies/tools/merge_sweeps.py "$OUT"/test/runs/*.csv \
        results/dmc-cartpole-swingup/test/runs/*.csv --env dmc-cartpole-swingup --out "$OUT/test" \
        --budgets "$OUT/test/coverage/budgets.csv" --reference tawm-euler \
        --title "dmc-cartpole-swingup coverage: $chosen against the per-episode draw and TD-MPC2 (5 test seeds, test initial states)"
fi
# The check (added once the development scores were in; run after the test phase): the
# per-episode arm's development records come from an earlier commit (5bf53b0). The same two
# runs trained and swept again at this study's code must give the same records if nothing that
# trains changed since. As run, none of the 100 episodes matched (49 commits came between,
# the collector rework ede8301 among them): dev-check/choice.md applies the rule with these instead:
#     python studies/tools/choose_arm.py "$OUT"/dev/runs/*.csv "$OUT"/dev-check/runs/*.csv --seeds 0 1 \
#         --default tawm-euler --margin 0.0074 --out "$OUT/dev-check/choice.md"
python examples/main_job.py --config-dir studies/config env=dmc-cartpole-swingup dt=loguniform --variants tawm-euler --seeds 0 1 \
    --episodes 10 --episode-set dev --out "$OUT/dev-check" --runs "$RUNS/dev-check" --resume
echo "done $(( $(date +%s) - start ))s"
