#!/bin/bash
# Asks: TAWM-Euler against TD-MPC2 on Meta-World box-close, the paper's protocol at 100k steps.
# Issue 27 on box-close: the faucet-open study's design and settings, on this task (its
# comments say what they are and why). Stated before any box-close sweep ran: beside the verdict
# on the last checkpoints, each run is swept again at the checkpoint before its last, both
# models (studies/metaworld-faucet-open/sweep/snapshots.sh, TASK=box-close), as a secondary analysis
# of how far one snapshot moves the figures. Run from the repository root:
#     bash studies/metaworld-box-close/sweep/study.sh
TASK=box-close OUT=${OUT:-results/metaworld-box-close/sweep} RUNS=${RUNS:-runs/metaworld-box-close} \
    exec bash studies/metaworld-faucet-open/sweep/study.sh
