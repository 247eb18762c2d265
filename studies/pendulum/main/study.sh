#!/bin/bash
# Asks: The main job: TAWM-Euler and TD-MPC2 of seed 0 on Pendulum at every default (the README's first command).
# The main job's record: the README's first command exactly (every option at its default: 8000
# environment steps and updates per model, preset cpu, seed 0, 30 episodes per Δt from the dev
# initial states), run in a fresh clone, its report copied here. Make it again whenever the
# behaviour fingerprints change (tests/test_fingerprints.py), so that `python examples/main_job.py`
# at HEAD makes this record's sweep.csv byte for byte (the job says whether it did).
# Run from the repository root in the README's environment; runs/ is scratch.
set -e
python examples/main_job.py
rm -rf results/pendulum/main && mkdir -p results/pendulum/main
cp -r runs/pendulum_main/report/{sweep.csv,sweep.md,sweep.png,coverage} results/pendulum/main/
