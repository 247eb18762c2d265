#!/bin/bash
# The Pendulum headline study under the evidence protocol (docs/results.md, "How a claim is
# judged"): TAWM-Euler against TD-MPC2 at the recipe's defaults, 10 fresh training seeds
# (config.yaml's test_seeds; the defaults were chosen on seeds 0-2 and the dev initial states),
# 8000 steps and updates per model, evaluated on the test initial states (10 episodes per seed
# and Δt). The other budget unit: TAWM-Euler given TD-MPC2's simulated time instead of its steps
# (model=tawm-euler-time-matched, 6300 steps: see that config). Two seeds at a time, so that a
# session that stops keeps every pair it finished (each run's sweep CSV under runs/ here);
# --resume continues a killed pair. Run from the repository root in the README's environment.
set -e
OUT=${OUT:-results/pendulum_test}
RUNS=${RUNS:-runs/pendulum_test}
start=$(date +%s)
for pair in "100 101" "102 103" "104 105" "106 107" "108 109"; do
    python examples/main_job.py --variants tawm-euler baseline --seeds $pair --episodes 10 \
        --episode-set test --out "$OUT" --runs "$RUNS" --resume
    python examples/main_job.py --variants tawm-euler-time-matched --steps 6300 --seeds $pair \
        --episodes 10 --episode-set test --out "$OUT" --runs "$RUNS" --resume
    python examples/coverage.py "$RUNS"/*-seed${pair% *} "$RUNS"/*-seed${pair#* } --out "$OUT/coverage"
    echo "pair $pair done $(( $(date +%s) - start ))s"
done
python examples/merge_sweeps.py "$OUT"/runs/*.csv --out "$OUT" --title "Pendulum-v1 Δt sweep (10 test seeds, test initial states)"
echo "done $(( $(date +%s) - start ))s"
