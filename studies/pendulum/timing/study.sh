#!/bin/bash
# Asks: What loop jitter and late commands do to TD-MPC2 and TAWM-Euler on Pendulum.
# Development by the ledger (studies/test-sets.yaml): it reuses the test set pendulum-100-109,
# which pendulum/test spent first; it is no test (labelled so after it ran, issue 43).
# Issue 28 on Pendulum: what jitter and late commands do to TD-MPC2 (trained at 0.05 s), to
# TAWM-Euler trained as today (uniform per-episode Δt in [0.01, 0.2] s, no timing) and to
# TAWM-Euler trained with jitter σ 0.25 and latency ℓ/Δt ~ U[0.01, 0.75] per episode, planning
# with the latency (model tawm-euler-timing, timing config jitter-latency); 8000 environment steps
# and updates each, fresh training seeds 100-104, test initial states, 10 episodes per seed.
#
# Conditions (each evaluated at the baseline's 0.05 s and at 0.1 s, from the same initial states:
# evaluate.py --dts 0.05 0.1): nominal (no jitter, no latency), jitter σ 0.1, 0.25,
# 0.5 (truncated at 1.9 standard deviations, so that σ 0.5 keeps Δt positive), latency
# ℓ/Δt 0.25, 0.5, 0.75 (fixed within the evaluation). At the latency conditions TAWM-Euler as
# trained today is also evaluated planning with the latency (<model>-planner-latency-on): what
# the planner alone buys a time-aware model that never saw a late command.
# Each condition's seed-level claims come from merge_sweeps.py; timing_report.py sets the
# conditions side by side (timing.md, timing.png). Nothing here was tuned: the grid is the
# issue's, the training timing its middle.
#
# main_job's own sweep of each run (the five evaluation Δt, its 0.05 and 0.1 s from other initial
# states than the conditions') and the training records go to train/.
# Seeds are trained in groups; each finished group's sweeps and coverage land under $OUT before
# the next starts (commit them then), and a rerun skips what is there. Run from the repository
# root in the README's environment.
set -e
OUT=${OUT:-results/pendulum/timing}
RUNS=${RUNS:-runs/timing-pendulum}
VARIANTS="baseline tawm-euler tawm-euler-timing"
start=$(date +%s)

evaluate() {  # evaluate CONDITION RUN NAME OPTION...: one run's sweep under one condition
    local condition=$1 run=$2 name=$3; shift 3
    local csv="$OUT/$condition/runs/$name.csv"
    [ -f "$csv" ] && return
    # written under $RUNS first: a sweep cut short is not mistaken for a whole one
    python examples/evaluate.py "$RUNS/$run" --out "$RUNS/sweeps/$condition" --name "$name" \
        --dts 0.05 0.1 --episodes 10 --num-envs 10 --episode-set test --threads 1 "$@" > /dev/null
    mkdir -p "$OUT/$condition/runs"
    cp "$RUNS/sweeps/$condition/$name.csv" "$csv"
}

group() {  # group SEED...: train the variants at these seeds, then every condition's sweeps
    local missing=0
    for seed in "$@"; do
        for variant in $VARIANTS; do
            for record in runs coverage; do
                [ -f "$OUT/train/$record/$variant-seed$seed.csv" ] || missing=1
            done
        done
    done
    if [ $missing -eq 0 ]; then echo "seeds $*: committed, skipped"; return; fi
    python examples/main_job.py --config-dir studies/config --variants $VARIANTS --seeds "$@" --episodes 10 \
        --episode-set test --out "$OUT/train" --runs "$RUNS" --resume --jobs 2
    local jobs=()
    for seed in "$@"; do
        for variant in $VARIANTS; do
            run="$variant-seed$seed"
            jobs+=("nominal $run $run")
            for sigma in 0.1 0.25 0.5; do
                jobs+=("jitter$sigma $run $run --jitter $sigma --jitter-bound 1.9")
            done
            for fraction in 0.25 0.5 0.75; do
                jobs+=("latency$fraction $run $run --latency $fraction")
                if [ "$variant" = tawm-euler ]; then
                    jobs+=("latency$fraction $run $run-planner-latency-on --latency $fraction --planner-latency on")
                fi
            done
        done
    done
    printf '%s\n' "${jobs[@]}" | xargs -P 2 -L 1 bash -c 'evaluate "$@"' _
    echo "seeds $* done $(( $(date +%s) - start ))s"
}
export -f evaluate
export OUT RUNS

group 100 101
group 102 103
group 104
for condition in nominal jitter0.1 jitter0.25 jitter0.5 latency0.25 latency0.5 latency0.75; do
    python studies/tools/merge_sweeps.py "$OUT/$condition"/runs/*.csv --env pendulum \
        --out "$OUT/$condition" --reference tawm-euler \
        --title "Pendulum-v1 deployment timing: $condition (5 test seeds)"
done
python studies/tools/timing_report.py "$OUT" --env pendulum --wall-time $(( $(date +%s) - start ))
echo "done $(( $(date +%s) - start ))s"
