#!/bin/bash
# Asks: Which Δt_max do the model-error probe and the bandit propose on Pendulum, and which candidate serves TAWM-Euler best (development)?
# The design is design.yaml beside this script (arms, seeds, budgets, margin, the one family of 36
# claims and the rule the final design takes from it), committed before any of its runs. On the
# development seeds 0-2 and initial states. One session on the 2-core machine (runs/ does not
# outlive it): the five arms' training (each arm's three seeds in one process) about 40 min and
# their Δt sweeps about 25 min, the probes about 5 min, the three bandits about 20 min.
# Run from the repository root in the README's environment.
set -euo pipefail
OUT=${OUT:-results/pendulum/dt-max-dev}
RUNS=${RUNS:-runs/pendulum_dt_max_dev}
DESIGN=studies/pendulum/dt-max-dev/design.yaml
EVAL="env.eval_dts=[0.01,0.02,0.05,0.1,0.2,0.4]"
python studies/tools/design.py "$DESIGN"
start=$(date +%s)
python examples/main_job.py --config-dir studies/config "$EVAL" \
    --variants tawm-euler-dt-max0.1 tawm-euler tawm-euler-dt-max0.4 tawm-euler-dt-max0.8 baseline \
    --batch-seeds --seeds 0 1 2 --episodes 10 --episode-set dev --jobs 2 --resume \
    --out "$OUT/sweep" --runs "$RUNS"
echo "trained and swept $(( $(date +%s) - start ))s"
probe() {  # the probe on the seed's run trained on [0.01, 0.8] s, from the default 0.05 s up
    python examples/dt_max.py "$RUNS/tawm-euler-dt-max0.8-seed$1" --dts 0.05 0.1 0.2 0.4 0.8 \
        --tolerance 0.5 --episodes 4 --episode-set dev --out "$OUT/probe/seed$1"
}
bandit() {  # the candidates as arms, one run's 8000 steps in all (its runs stay under runs/)
    python examples/dt_max_bandit.py --arms 0.1 0.2 0.4 0.8 --total-steps 8000 --pull-steps 1000 \
        --score-episodes 4 --seed "$1" --episode-set dev --resume --out "$OUT/bandit/seed$1" \
        --runs "$RUNS/bandit-seed$1"
}
probe 0 > "$OUT/probe-0.log" 2>&1 &
first=$!
probe 1
probe 2
wait $first
echo "probed $(( $(date +%s) - start ))s"
bandit 0 > "$OUT/bandit-0.log" 2>&1 &
first=$!
bandit 1
wait $first
bandit 2
echo "bandits $(( $(date +%s) - start ))s"
python studies/tools/merge_sweeps.py "$OUT/sweep/sweep.csv" --overrides "$EVAL" --out "$OUT" \
    --design "$DESIGN" --title "Pendulum-v1: Δt_max candidates (development, 3 seeds)"
python studies/tools/dt_max_compare.py --design "$DESIGN" --sweep "$OUT/sweep.csv" \
    --probes "$OUT"/probe/seed{0,1,2} --bandits "$OUT"/bandit/seed{0,1,2} --out "$OUT/compare.md"
