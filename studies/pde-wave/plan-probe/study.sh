#!/bin/bash
# Asks: Why the trained Wave planners act near the bound where no action costs far less.
# Issue 26, "why nothing beats doing nothing" on Wave: why do the trained planners act at
# 0.77-0.89 of the bound (results/pde-wave/value-range) on a task where no action costs
# 12.6 per decision and theirs thousands? studies/tools/pde_plan_probe.py scores, at every decision
# of 10 dev episodes per Δt, the planner's own plan and no action over its horizon, once by its
# model and once by the world (from a copy of the simulator's state), and reads how large the
# actions of each run's training data are.
# The runs: results/pde-wave/value-range's eight (TD-MPC2 and TAWM-Euler, seeds 0-1, 8000 steps,
# the default critic support and the widened one). As run: on their checkpoints, trained from a
# clone at cbd0954, with the probe at the commit its reports name. runs/ does not outlive a
# session: the loop below trains any run that is missing with the same settings first.
# TAWM is probed at 0.01, 0.1 and 1 s, TD-MPC2 at its 0.1 s. Run from the repository root in
# the README's environment.
# dt=loguniform: the paper's per-episode draw, Wave's default when this ran (it now redraws Δt
# every 1 s of simulated time, balanced: results/pde-wave/coverage, docs/decisions.md).
set -e
OUT=${OUT:-results/pde-wave/plan-probe}
RUNS=${RUNS:-runs/pde-wave-value-range}
wide="+model.overrides.vmin=-20.0 +model.overrides.vmax=20.0 +model.overrides.num_bins=201"
for setting in default wide; do
    for model in baseline tawm-euler; do
        for seed in 0 1; do
            run="$RUNS/$setting/$model-seed$seed"
            [ -d "$run/checkpoints" ] && continue
            extra=""; [ $setting = wide ] && extra=$wide
            python examples/train.py "hydra.searchpath=[file://$PWD/studies/config]" env=pde-wave dt=loguniform model=$model model.name=$model seed=$seed \
                run_dir="$run" threads=1 $extra
        done
    done
    python studies/tools/pde_plan_probe.py "$RUNS/$setting"/{baseline,tawm-euler}-seed{0,1} \
        --out "$OUT/$setting"
done
