#!/bin/bash
# Asks: Does shaping the training Δt (balanced, per decision, segments) help on Wave?
# Issue 26 on PDE Wave: does shaping the Δt of the training data help? The paper's per-episode
# log-uniform draw in [0.01, 1] s (episodes of clip(ceil(10 / Δt), 100, 500) decisions, so
# 50-62 % of the transitions lie below 0.03 s) against the three arms of the cartpole study:
#   tawm-euler-loguniform-balanced  one Δt per episode, episodes weighted by their decisions
#   tawm-euler-loguniform-per-step  Δt redrawn at every decision
#   tawm-euler-loguniform-segments  Δt redrawn every 1 s of simulated time, balanced
# each 8000 environment steps and updates, preset cpu (0.8 % of the paper's 1M on Wave), the
# default critic support.
# The seed phase: as results/pde-wave/seed-actions/choice.md leaves it (that study ran first):
# if it chose tawm-euler@scaled, every run here takes seed_action_scale=uniform and the
# per-episode arm's development records are that study's TAWM-Euler runs; otherwise TD-MPC2's
# seed phase and results/pde-wave/value-range/default's runs (both: seeds 0 and 1, dev initial
# states, 8000 steps, 10 episodes per Δt).
# Development (seeds 0 1, dev initial states, 10 episodes per seed and Δt). The rule, stated
# before any arm ran: an arm's score is its time-averaged reward averaged over the eight eval Δt
# and the seeds 0 and 1 (studies/tools/choose_arm.py); the arm with the highest score is chosen, and
# the per-episode draw is kept unless an arm beats it by more than the env's margin 18.9417.
# Test (only for a chosen arm): training seeds 100-104 on the test initial states, the chosen
# arm against the per-episode draw and TD-MPC2 trained there too (below).
# Two runs at a time; each finished pair's sweeps and coverage land under $OUT before the next
# starts, and a rerun skips what is there. Run from the repository root in the README's
# environment.
set -e
OUT=${OUT:-results/pde-wave/coverage}
RUNS=${RUNS:-runs/pde-wave-coverage}
ARMS="tawm-euler-loguniform-balanced tawm-euler-loguniform-per-step tawm-euler-loguniform-segments"
start=$(date +%s)
if head -1 results/pde-wave/seed-actions/choice.md | grep -q 'tawm-euler@scaled'; then
    seed_phase="seed_action_scale=uniform"; per_episode=results/pde-wave/seed-actions/runs
else
    seed_phase="seed_action_scale=null"; per_episode=results/pde-wave/value-range/default/runs
fi
echo "seed phase: $seed_phase; the per-episode draw's records: $per_episode"

pair() {  # pair SET OUTDIR VARIANT SEED...
    local set=$1 out=$2 variant=$3; shift 3
    local missing=0
    for s in "$@"; do
        [ -f "$out/runs/$variant-seed$s.csv" ] && [ -f "$out/coverage/$variant-seed$s.csv" ] || missing=1
    done
    if [ $missing -eq 0 ]; then echo "$variant seeds $*: committed, skipped"; return; fi
    # tawm-euler is the paper's per-episode draw, Wave's default when this ran (the default is
    # now the 1-s segments this study chose); a model config's own draw is kept otherwise
    local draw=(); [ "$variant" = tawm-euler ] && draw=(dt=loguniform)
    python examples/main_job.py --config-dir studies/config env=pde-wave "${draw[@]}" "$seed_phase" --variants "$variant" --seeds "$@" \
        --episodes 10 --episode-set "$set" --out "$out" --runs "$RUNS/$set" --resume --jobs 2
    ran=1
    echo "$variant seeds $* ($set) done $(( $(date +%s) - start ))s"
}
ran=0  # a rerun that trains nothing keeps the reports as they were made

for arm in $ARMS; do pair dev "$OUT/dev" "$arm" 0 1; done
if [ ! -f "$OUT/dev/choice.md" ]; then  # a rerun keeps the development report as it was made
    python studies/tools/merge_sweeps.py "$OUT"/dev/runs/*.csv "$per_episode"/tawm-euler-seed{0,1}.csv \
        "$per_episode"/baseline-seed{0,1}.csv results/pde-wave/dev-seeds/runs/zero-action.csv \
        --env pde-wave --out "$OUT/dev" --reference zero-action --budgets "$OUT/dev/coverage/budgets.csv" \
        --wall-time $(( $(date +%s) - start )) \
        --title "PDE Wave coverage arms (development: seeds 0-1, dev initial states; $seed_phase)"
    python studies/tools/choose_arm.py "$OUT"/dev/runs/*.csv "$per_episode"/tawm-euler-seed{0,1}.csv \
        --seeds 0 1 --default tawm-euler --margin 18.9417 --out "$OUT/dev/choice.md"
fi
chosen=$(head -1 "$OUT/dev/choice.md" | sed 's/.*`\(.*\)`.*/\1/')
echo "chosen: $chosen; development done $(( $(date +%s) - start ))s"
# As run: the development phase from a clone at 4f5b87d (1312 s) chose
# tawm-euler-loguniform-segments (dev/choice.md). The test phase below was written then, before
# any test run: the chosen arm, the per-episode draw (tawm-euler) and TD-MPC2 (baseline), each
# trained on seeds 100-104 with TD-MPC2's seed phase, swept on the test initial states, with the
# zero-action reference of those episodes; the verdict judges the chosen arm against both
# TD-MPC2 variants (its own claims), and lists its paired difference from the per-episode draw
# (--reference); zero action is reported beside them.
# As run: the test phase from a clone at 2c1ab1a, about 7904 s over two sessions (test/sweep.md
# says how it was spent); TD-MPC2's seeds 102-103, stopped at step 1800 by the end of the first
# session, continued from there and were swept again (train.py now exits 1 when stopped, so
# main_job no longer sweeps such a run). The chosen arm became Wave's default draw afterwards.
if [ "$chosen" != tawm-euler ]; then
    for seeds in "100 101" "102 103" "104"; do
        pair test "$OUT/test" "$chosen" $seeds
        pair test "$OUT/test" tawm-euler $seeds
        pair test "$OUT/test" baseline $seeds
    done
    [ -f "$OUT/test/runs/zero-action.csv" ] || python studies/tools/reference_sweep.py env=pde-wave \
        --out "$OUT/test/runs" --episodes 10 --episode-set test
    [ $ran -eq 0 ] && [ -f "$OUT/test/sweep.md" ] || python studies/tools/merge_sweeps.py "$OUT"/test/runs/*.csv --env pde-wave --out "$OUT/test" \
        --reference tawm-euler --budgets "$OUT/test/coverage/budgets.csv" \
        --wall-time $(( $(date +%s) - start )) \
        --title "PDE Wave coverage: $chosen against the per-episode draw and TD-MPC2 (5 test seeds, test initial states)"
fi
echo "done $(( $(date +%s) - start ))s"
