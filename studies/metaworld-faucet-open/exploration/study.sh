#!/bin/bash
# Asks: Does faucet-open's TAWM seed 100 succeed with training's exploration noise where it fails without?
# Probe (results/metaworld-faucet-open/exploration/README.md says why): the faucet-open study's
# TAWM-Euler seed 100, its checkpoint at 100k steps, swept at the study's first two Δt on the
# same test initial states, acting with the planner's exploration noise as in training.
# Needs the study's run folder (runs/ is not in the repository). From the repository root:
set -e
RUNS=${RUNS:-runs/metaworld-faucet-open}
python examples/evaluate.py "$RUNS/tawm-euler-seed100" \
    --out results/metaworld-faucet-open/exploration --dts 0.001 0.0025 --episodes 30 \
    --num-envs 30 --name tawm-euler-seed100 --threads 1 --episode-set test --exploration random
