#!/bin/bash
# Asks: Which Δt_max do the model-error probe and the bandit propose on DMC cartpole-swingup, and which candidate serves TAWM-Euler best (development)?
# The design is design.yaml beside this script (arms, seeds, budgets, margin, the one family of 40
# claims and the rule the cartpole test takes from it), committed before any of its runs. On the
# development seeds 0-2 and initial states; studies/pendulum/dt-max-dev's procedure on this task.
# One session on the 2-core machine (runs/ does not outlive it), estimated from the cartpole
# development sweep (two arms' training and sweeps 1800 s before seeds were batched) and
# Pendulum's: the five arms' training and sweeps about 90 min, the probes about 5 min, the three
# bandits about 30 min.
# Run from the repository root in the README's environment with the dmc extra.
set -euo pipefail
OUT=${OUT:-results/dmc-cartpole-swingup/dt-max-dev}
RUNS=${RUNS:-runs/dmc-cartpole-swingup_dt_max_dev}
DESIGN=studies/dmc-cartpole-swingup/dt-max-dev/design.yaml
EVAL="env.eval_dts=[0.01,0.02,0.04,0.08,0.16,0.2]"
python studies/tools/design.py "$DESIGN"
start=$(date +%s)
python examples/main_job.py --config-dir studies/config env=dmc-cartpole-swingup "$EVAL" \
    --variants tawm-euler-dt-max0.04 tawm-euler-dt-max0.08 tawm-euler tawm-euler-dt-max0.2 \
    baseline --batch-seeds --seeds 0 1 2 --episodes 10 --episode-set dev --jobs 2 --resume \
    --out "$OUT/sweep" --runs "$RUNS"
echo "trained and swept $(( $(date +%s) - start ))s"
probe() {  # the probe on the seed's run trained on [0.01, 0.2] s, from the default 0.02 s up
    python examples/dt_max.py "$RUNS/tawm-euler-dt-max0.2-seed$1" --dts 0.02 0.04 0.08 0.16 0.2 \
        --tolerance 0.5 --episodes 4 --episode-set dev --out "$OUT/probe/seed$1"
}
bandit() {  # the candidates as arms, one run's 8000 steps in all (its runs stay under runs/)
    python examples/dt_max_bandit.py env=dmc-cartpole-swingup --arms 0.04 0.08 0.16 0.2 \
        --total-steps 8000 --pull-steps 1000 --score-episodes 4 --seed "$1" --episode-set dev \
        --resume --out "$OUT/bandit/seed$1" --runs "$RUNS/bandit-seed$1"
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
python studies/tools/merge_sweeps.py "$OUT/sweep/sweep.csv" --overrides "$EVAL" --out "$OUT" --wall-time $(( $(date +%s) - start )) \
    --env dmc-cartpole-swingup --design "$DESIGN" \
    --title "dmc-cartpole-swingup: Δt_max candidates (development, 3 seeds)"
python studies/tools/dt_max_compare.py --design "$DESIGN" --sweep "$OUT/sweep.csv" \
    --probes "$OUT"/probe/seed{0,1,2} --bandits "$OUT"/bandit/seed{0,1,2} --out "$OUT/compare.md"
