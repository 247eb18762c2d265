#!/bin/bash
# Asks: TAWM-Euler against TD-MPC2 on Meta-World faucet-open, the paper's protocol at 100k steps.
# Issue 27: TAWM-Euler against TD-MPC2 on Meta-World, the paper's headline family. Stated before
# any run; nothing here is tuned (no setting is chosen, so there is no development phase):
# - TAWM-Euler (model tawm-euler, the paper's best on Meta-World) with Δt log-uniform in
#   [1, 50] ms, one draw per episode. Meta-World's episodes are 100 decisions at every Δt, so
#   the per-episode draw already gives log-uniform transitions (no balancing needed). The
#   paper's widening of Δt_max (20 ms until 100k steps, 30 ms until 200k, then 50 ms) is
#   switched off (env.dt_max_schedule=null): at 100k steps it would leave 30 and 50 ms, two of
#   the seven evaluation Δt, outside everything the model was trained on.
# - TD-MPC2 (model baseline: TorchRL's TD-MPC2 at Meta-World's 2.5 ms).
# - Both: preset cpu (the recipe's; the paper trains the 5M model), 100k environment steps and
#   updates (6.7 % of the paper's 1.5M; TD-MPC2's published runs reach 0.9-1.0 success on
#   faucet-open and 0.7-1.0 on box-close by 100k), 1000 random seed steps and the burst of 1000
#   updates (TD-MPC2's), fresh training seeds 100-102.
# - Evaluation: the paper's seven Δt (1, 2.5, 5, 10, 20, 30, 50 ms), 30 episodes per seed and Δt
#   from the test initial states (the paper has 10), TD-MPC2 repeating its actions and planning
#   with adjusted model steps; success (at an episode's last step) and return recorded per
#   episode. Why 30: success is judged with the rate interval (torchrl_tawm.claims, Holm over
#   the 12 claims); at 3 seeds × 10 episodes even 10/10 against 0/10 on every seed gives
#   p = 0.003 against Holm's first step of 0.0021, so no claim could be shown; at 30 episodes
#   that p is 0.0004. Decided before any sweep ran (the first seed was in training).
# One seed per group, its two runs side by side (about 100k / 22 steps/s = 76 min each on a
# shared core, benchmarks/bench_training.py, then the sweeps); each finished seed's sweeps and
# training records (coverage included) land under $OUT/runs and $OUT/coverage before the next
# seed starts (main_job.py's report of the seeds so far is rewritten at $OUT/sweep.md): commit
# them then. A rerun skips the seeds whose records are there (runs/ does not outlive a
# session), and --resume continues a run cut short from its last checkpoint while its folder
# is there (exact, docs/reliability.md).
# When every seed is in, the merged report (the seed-level verdict on success and on return):
#     python studies/tools/merge_sweeps.py $OUT/runs/*.csv --env metaworld --overrides env.task=$TASK \
#         --out $OUT --budgets $OUT/coverage/budgets.csv ...
# (success with the rate interval and env/metaworld.yaml's success margin, docs/results.md).
# Run from the repository root in the README's environment:
#     bash studies/metaworld-faucet-open/sweep/study.sh            (TASK=box-close OUT=... for the other)
set -e
TASK=${TASK:-faucet-open}
OUT=${OUT:-results/metaworld-$TASK}
RUNS=${RUNS:-runs/metaworld-$TASK}
SEEDS=${SEEDS:-100 101 102}
start=$(date +%s)
for seed in $SEEDS; do
    if [ -f "$OUT/runs/baseline-seed$seed.csv" ] && [ -f "$OUT/runs/tawm-euler-seed$seed.csv" ] \
        && [ -f "$OUT/coverage/tawm-euler-seed$seed.csv" ]; then
        echo "seed $seed: committed, skipped"; continue
    fi
    python examples/main_job.py --config-dir studies/config env=metaworld env.task="$TASK" env.dt_max_schedule=null \
        --steps 100000 --variants baseline tawm-euler --seeds "$seed" --episodes 30 \
        --episode-set test --out "$OUT" --runs "$RUNS" --resume --jobs 2
    echo "seed $seed done $(( $(date +%s) - start ))s"
done
