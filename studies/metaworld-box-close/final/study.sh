#!/bin/bash
# Asks: The final test on Meta-World box-close: one TAWM-Euler model against TD-MPC2 at every Δt under three budgets, on 10 fresh seeds and states, at 100k steps.
# The faucet-open final study's procedure on box-close, judged by design.yaml beside this script
# (stated before any of its runs). Run from the repository root:
#     bash studies/metaworld-box-close/final/study.sh [1|2|3|verdict]
TASK=box-close exec bash studies/metaworld-faucet-open/final/study.sh "$@"
