#!/bin/bash
# The studies made before the evidence protocol (docs/results.md, "How a claim is judged"),
# judged again from their committed records by today's verdict: the training seed as the unit,
# each env config's margin, roles from the records' role column, identical baseline variants as
# one claim, Holm over each report's claims. No model is trained or evaluated again. Every one of
# these studies trained seeds 0-2 (the development seeds) and was evaluated on the development
# initial states, where its settings were chosen: they speak for development, not for test.
# --commit names the commit that committed each study's records (its code is that commit's
# parent or older, as its study.sh says); --wall-time is the study's own, where it was recorded.
# Run from the repository root. As it ran (commit cc7f087 and after): since then the per-run CSVs
# it merges were dropped once each report's sweep.csv held them (git show d1ac208:<old path>
# brings them back; results/README.md maps the old paths), and results/pendulum/main was made
# again at a later commit, so its first line and the step-lengths merge now read other rows.
set -e
merge=studies/tools/merge_sweeps.py
python $merge results/pendulum/main/sweep.csv --out results/pendulum/main --commit cc7f087 \
    --wall-time 132 --title "Pendulum-v1 Δt sweep" \
    --notes "The main job (python examples/main_job.py --config-dir studies/config --skip-training --resume on the runs of seed 0 of results/pendulum/dev-seeds): 8000 environment steps and updates per model, preset cpu, seed 0, 30 episodes per Δt from the dev initial states; tawm-euler trained with Δt ~ uniform per episode in [0.01, 0.2] s, planning with model steps of at least 0.1 s (plan_dt); baseline at 0.05 s. Wall time of the sweep alone."
python $merge results/pendulum/dev-seeds/sweep.csv --out results/pendulum/dev-seeds --commit cc7f087 \
    --wall-time 707 --title "Pendulum-v1 Δt sweep (3 seeds)"
python $merge results/dmc-cartpole-swingup/dev-seeds/sweep.csv --env dmc-cartpole-swingup \
    --out results/dmc-cartpole-swingup/dev-seeds --commit 5bf53b0 --wall-time 1800 \
    --title "dmc-cartpole-swingup Δt sweep (3 seeds)" \
    --notes "8000 environment steps and updates per model, preset cpu, seeds 0-2, 10 episodes per seed and Δt from the dev initial states; tawm-euler trained with Δt ~ loguniform per episode in [0.01, 0.16] s; baseline at 0.02 s. Budget: 0.20% of the 4,000,000 steps of TD-MPC2 on DMC."
python $merge results/pde-allen-cahn/dev-seeds/runs/*.csv --env pde-allen-cahn --out results/pde-allen-cahn/dev-seeds \
    --reference zero-action --commit b536454 --title "PDE Allen-Cahn Δt sweep (3 seeds)"
python $merge results/pde-burgers/dev-seeds/runs/*.csv --env pde-burgers --out results/pde-burgers/dev-seeds \
    --reference zero-action --commit e479476 --wall-time 6520 --title "PDE Burgers Δt sweep (3 seeds)"
python $merge results/pde-wave/dev-seeds/runs/*.csv --env pde-wave --out results/pde-wave/dev-seeds \
    --reference zero-action --commit 7f703a0 --title "PDE Wave Δt sweep (3 seeds)"
python $merge results/pendulum/dev-seeds/sweep.csv results/pendulum/dt-min-ablation/runs/*.csv \
    --out results/pendulum/dt-min-ablation --reference tawm-euler --commit c567fcc \
    --title "Pendulum-v1: TAWM trained on Δt in [0.05, 0.2] s (3 seeds)"
python $merge results/pendulum/dev-seeds/sweep.csv results/pendulum/plan-dt-ablation/runs/*.csv \
    --out results/pendulum/plan-dt-ablation --reference tawm-euler --commit 56989c3 \
    --title "Pendulum-v1: TAWM-Euler trained and evaluated with or without plan_dt (3 seeds)"
python $merge results/pendulum/dev-seeds/sweep.csv results/pendulum/plan-dt-reach-ablation/runs/*-seed?.csv \
    --out results/pendulum/plan-dt-reach-ablation --reference tawm-euler --commit cc7f087 \
    --wall-time 1932 \
    --title "Pendulum-v1: TAWM-Euler planning with model steps of at least 0.1 s or 0.05 s (3 seeds)"
python $merge results/pendulum/main/sweep.csv results/pendulum/plan-dt-reach-ablation/step-lengths/runs/*.csv \
    --out results/pendulum/plan-dt-reach-ablation/step-lengths --reference tawm-euler-plan-dt0.05 \
    --commit cc7f087 --title "Pendulum-v1, seed 0: TAWM-Euler trained with 0.05-s plan steps, evaluated with others"
python $merge results/pendulum/scale-out-learning/sweep.csv --out results/pendulum/scale-out-learning \
    --reference tawm-euler --commit e6a4d32 --title "Pendulum-v1 Δt sweep" \
    --notes "Both trained 8000 environment steps from seed 0 and evaluated on the same 30 dev initial states per Δt (study.sh)."
