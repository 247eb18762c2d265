#!/bin/bash
# Asks: The Pendulum headline: TAWM-Euler against TD-MPC2 on 10 fresh seeds and the test initial states, at equal steps and equal simulated time.
# The Pendulum headline study under the evidence protocol (docs/results.md, "How a claim is
# judged"): TAWM-Euler against TD-MPC2 at the recipe's defaults, 10 fresh training seeds
# (config.yaml's test_seeds; the defaults were chosen on seeds 0-2 and the dev initial states),
# 8000 steps and updates per model, evaluated on the test initial states (10 episodes per seed
# and Δt). The other budget unit: TAWM-Euler given TD-MPC2's simulated time instead of its steps
# (model=tawm-euler-time-matched, main_job.py --simulated-time 400: each run takes the steps its
# own Δt draws need to span TD-MPC2's 400 s). Two seeds at a time, so that a
# session that stops keeps every pair it finished (each run's sweep CSV under runs/ here);
# --resume continues a killed pair. Run from the repository root in the README's environment.
# As run: from a clone, the first pair's TAWM and TD-MPC2 at commit 9038221 (its coverage.py from
# 3519710), the rest at the commit its sweep.md names (the same training and evaluation code:
# later commits changed the reports and added --simulated-time), pairs across sessions; the merge
# (and any interim one, whose notes say how many seeds it holds) from main.
set -e
OUT=${OUT:-results/pendulum/test}
RUNS=${RUNS:-runs/pendulum_test}
start=$(date +%s)
# committed: whether each run of a pair has its sweep and coverage under $OUT (runs/ does not
# outlive a session, so a later session skips what an earlier one committed)
committed() {
    for s in $pair; do for m in "$@"; do
        [ -f "$OUT/runs/$m-seed$s.csv" ] && [ -f "$OUT/coverage/$m-seed$s.csv" ] || return 1
    done; done
}
for pair in "100 101" "102 103" "104 105" "106 107" "108 109"; do
    if ! committed tawm-euler baseline; then
        python examples/main_job.py --config-dir studies/config --variants tawm-euler baseline --seeds $pair --episodes 10 \
            --episode-set test --out "$OUT" --runs "$RUNS" --resume
        python studies/tools/coverage.py $(for s in $pair; do echo "$RUNS/tawm-euler-seed$s $RUNS/baseline-seed$s"; done) \
            --out "$OUT/coverage"
    fi
    if ! committed tawm-euler-time-matched; then
        python examples/main_job.py --config-dir studies/config --variants tawm-euler-time-matched --simulated-time 400 \
            --seeds $pair --episodes 10 --episode-set test --out "$OUT" --runs "$RUNS" --resume
        python studies/tools/coverage.py $(for s in $pair; do echo "$RUNS/tawm-euler-time-matched-seed$s"; done) \
            --out "$OUT/coverage"
    fi
    echo "pair $pair done $(( $(date +%s) - start ))s"
done
python studies/tools/merge_sweeps.py "$OUT"/runs/*.csv --out "$OUT" --budgets "$OUT/coverage/budgets.csv" \
    --wall-time $(( $(date +%s) - start )) --title "Pendulum-v1 Δt sweep (10 test seeds, test initial states)"
echo "done $(( $(date +%s) - start ))s"
