#!/bin/bash
# Why planning with a latency the model was not trained on hurts (issue 28): how well each trained
# model of the Pendulum timing study predicts an interval whose command arrived late, taken as one
# step of Δt with the new action (what a planner without latency assumes) or as the latency
# planner's two phases (the action in force for ℓ, the new one for Δt − ℓ), scored by the run's own
# consistency and reward losses on data collected with late commands (studies/tools/latency_model_error.py).
# The runs are the study's own (bash studies/pendulum/timing/study.sh trains them under runs/; their
# sweeps are the committed ones), seeds 100-103 of TAWM-Euler as trained today and of the
# timing-trained model (seed 104's runs were trained in another clone, not kept). As run: from main
# with the study's run folder linked at runs/timing-pendulum, in 1871 s on two cores shared with
# another study, with studies/tools/latency_model_error.py as committed at 16e4fa3 (a74c74b after it
# only lets a single environment's rollout through, which this run does not use); the report
# names the commit that was HEAD when it was written. Run from the repository root in the
# README's environment.
set -e
R=${RUNS:-runs/timing-pendulum}
python studies/tools/latency_model_error.py \
    $R/tawm-euler-seed100 $R/tawm-euler-seed101 $R/tawm-euler-seed102 $R/tawm-euler-seed103 \
    $R/tawm-euler-timing-seed100 $R/tawm-euler-timing-seed101 $R/tawm-euler-timing-seed102 \
    $R/tawm-euler-timing-seed103 --out results/pendulum/timing/model-error --episodes 4
