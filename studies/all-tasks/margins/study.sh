#!/bin/bash
# Asks: Each task's margin δ for "not below", by one rule: 2 % of what the baseline gains over random actions (dev set).
# The margin δ of each task's "not below" claims (docs/results.md, "How a claim is judged"), by
# one rule for every task: 2 % of what the fixed-Δt baseline gains over random actions at its
# training Δt, both measured on the development set (seeds 0-2 and the dev initial states, the
# same ones its settings were chosen on), stated in the env config before a test study runs
# (studies/tools/margins.py, margin_by_rule; tests/test_results.py checks each config against these records).
# Pendulum's and cartpole's were stated at commit 9038221, before their test studies ran; the PDE
# tasks' after their (development) studies, which they judge again (studies/rejudge.sh).
# 10 random-action episodes each; the baselines' rows are those of the tasks' 3-seed studies.
set -e
python studies/tools/reference_sweep.py --policy random --dts 0.05 --episodes 10 \
    --out results/all-tasks/margins --name pendulum-random-action
python studies/tools/reference_sweep.py env=dmc-cartpole-swingup --policy random --dts 0.02 \
    --episodes 10 --out results/all-tasks/margins --name dmc-cartpole-swingup-random-action
for task in wave:0.1 allen-cahn:0.01 burgers:0.05; do
    python studies/tools/reference_sweep.py env=pde-${task%:*} --policy random --dts ${task#*:} \
        --episodes 10 --out results/all-tasks/margins --name pde-${task%:*}-random-action
done
# Meta-World (issue 27), judged on success: no TD-MPC2 of ours is trained on the development
# seeds, so the baseline's side of the rule is TD-MPC2's published success at the studies'
# 100k steps (metaworld-tdmpc2-published.csv, its seeds 1-3) and the random side is measured
# here; env/metaworld.yaml's success_margins. Return on Meta-World has no published baseline
# and keeps margin 0 (env margin null). Stated before the first Meta-World sweep.
for task in faucet-open box-close; do
    python studies/tools/reference_sweep.py env=metaworld env.task=$task --policy random --dts 0.0025 \
        --episodes 10 --out results/all-tasks/margins --name metaworld-$task-random-action
done
