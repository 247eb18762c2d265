#!/bin/bash
# Asks: On DMC walker-walk at 24000 steps, does TAWM-Euler keep TD-MPC2's return at and below 0.05 s and beat it above, and what margin and cost per seed does that budget give the final study (development)?
# The design is design.yaml beside this script (arms, seeds, budgets, the one family of 8 claims),
# committed before any of its runs. On the development seeds 0-2 and initial states, already
# spent by dev-seeds at 8000 steps: it chooses the walker final's budget, measures the margin the
# rule gives at 24000 steps (studies/tools/margins.py, against the random-action sweep on these
# states that dev-seeds recorded) and the cost of a seed. One session on the 2-core machine
# (runs/ does not outlive it): each arm's three seeds in one process, the two side by side, then
# their sweeps. dev-seeds trained 8000 steps in 1892 s beside a test run and swept in 625 s, so
# the whole is planned at about 90 min.
# Run from the repository root in the README's environment with the dmc extra.
set -euo pipefail
OUT=${OUT:-results/dmc-walker-walk/budget-dev}
RUNS=${RUNS:-runs/dmc-walker-walk_budget-dev}
DESIGN=studies/dmc-walker-walk/budget-dev/design.yaml
RANDOM_ACTIONS=results/all-tasks/margins/dmc-walker-walk-random-action.csv
python studies/tools/design.py "$DESIGN"
start=$(date +%s)
python examples/main_job.py --config-dir studies/config env=dmc-walker-walk total_steps=24000 \
    env.margin=0.0 --variants tawm-euler baseline --batch-seeds --seeds 0 1 2 --episodes 10 \
    --episode-set dev --jobs 2 --resume --out "$OUT/sweep" --runs "$RUNS"
echo "trained and swept $(( $(date +%s) - start ))s"
python studies/tools/merge_sweeps.py "$OUT/sweep/sweep.csv" --out "$OUT" --wall-time $(( $(date +%s) - start )) \
    --env dmc-walker-walk --overrides total_steps=24000 env.margin=0.0 --design "$DESIGN" \
    --title "dmc-walker-walk: TAWM-Euler against TD-MPC2 at 24000 steps (development, 3 seeds)"
python - "$OUT/sweep.csv" "$RANDOM_ACTIONS" <<'PY'
import sys
sys.path.insert(0, "studies/tools")
from margins import margin_by_rule
from torchrl_tawm import read_csv
margin, baseline, random = margin_by_rule(read_csv(sys.argv[1]), read_csv(sys.argv[2]), 0.05)
print(f"margin by the rule: {margin} (TD-MPC2 {baseline:.4f}, random actions {random:.4f} at 0.05 s)")
PY
