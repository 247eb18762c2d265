#!/bin/bash
# Asks: TAWM against TD-MPC2 on Wave, development seeds (before the protocol; judged again).
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh.
# The Wave study (issues 14 and 18), run from the repository root in the environment of the
# README's commands. 8000 steps and updates per model, 3 seeds, 10 episodes per seed and Δt.
# dt=loguniform: the paper's per-episode draw, Wave's default when this ran (it now redraws Δt
# every 1 s of simulated time, balanced: results/pde-wave/coverage, docs/decisions.md).
set -e
# 1. TAWM-Euler and TD-MPC2 (issue 14; 3121 s on the two shared cores)
python examples/main_job.py --config-dir studies/config env=pde-wave dt=loguniform --seeds 0 1 2 --episodes 10 --out results/pde-wave/dev-seeds \
    --runs runs/pde-wave --resume
# 2. TAWM-RK4 (issue 18), the paper's integrator on the PDEs; --resume keeps the runs and the
#    whole sweeps of step 1 (1159 s for the RK4 sweeps after the RK4 runs had trained)
python examples/main_job.py --config-dir studies/config env=pde-wave dt=loguniform --variants tawm-euler tawm-rk4 baseline --seeds 0 1 2 \
    --episodes 10 --out results/pde-wave/dev-seeds --runs runs/pde-wave --resume --jobs 1
# 3. the zero-action reference on the same episodes
python studies/tools/reference_sweep.py env=pde-wave --out results/pde-wave/dev-seeds/runs --episodes 10
# 4. one report of all four (the reference left out of the verdict)
python studies/tools/merge_sweeps.py results/pde-wave/dev-seeds/runs/*.csv --env pde-wave \
    --out results/pde-wave/dev-seeds --reference zero-action --title "PDE Wave Δt sweep (3 seeds)"
