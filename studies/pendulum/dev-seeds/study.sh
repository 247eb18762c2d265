#!/bin/bash
# Asks: TAWM-Euler against TD-MPC2 on Pendulum at the defaults, development seeds 0-2, where the settings were chosen.
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh.
# The Pendulum study at the current defaults (since issue 13's second change TAWM plans with model
# steps of at least 0.1 s, env/pendulum.yaml's plan_dt): 3 seeds of TAWM-Euler and TD-MPC2, 8000
# steps and updates per model, 10 episodes per seed and Δt. Run from the repository root in the
# environment of the README's commands. The main job (results/pendulum/main) evaluates this
# study's seed-0 runs: the same configuration and seed, so the same weights.
# As run for issue 13's second change: TD-MPC2's runs and sweeps were those of the
# study before (commit 766fb3d, whose baseline is trained and swept by the same code; --resume
# kept them, sweep CSVs included), TAWM's were trained and swept anew.
set -e
start=$(date +%s)
python examples/main_job.py --config-dir studies/config --variants tawm-euler baseline --seeds 0 1 2 --episodes 10 \
    --out results/pendulum/dev-seeds --runs runs/pendulum_seeds --resume
python studies/tools/merge_sweeps.py results/pendulum/dev-seeds/sweep.csv --out results/pendulum/dev-seeds \
    --title "Pendulum-v1 Δt sweep (3 seeds)"
# The main job on seed 0 (30 episodes per Δt); --resume keeps a run's sweep that is whole and
# newer than the run (as run: TD-MPC2's 30-episode sweep of commit 766fb3d)
mkdir -p runs/pendulum_main
cp -rp runs/pendulum_seeds/tawm-euler-seed0 runs/pendulum_seeds/baseline-seed0 runs/pendulum_main/
python examples/main_job.py --config-dir studies/config --skip-training --resume
echo "done $(( $(date +%s) - start ))s"
