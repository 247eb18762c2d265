#!/bin/bash
# Asks: On DMC walker-walk at 8000 steps, does TAWM-Euler keep TD-MPC2's return at and below 0.05 s and beat it above, and what margin does the rule give the final study (development)?
# The design is design.yaml beside this script (arms, seeds, budgets, the one family of 8 claims),
# committed before any of its runs. On the development seeds 0-2 and initial states: it measures
# walker-walk's margin (2 % of what TD-MPC2 gains over random actions at 0.05 s, the rule of
# studies/tools/margins.py) and its cost per seed, for the final design. One session on the
# 2-core machine (runs/ does not outlive it): each arm's three seeds in one process, the two side
# by side, then their sweeps; a 300-step probe of TD-MPC2 trained at about 13 steps/s on a
# loaded core, so the whole is planned at about 70 min.
# Run from the repository root in the README's environment with the dmc extra.
set -euo pipefail
OUT=${OUT:-results/dmc-walker-walk/dev-seeds}
RUNS=${RUNS:-runs/dmc-walker-walk_dev}
DESIGN=studies/dmc-walker-walk/dev-seeds/design.yaml
python studies/tools/design.py "$DESIGN"
start=$(date +%s)
python examples/main_job.py --config-dir studies/config env=dmc-walker-walk \
    --variants tawm-euler baseline --batch-seeds --seeds 0 1 2 --episodes 10 --episode-set dev \
    --jobs 2 --resume --out "$OUT/sweep" --runs "$RUNS"
echo "trained and swept $(( $(date +%s) - start ))s"
python studies/tools/reference_sweep.py env=dmc-walker-walk --policy random --dts 0.05 \
    --episodes 10 --out results/all-tasks/margins --name dmc-walker-walk-random-action
python studies/tools/merge_sweeps.py "$OUT/sweep/sweep.csv" --out "$OUT" --wall-time $(( $(date +%s) - start )) --env dmc-walker-walk \
    --design "$DESIGN" --title "dmc-walker-walk: TAWM-Euler against TD-MPC2 (development, 3 seeds)"
python - "$OUT/sweep.csv" results/all-tasks/margins/dmc-walker-walk-random-action.csv <<'PY'
import sys
sys.path.insert(0, "studies/tools")
from margins import margin_by_rule
from torchrl_tawm import read_csv
margin, baseline, random = margin_by_rule(read_csv(sys.argv[1]), read_csv(sys.argv[2]), 0.05)
print(f"margin by the rule: {margin} (TD-MPC2 {baseline:.4f}, random actions {random:.4f} at 0.05 s)")
PY
