#!/bin/bash
# Asks: Do 5 seeds trained in one process (train.py seeds=[...]) give the sweep their solo runs give?
# Design, committed before the first run (issue 42). A development study: it tests the
# batching, not TAWM, and spends no test set (training seeds 0-4, the dev initial states).
# Arms: TAWM-Euler at the recipe's Pendulum defaults (cpu preset, Δt uniform per episode in
# [0.01, 0.2] s, 8000 steps and updates), trained two ways on the same seeds: solo (main_job.py,
# one process per seed, --jobs 1) and batched (main_job.py --batch-seeds: the 5 seeds in one
# process). Each seed draws the same random numbers either way (tests/test_seeds.py); the two
# differ only by the rounding of the stacked update's kernels, which thousands of updates
# amplify, so the runs are not expected to be equal, only alike.
# Evaluation: the main job's sweep, the 5 evaluation Δt, 10 episodes per seed and Δt from the
# dev initial states, the same episodes for both arms.
# The one family of claims (5 claims, Holm over them): at each evaluation Δt, the paired
# difference batched − solo of a seed's mean time-averaged reward lies within ±0.118 (Pendulum's
# margin, env config), by two one-sided t tests over the 5 seeds (TOST, 95 %). The report
# (studies/tools/paired_arms.py) gives the intervals beside the between-seed spread of solo.
# Budget: 10 runs of 8000 steps, each 1/62.5 of TD-MPC2's 500k steps at the cpu preset.
# Run from the repository root in the README's environment.
# As run (2026-12-24, one session, the two arms side by side on the 2-core machine): the solo arm
# at e21dedc (training 765 s for the five runs one after the other); the batched arm at 13176f0
# (training 593 s for the five in one process), after the seeds run had gained the stacked
# search (1fcc118) and the closed-form Mish under vmap; its report says 13176f0-dirty because
# its worktree's results/ folder had been deleted before it ran (no file of code differed). An
# earlier batched arm at e21dedc, planning seed by seed, was stopped at step 4300 as superseded.
# paired_arms.py ran at 6d90381; the per-run CSVs were dropped (sweep.csv holds them row for row).
set -e
OUT=${OUT:-results/pendulum/batched-vs-solo}
RUNS=${RUNS:-runs/pendulum_batched_vs_solo}
start=$(date +%s)
mkdir -p "$(dirname "$RUNS")"
# the two arms side by side, one core each: their wall times are the speed of batching under
# the same load (the solo arm's five runs one after the other against one process of five)
python examples/main_job.py --variants tawm-euler --seeds 0 1 2 3 4 --episodes 10 --episode-set dev \
    --jobs 1 --out "$OUT/solo" --runs "$RUNS/solo" --resume > "$RUNS-solo.log" 2>&1 &
solo=$!
python examples/main_job.py --variants tawm-euler --seeds 0 1 2 3 4 --episodes 10 --episode-set dev \
    --jobs 1 --batch-seeds --out "$OUT/batched" --runs "$RUNS/batched" --resume > "$RUNS-batched.log" 2>&1 &
batched=$!
wait $solo && echo "solo done $(( $(date +%s) - start ))s"
wait $batched && echo "batched done $(( $(date +%s) - start ))s"
python studies/tools/paired_arms.py "$OUT/solo/sweep.csv" "$OUT/batched/sweep.csv" \
    --names solo batched --margin 0.118 --out "$OUT"
