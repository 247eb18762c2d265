#!/bin/bash
# Asks: Does a seed phase with smaller random actions let Wave's controllers learn to hold back?
# Issue 26, "why nothing beats doing nothing" on Wave, the fix of what is ours: the seed phase.
# results/pde-wave/plan-probe measured that no transition the value-range runs trained on has an
# action rms below 0.19 (TD-MPC2's uniform seed actions in 8 dimensions concentrate near
# 1/√3 = 0.577; the planner then acts at 0.77-0.89), that TAWM's model ranks its own plan above no
# action at 84-95 % of decisions while the world ranks no action first at 50-86 %: no action is
# outside the data, and the model's guess there is wrong.
# Stated before any run: the arm scales every seed action by a factor drawn uniformly in [0, 1]
# (seed_action_scale=uniform, recipe.envs.ScaledRandomActions); nothing else changes. Both models,
# seeds 0 and 1, 8000 environment steps and updates (0.8 % of the paper's 1M), 10 episodes per
# Δt from the dev initial states, the zero-action reference of the same episodes; each run
# probed as results/pde-wave/plan-probe was. It is compared with the default-support runs of
# results/pde-wave/value-range/default (the same seeds and settings, TD-MPC2's seed phase; they
# trained at cbd0954, and no commit since changed how a run trains but this option).
# The rule for the Wave env config's default: seed_action_scale=uniform is adopted if TAWM-Euler's
# score under it (time-averaged reward averaged over the eight Δt and the two seeds,
# studies/tools/choose_arm.py) beats its score with TD-MPC2's seed phase by more than the env's margin
# 18.9417 (choice.md); a claim from it then needs its own study on the test seeds. Otherwise
# TD-MPC2's seed phase stays. TD-MPC2's own runs under both are reported as measured.
# The sweeps and coverage land under $OUT before the probe runs; a rerun skips what is there. Run
# from the repository root in the README's environment.
# dt=loguniform: the paper's per-episode draw, Wave's default when this ran (it now redraws Δt
# every 1 s of simulated time, balanced: results/pde-wave/coverage, docs/decisions.md).
set -e
OUT=${OUT:-results/pde-wave/seed-actions}
RUNS=${RUNS:-runs/pde-wave-seed-actions}
start=$(date +%s)
missing=0
for s in 0 1; do for m in baseline tawm-euler; do
    [ -f "$OUT/runs/$m-seed$s.csv" ] && [ -f "$OUT/coverage/$m-seed$s.csv" ] || missing=1
done; done
if [ $missing -eq 1 ]; then
    python examples/main_job.py --config-dir studies/config env=pde-wave dt=loguniform seed_action_scale=uniform --seeds 0 1 --episodes 10 \
        --out "$OUT" --runs "$RUNS" --resume --jobs 2
    python studies/tools/merge_sweeps.py "$OUT"/runs/*.csv results/pde-wave/dev-seeds/runs/zero-action.csv \
        --env pde-wave --out "$OUT" --reference zero-action --budgets "$OUT/coverage/budgets.csv" \
        --wall-time $(( $(date +%s) - start )) \
        --title "PDE Wave Δt sweep, seed actions scaled by U(0, 1) (seeds 0-1, dev initial states)"
fi
echo "sweeps done $(( $(date +%s) - start ))s"
python studies/tools/choose_arm.py scaled="$OUT"/runs/tawm-euler-seed0.csv scaled="$OUT"/runs/tawm-euler-seed1.csv \
    default=results/pde-wave/value-range/default/runs/tawm-euler-seed0.csv \
    default=results/pde-wave/value-range/default/runs/tawm-euler-seed1.csv \
    --seeds 0 1 --default tawm-euler@default --margin 18.9417 --out "$OUT/choice.md"
python studies/tools/pde_plan_probe.py "$RUNS"/{baseline,tawm-euler}-seed{0,1} --out "$OUT/probe"
echo "done $(( $(date +%s) - start ))s"
