#!/bin/bash
# Asks: What loop jitter and late commands do to TD-MPC2 and TAWM-Euler on cartpole-swingup.
# Development by the ledger (studies/test-sets.yaml): it reuses the test set dmc-cartpole-swingup-100-104,
# which dmc-cartpole-swingup/test spent first; it is no test (labelled so after it ran, issue 43).
# Issue 28 on DMC cartpole-swingup: what jitter and late commands do to TD-MPC2 (trained at its
# 0.02 s), to TAWM-Euler trained as today (the env config's draw: Δt in [0.01, 0.16] s, episodes
# balanced so that transitions are log-uniform; no timing) and to TAWM-Euler trained with jitter
# σ 0.25 and latency ℓ/Δt ~ U[0.01, 0.75] per episode, planning with the latency (model
# tawm-euler-timing, timing config jitter-latency); 8000 environment steps and updates each,
# fresh training seeds 100-104, test initial states, 10 episodes per seed.
# One setting differs from Pendulum's study, forced by the adapter and not tuned: the training
# jitter is truncated at 1 standard deviation (timing.jitter_bound=1.0; only the timing model
# jitters in training), because at 1.9 the top of the range, 0.16 s × (1 + 1.9 × 0.25), passes
# the 0.2 s DMControlDtAdapter honours, and the transform refuses it.
#
# Conditions (each evaluated at the baseline's 0.02 s and at 0.04 s, from the same initial states:
# evaluate.py --dts 0.02 0.04): nominal (no jitter, no latency), jitter σ 0.1, 0.25,
# 0.5 (truncated at 1.9 standard deviations, so that σ 0.5 keeps Δt positive), latency
# ℓ/Δt 0.25, 0.5, 0.75 (fixed within the evaluation). At the latency conditions TAWM-Euler as
# trained today is also evaluated planning with the latency (<model>-planner-latency-on): what
# the planner alone buys a time-aware model that never saw a late command.
# Each condition's seed-level claims come from merge_sweeps.py; timing_report.py sets the
# conditions side by side (timing.md, timing.png). Nothing here was tuned: the grid is the
# issue's, the training timing Pendulum's study's.
#
# main_job's own sweep of each run (the five evaluation Δt, its 0.02 and 0.04 s from other initial
# states than the conditions') and the training records go to train/.
# Seeds are trained in groups; each finished group's sweeps and coverage land under $OUT before
# the next starts (commit them then), and a rerun skips what is there. Run from the repository
# root in the README's environment.
set -e
OUT=${OUT:-results/dmc-cartpole-swingup/timing}
RUNS=${RUNS:-runs/timing-cartpole}
VARIANTS="baseline tawm-euler tawm-euler-timing"
start=$(date +%s)

evaluate() {  # evaluate CONDITION RUN NAME OPTION...: one run's sweep under one condition
    local condition=$1 run=$2 name=$3; shift 3
    local csv="$OUT/$condition/runs/$name.csv"
    [ -f "$csv" ] && return
    # written under $RUNS first: a sweep cut short is not mistaken for a whole one
    python examples/evaluate.py "$RUNS/$run" --out "$RUNS/sweeps/$condition" --name "$name" \
        --dts 0.02 0.04 --episodes 10 --num-envs 10 --episode-set test --threads 1 "$@" > /dev/null \
        || { echo "sweep $condition/$name failed" >&2; return 1; }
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
    # a group whose training records are committed is not trained again (runs/ does not
    # outlive a session); its sweeps that are missing still run (evaluate skips the others)
    if [ $missing -eq 0 ]; then echo "seeds $*: training committed, skipped"; else
    python examples/main_job.py --config-dir studies/config env=dmc-cartpole-swingup timing.jitter_bound=1.0 --variants $VARIANTS --seeds "$@" --episodes 10 \
        --episode-set test --out "$OUT/train" --runs "$RUNS" --resume --jobs 2
    fi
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
    python studies/tools/merge_sweeps.py "$OUT/$condition"/runs/*.csv --env dmc-cartpole-swingup \
        --out "$OUT/$condition" --reference tawm-euler \
        --title "dmc-cartpole-swingup deployment timing: $condition (5 test seeds)"
done
python studies/tools/timing_report.py "$OUT" --env dmc-cartpole-swingup --wall-time $(( $(date +%s) - start ))
echo "done $(( $(date +%s) - start ))s"
