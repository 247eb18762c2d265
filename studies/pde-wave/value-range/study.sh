#!/bin/bash
# Asks: Does the critic's two-hot support (symlog range) cause Wave's large actions?
# Issue 26, "why nothing beats doing nothing" on Wave: does the critic's support cause it?
# TD-MPC2 (and so TAWM) predicts rewards and values as two-hot distributions over 101 bins in
# [-10, 10] of symlog space: nothing beyond symexp(10) = 22026 in size. results/pde/action-scale
# measured that on Wave the seed phase's uniform actions put 80-100 % of the discounted costs-to-go
# beyond that (and single rewards beyond it from 0.5 s on), where the critic sees every one of
# them as -22026, so the data cannot tell a state that costs that from one that costs a thousand
# times more. The largest cost there is an episode's last decision at 1 s, 1.2e6 (the mean over
# episodes of last_state_cost); ×20 for the recipe's discount on Wave (0.95): 2.4e7, symlog 17.0.
# Stated before any run: the arm widens the support to [-20, 20] (symexp(20) = 4.9e8) with 201
# bins, the same 0.2 of symlog per bin (model.overrides vmin/vmax/num_bins); nothing else
# changes. Both models, each with the default support and the widened one, seeds 0 and 1, 8000
# environment steps and updates each (0.8 % of the paper's 1M on Wave), 10 episodes per Δt from
# the dev initial states, the zero-action reference of the same episodes
# (results/pde-wave/dev-seeds/runs/zero-action.csv); every sweep records how hard each model acts
# (action_rms). The default-support runs retrain results/pde-wave/dev-seeds's seeds 0 and 1 at this code.
# Read: the widened arm beats the default one, and whether either comes near zero action.
# Each setting lands its sweeps and coverage under $OUT/<setting> before the next starts (commit
# them then); a rerun skips what is there. Run from the repository root in the README's
# environment.
# dt=loguniform: the paper's per-episode draw, Wave's default when this ran (it now redraws Δt
# every 1 s of simulated time, balanced: results/pde-wave/coverage, docs/decisions.md).
set -e
OUT=${OUT:-results/pde-wave/value-range}
RUNS=${RUNS:-runs/pde-wave-value-range}
start=$(date +%s)
setting() {  # setting NAME OVERRIDE...
    local name=$1; shift
    local missing=0
    for s in 0 1; do for m in baseline tawm-euler; do
        [ -f "$OUT/$name/runs/$m-seed$s.csv" ] && [ -f "$OUT/$name/coverage/$m-seed$s.csv" ] || missing=1
    done; done
    if [ $missing -eq 0 ]; then echo "$name: committed, skipped"; return; fi
    python examples/main_job.py --config-dir studies/config env=pde-wave dt=loguniform "$@" --seeds 0 1 --episodes 10 \
        --out "$OUT/$name" --runs "$RUNS/$name" --resume --jobs 2
    python studies/tools/merge_sweeps.py "$OUT/$name"/runs/*.csv results/pde-wave/dev-seeds/runs/zero-action.csv \
        --env pde-wave --out "$OUT/$name" --reference zero-action \
        --budgets "$OUT/$name/coverage/budgets.csv" --wall-time $(( $(date +%s) - start )) \
        --title "PDE Wave Δt sweep, critic support $name (seeds 0-1, dev initial states)"
    echo "$name done $(( $(date +%s) - start ))s"
}
setting default
setting wide +model.overrides.vmin=-20.0 +model.overrides.vmax=20.0 +model.overrides.num_bins=201
