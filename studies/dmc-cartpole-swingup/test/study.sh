#!/bin/bash
# Asks: The cartpole-swingup headline: TAWM-Euler against TD-MPC2 on 5 fresh seeds and the test initial states.
# The DMC cartpole-swingup headline study under the evidence protocol (docs/results.md, "How a
# claim is judged"): TAWM-Euler (Δt log-uniform per episode in [0.01, 0.16] s) against TD-MPC2 at
# 0.02 s, 5 fresh training seeds (the first five of config.yaml's test_seeds), 8000 steps and
# updates per model, evaluated on the test initial states (10 episodes per seed and Δt). Two
# seeds at a time, so that a session that stops keeps every pair it finished; --resume
# continues a killed one. Run from the repository root in the README's environment.
# dt=loguniform: the paper's per-episode draw, the env config's default when this ran (it now
# draws balanced episodes, results/dmc-cartpole-swingup/coverage).
set -e
OUT=${OUT:-results/dmc-cartpole-swingup/test}
RUNS=${RUNS:-runs/dmc-cartpole-swingup-test}
start=$(date +%s)
for seeds in "100 101" "102 103" "104"; do
    # seeds whose sweeps are committed are done (runs/ does not outlive a session)
    missing=0
    for s in $seeds; do for m in tawm-euler baseline; do
        [ -f "$OUT/runs/$m-seed$s.csv" ] && [ -f "$OUT/coverage/$m-seed$s.csv" ] || missing=1
    done; done
    if [ $missing -eq 0 ]; then echo "seeds $seeds: committed, skipped"; continue; fi
    python examples/main_job.py --config-dir studies/config env=dmc-cartpole-swingup dt=loguniform --seeds $seeds --episodes 10 \
        --episode-set test --out "$OUT" --runs "$RUNS" --resume
    for s in $seeds; do
        python studies/tools/coverage.py "$RUNS"/*-seed$s --out "$OUT/coverage"
    done
    echo "seeds $seeds done $(( $(date +%s) - start ))s"
done
python studies/tools/merge_sweeps.py "$OUT"/runs/*.csv --env dmc-cartpole-swingup --out "$OUT" \
    --budgets "$OUT/coverage/budgets.csv" --wall-time $(( $(date +%s) - start )) \
    --title "dmc-cartpole-swingup Δt sweep (5 test seeds, test initial states)"
echo "done $(( $(date +%s) - start ))s"
