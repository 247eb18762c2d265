#!/bin/bash
# Issue 27 on box-close: the faucet-open study's design and settings, on this task (its
# comments say what they are and why). Run from the repository root:
#     bash results/metaworld-box-close/study.sh
TASK=box-close OUT=${OUT:-results/metaworld-box-close} RUNS=${RUNS:-runs/metaworld-box-close} \
    exec bash results/metaworld-faucet-open/study.sh
