#!/bin/bash
# Asks: What open-loop actions of known size cost on the PDE tasks.
# What open-loop actions of known size cost on the PDE tasks (issue 26, "why nothing beats doing
# nothing"; docs/pde.md). As run: from a clone at a2e6b8f, on two cores shared with a training
# study, stopped after about 30 minutes with every Wave cell and the Burgers cells up to 0.5 s in
# action_scale.csv (each cell is appended as it finishes; a rerun measures only the missing
# ones). The report and plot were then written for Wave alone. The cells left (Burgers from 0.5 s
# on, every Allen-Cahn cell) were measured later from a clone at 3926258, at the lowest priority
# beside a study (6463 s), with
#     python studies/tools/pde_action_scale.py --out results/pde/action-scale --tasks pde-burgers pde-allen-cahn
# and the report and plot of every task written from the whole CSV at 9c8efec (0 s: nothing left).
# The whole measurement, every task:
set -e
python studies/tools/pde_action_scale.py --out results/pde/action-scale
