#!/bin/bash
# Issue 26 on DMC cartpole-swingup, the other budget unit: the coverage study's two draws given
# TD-MPC2's simulated time instead of its steps. TD-MPC2 trains 8000 steps at 0.02 s, 160 s of
# simulated time; at 8000 steps the balanced draw (cartpole's default) spanned 439.1 s and the
# per-episode log-uniform draw 251.9 s (../test/coverage, results/dmc-cartpole-swingup/test).
# Here each TAWM-Euler run takes the steps (and as many updates) whose data span 160 s under its
# own Δt draws (main_job.py --simulated-time 160):
#   tawm-euler-time-matched             balanced draw (env config's dt, loguniform-balanced)
#   tawm-euler-loguniform-time-matched  the paper's per-episode draw
# Fresh training seeds 100-104, the test initial states, 10 episodes per seed and Δt, judged
# against the TD-MPC2 runs of results/dmc-cartpole-swingup/test (the same seeds and episodes, at
# its 8000 steps) by the seed-level verdict with the env's margin. Nothing is chosen here: the
# arms and the budget are the ones the coverage study and the evidence protocol name.
# Each pair of seeds lands its sweeps and coverage under $OUT before the next starts (commit
# them then); a rerun skips what is there. Run from the repository root in the README's
# environment.
set -e
OUT=${OUT:-results/dmc-cartpole-swingup/coverage/equal-time}
RUNS=${RUNS:-runs/dmc-cartpole-coverage-equal-time}
ARMS="tawm-euler-time-matched tawm-euler-loguniform-time-matched"
start=$(date +%s)
for seeds in "100 101" "102 103" "104"; do
    missing=0
    for s in $seeds; do for arm in $ARMS; do
        [ -f "$OUT/runs/$arm-seed$s.csv" ] && [ -f "$OUT/coverage/$arm-seed$s.csv" ] || missing=1
    done; done
    if [ $missing -eq 0 ]; then echo "seeds $seeds: committed, skipped"; continue; fi
    python examples/main_job.py --config-dir studies/config env=dmc-cartpole-swingup --variants $ARMS --simulated-time 160 \
        --seeds $seeds --episodes 10 --episode-set test --out "$OUT" --runs "$RUNS" --resume --jobs 2
    echo "seeds $seeds done $(( $(date +%s) - start ))s"
done
python studies/tools/merge_sweeps.py "$OUT"/runs/*.csv results/dmc-cartpole-swingup/test/runs/baseline-seed*.csv \
    --env dmc-cartpole-swingup --out "$OUT" --budgets "$OUT/coverage/budgets.csv" \
    --title "dmc-cartpole-swingup at TD-MPC2's simulated time (160 s): both draws against TD-MPC2 (5 test seeds, test initial states)" \
    --wall-time $(( $(date +%s) - start ))
