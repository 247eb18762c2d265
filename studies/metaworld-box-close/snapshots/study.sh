#!/bin/bash
# Asks: How far one snapshot of weights (the checkpoint before the last) moves box-close's figures.
# Development by the ledger (studies/test-sets.yaml): it reuses the test set metaworld-box-close-100-102,
# which metaworld-box-close/sweep spent first; it is no test (labelled so after it ran, issue 43).
# Box-close's snapshot analysis: faucet-open's design (studies/metaworld-faucet-open/snapshots/
# study.sh), stated for box-close before any of its sweeps ran, run with TASK=box-close.
# From the repository root, on the machine that trained the runs:
#     RUNS=runs/metaworld-box-close bash studies/metaworld-box-close/snapshots/study.sh
set -e
TASK=box-close exec bash "$(dirname "$0")/../../metaworld-faucet-open/snapshots/study.sh" "$@"
