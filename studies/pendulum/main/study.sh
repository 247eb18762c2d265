#!/bin/bash
# Asks: The main job: TAWM-Euler and TD-MPC2 of seed 0 on Pendulum at every default (the README's first command).
# The main job's record (the README's first command): TAWM-Euler and TD-MPC2 of seed 0 on
# Pendulum, every option at its default (8000 environment steps and updates per model, preset
# cpu, 30 episodes per Δt from the dev initial states), written where the job compares itself.
# Run it again whenever the behaviour fingerprints change (tests/test_fingerprints.py), so that
# `python examples/main_job.py` at HEAD makes this record's sweep.csv byte for byte.
# Run from the repository root in the README's environment; runs/ is scratch.
set -e
python examples/main_job.py --out results/pendulum/main --runs runs/pendulum_main
