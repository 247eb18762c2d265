#!/bin/bash
# Asks: TAWM-Euler against TD-MPC2 on cartpole-swingup, development seeds (before the protocol; judged again).
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh.
# The first DMC cartpole-swingup study (issue 15), as run at commit 5bf53b0's parent on the
# development seeds and initial states: TAWM-Euler (Δt log-uniform per episode in [0.01, 0.16] s)
# against TD-MPC2 at 0.02 s, 8000 steps and updates each, 10 episodes per seed and Δt (1800 s).
# Run from the repository root in the README's environment. The headline study is
# results/dmc-cartpole-swingup/test.
# dt=loguniform: the paper's per-episode draw, the env config's default when this ran (it now
# draws balanced episodes, results/dmc-cartpole-swingup/coverage).
set -e
python examples/main_job.py --config-dir studies/config env=dmc-cartpole-swingup dt=loguniform --seeds 0 1 2 --episodes 10 \
    --out results/dmc-cartpole-swingup/dev-seeds --runs runs/dmc-cartpole-swingup --resume
