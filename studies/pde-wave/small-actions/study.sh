#!/bin/bash
# Asks: Does the same Wave training with actions ten times smaller beat doing nothing?
# Issue 26, "why nothing beats doing nothing" on Wave: the same training with actions ten times
# smaller. results/pde-wave/dev-seeds trained TAWM-Euler and TD-MPC2 with control-gym's actions in [-1, 1];
# results/pde/action-scale measured that uniform actions in [-1, 1] (what the seed phase collects)
# cost 395 times the initial state's energy by an episode's end at Δt = 0.1 s, and Gaussian ones
# of σ 0.05 already 2.7 times zero action's reward. Here the planner's [-1, 1] maps onto
# [-0.1, 0.1] (env.action_limit=0.1): seed 0, 8000 steps and updates per model (0.8 % of the
# paper's 1M), 10 episodes per Δt from the dev initial states, with the zero-action reference of
# the same episodes (results/pde-wave/dev-seeds/runs/zero-action.csv: zero force is the same at any limit).
# Run from the repository root in the README's environment.
# dt=loguniform: the paper's per-episode draw, Wave's default when this ran (it now redraws Δt
# every 1 s of simulated time, balanced: results/pde-wave/coverage, docs/decisions.md).
set -e
OUT=${OUT:-results/pde-wave/small-actions}
RUNS=${RUNS:-runs/pde-wave-small-actions}
start=$(date +%s)
python examples/main_job.py --config-dir studies/config env=pde-wave dt=loguniform env.action_limit=0.1 --seeds 0 --episodes 10 \
    --out "$OUT" --runs "$RUNS" --resume
python studies/tools/merge_sweeps.py "$OUT"/runs/*.csv results/pde-wave/dev-seeds/runs/zero-action.csv \
    --env pde-wave --out "$OUT" --reference zero-action --budgets "$OUT/coverage/budgets.csv" \
    --wall-time $(( $(date +%s) - start )) \
    --title "PDE Wave Δt sweep, actions in [-0.1, 0.1] (seed 0, dev initial states)" \
    --notes "TAWM-Euler and TD-MPC2 trained and evaluated with env.action_limit=0.1."
echo "done $(( $(date +%s) - start ))s"
