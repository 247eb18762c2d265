#!/bin/bash
# Asks: What each Δt draw puts in the training data, across the studies that recorded it.
# Issue 26: what each Δt draw puts in the training data, across the studies that recorded it
# (their coverage/ folders). Nothing trains here: the table is read from the records. Rerun it
# when a study's coverage lands. Run from the repository root in the README's environment.
set -e
python studies/tools/coverage_summary.py \
    "Pendulum, uniform per episode (default)=results/pendulum/test/coverage:tawm-euler" \
    "Pendulum, uniform per decision=results/pendulum/coverage/dev/coverage:tawm-euler-uniform-per-step" \
    "cartpole-swingup, log-uniform per episode (paper)=results/dmc-cartpole-swingup/test/coverage:tawm-euler" \
    "cartpole-swingup, balanced per episode (default)=results/dmc-cartpole-swingup/coverage/test/coverage:tawm-euler-loguniform-balanced" \
    "cartpole-swingup, log-uniform per decision=results/dmc-cartpole-swingup/coverage/dev/coverage:tawm-euler-loguniform-per-step" \
    "cartpole-swingup, balanced 1-s segments=results/dmc-cartpole-swingup/coverage/dev/coverage:tawm-euler-loguniform-segments" \
    "cartpole-swingup, balanced at TD-MPC2's 160 s=results/dmc-cartpole-swingup/coverage/equal-time/coverage:tawm-euler-time-matched" \
    "cartpole-swingup, log-uniform per episode at TD-MPC2's 160 s=results/dmc-cartpole-swingup/coverage/equal-time/coverage:tawm-euler-loguniform-time-matched" \
    "Meta-World faucet-open, log-uniform per episode (paper)=results/metaworld-faucet-open/sweep/coverage:tawm-euler" \
    "Meta-World box-close, log-uniform per episode (paper)=results/metaworld-box-close/sweep/coverage:tawm-euler" \
    "Wave, log-uniform per episode (paper)=results/pde-wave/coverage/test/coverage:tawm-euler" \
    "Wave, balanced per episode=results/pde-wave/coverage/dev/coverage:tawm-euler-loguniform-balanced" \
    "Wave, log-uniform per decision=results/pde-wave/coverage/dev/coverage:tawm-euler-loguniform-per-step" \
    "Wave, balanced 1-s segments (default)=results/pde-wave/coverage/test/coverage:tawm-euler-loguniform-segments" \
    --out results/all-tasks/coverage-summary
