#!/bin/bash
# Asks: Does training with two collector workers learn as the single collector does?
# Its report (sweep.md) is the records judged again by the evidence protocol: studies/rejudge.sh.
# Issue 16's learning check: TAWM-Euler on Pendulum trained with collector=multi (2 worker
# processes) against the single collector, the same 8000 environment steps (8008 updates against
# 8001: multi's come in batches of 32), seed 0, both evaluated on the same 30 paired episodes
# per Δt. Run from the repository root. The single run is the same configuration as the 3-seed
# study's seed 0 (results/pendulum/dev-seeds), whose run was copied in place of training it again.
set -e
python examples/train.py seed=0 run_dir=runs/scale-out/single threads=1
python examples/train.py seed=0 collector=multi collector.workers=2 \
    model.name=tawm-euler-multi2 run_dir=runs/scale-out/multi2 threads=1
python examples/evaluate.py runs/scale-out/single runs/scale-out/multi2 \
    --out results/pendulum/scale-out-learning --episodes 30 --num-envs 30 --threads 1
