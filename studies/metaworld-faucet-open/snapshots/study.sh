#!/bin/bash
# Asks: How far one snapshot of weights (the checkpoint before the last) moves faucet-open's figures.
# Development by the ledger (studies/test-sets.yaml): it reuses the test set metaworld-faucet-open-100-102,
# which metaworld-faucet-open/sweep spent first; it is no test (labelled so after it ran, issue 43).
# Issue 27, a secondary analysis beside the study's verdict (which stays on each run's last
# checkpoint): every run of the study swept again at the checkpoint it keeps before its last
# (1000 or fewer updates earlier), both models, the same seven Δt, 30 test episodes and initial
# states as the study's sweep. It measures how far one snapshot of weights moves the figures
# (faucet-open's TAWM-Euler seeds 100 and 101 went from 0.267-0.767 at some Δt to 0.933-1.000
# at every Δt, results/metaworld-faucet-open/snapshots/README.md). Stated for box-close before any of its sweeps ran.
# Needs the runs' folders (runs/ is not in the repository: run it on the machine that trained
# them). A run whose record is there is skipped. From the repository root:
#     RUNS=runs/metaworld-faucet-open bash studies/metaworld-faucet-open/snapshots/study.sh
#     TASK=box-close RUNS=runs/metaworld-box-close bash studies/metaworld-faucet-open/snapshots/study.sh
set -e
TASK=${TASK:-faucet-open}
OUT=${OUT:-results/metaworld-$TASK/snapshots}
RUNS=${RUNS:-runs/metaworld-$TASK}
SEEDS=${SEEDS:-100 101 102}
for seed in $SEEDS; do
    for model in tawm-euler baseline; do
        run="$RUNS/$model-seed$seed"
        previous=$(ls "$run/checkpoints" | sort | tail -n 2 | head -n 1)
        if [ -z "$previous" ] || [ "$previous" = "$(ls "$run/checkpoints" | sort | tail -n 1)" ]; then
            echo "$run keeps no checkpoint before its last" >&2; exit 1
        fi
        name="$model-seed$seed-step$((10#${previous#checkpoint-}))"
        if [ -f "$OUT/$name.csv" ]; then echo "$name: on record, skipped"; continue; fi
        start=$(date +%s)
        python examples/evaluate.py "$run/checkpoints/$previous" --out "$OUT" --episodes 30 \
            --num-envs 30 --name "$name" --threads 1 --episode-set test
        echo "$name done in $(( $(date +%s) - start )) s"
    done
done
