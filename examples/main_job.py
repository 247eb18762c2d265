"""The main job: TAWM against TD-MPC2 when the control rate changes, on one task.

    python examples/main_job.py                     # Pendulum, ~16 minutes on two idle CPU cores
    python examples/main_job.py env=pde-wave        # another task: any env config

1. trains each model (a ``model`` config: by default TAWM-Euler and the TD-MPC2
   baseline) with ``examples/train.py``, side by side, one core each, with the same
   number of environment steps and updates (``total_steps`` of ``config.yaml``);
   on Pendulum TAWM draws Δt uniformly in [0.01, 0.2] s per 10-s episode (the
   ``dt`` choice of ``env/pendulum.yaml``) and the baseline trains at 0.05 s;
2. runs the Δt sweep (the env config's ``eval_dts``) for TAWM and for both baseline
   variants (``repeat`` and ``adjusted``), ``eval_episodes`` episodes per Δt;
3. writes ``sweep.csv``, ``sweep.png``, ``sweep.md`` and ``command.txt`` under ``--out``
   and prints the table and the verdict (:func:`torchrl_tawm.verdict`); ``coverage/``
   beside them holds each run's budgets (steps, updates, episodes, simulated time) and
   its transitions by octave of Δt (``examples/coverage.py``), which the report lists.

Training logs and checkpoints go to ``--runs``; a killed job continues where it
stopped when run again with ``--resume``. Hydra overrides after the options go to
every training run (and choose the task), e.g.

    python examples/main_job.py --variants tawm-euler tawm-rk4 baseline --seeds 0 1 2 \
        --out results/pendulum_seeds --runs runs/pendulum_seeds
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from recipe.config import CONFIG_DIR, compose_config, env_margin, task_name  # noqa: E402
from recipe.coverage import BUDGETS, budgets_note, write_coverage  # noqa: E402
from recipe.envs import train_range  # noqa: E402
from recipe.study import (  # noqa: E402
    describe_budget,
    describe_training,
    finished_sweep,
    has_checkpoints,
    model_variants,
    provenance,
    run_pool,
)

from torchrl_tawm import read_csv  # noqa: E402
from torchrl_tawm.evaluation import BASELINE_VARIANTS  # noqa: E402
from torchrl_tawm.report import write_report  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    variants = model_variants(CONFIG_DIR)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--steps", type=int, default=None, help="environment steps per model (config.yaml's)"
    )
    parser.add_argument(
        "--simulated-time",
        type=float,
        default=None,
        metavar="SECONDS",
        help="instead of --steps: train each run for the steps whose data span SECONDS of "
        "simulated time (its own Δt draws; recipe.coverage.steps_for_simulated_time)",
    )
    parser.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=None,
        help="training seeds (default: 0 with --episode-set dev, config.yaml's test_seeds "
        "with test)",
    )
    parser.add_argument(
        "--episode-set",
        choices=["dev", "test"],
        default="dev",
        help="the sweep's initial states (config.yaml's episode_seeds): dev to choose settings "
        "on, test (held out) for a headline study",
    )
    parser.add_argument(
        "--variants",
        nargs="+",
        default=["tawm-euler", "baseline"],
        choices=variants,
        help="model configs (examples/config/model); a config with reference: true is "
        "swept and reported beside the verdict (role reference), not compared",
    )
    parser.add_argument("--preset", default=None, help="model size (the model config's)")
    parser.add_argument(
        "--episodes", type=int, default=None, help="episodes per model and Δt (eval_episodes)"
    )
    parser.add_argument("--jobs", type=int, default=2, help="processes at a time, one core each")
    parser.add_argument("--out", default=None, help="default: results/<env config>_main")
    parser.add_argument("--runs", default=None, help="default: runs/<env config>_main")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the runs that have checkpoints (killed or finished), start the others; "
        "keep the sweeps that are whole and newer than their run's last checkpoint",
    )
    parser.add_argument("--skip-training", action="store_true", help="evaluate existing runs")
    parser.add_argument(
        "overrides", nargs="*", help="Hydra overrides for train.py, e.g. env=pde-wave"
    )
    args = parser.parse_intermixed_args(argv)  # Hydra overrides may follow the options

    if args.steps is not None and args.simulated_time is not None:
        parser.error("--steps and --simulated-time are two budgets: give one")
    if args.simulated_time is not None and not args.simulated_time > 0:
        parser.error(f"--simulated-time must be positive seconds, got {args.simulated_time}")
    cfg = compose_config(args.overrides)
    if args.seeds is None:
        args.seeds = [0] if args.episode_set == "dev" else [int(s) for s in cfg.test_seeds]
    models = {v: compose_config([*args.overrides, f"model={v}"]) for v in args.variants}
    study = f"{cfg.hydra.runtime.choices.env}_main"
    out = Path(args.out or Path("results") / study)
    runs = Path(args.runs or Path("runs") / study)
    steps = int(cfg.total_steps if args.steps is None else args.steps)
    episodes = int(cfg.eval_episodes if args.episodes is None else args.episodes)
    preset = str(cfg.model.preset if args.preset is None else args.preset)

    run_dirs = {
        f"{variant}-seed{seed}": (variant, runs / f"{variant}-seed{seed}")
        for variant in args.variants
        for seed in args.seeds
    }
    untrained = [str(d) for _, d in run_dirs.values() if not has_checkpoints(d)]
    if args.skip_training and untrained:  # refused before anything under --out is written
        raise FileNotFoundError(
            f"--skip-training evaluates trained runs, but these hold no checkpoints: "
            f"{', '.join(untrained)}. Train them first (drop --skip-training) or pass the "
            f"--runs directory that holds them."
        )
    out.mkdir(parents=True, exist_ok=True)
    command = shlex.join(["python", *sys.argv])
    (out / "command.txt").write_text(command + "\n")
    started = time.perf_counter()
    run_steps: dict[str, list[str]] = {}
    if args.simulated_time is not None and not args.skip_training:
        from recipe.coverage import steps_for_simulated_time

        for name, (variant, _) in run_dirs.items():
            run_cfg = compose_config(
                [*args.overrides, f"model={variant}", f"seed={name.rsplit('seed', 1)[1]}"]
            )
            n = steps_for_simulated_time(run_cfg, args.simulated_time)
            run_steps[name] = [f"total_steps={n}"]
            print(f"[{name}] {n} steps span {args.simulated_time:g} s of simulated time")
    elif args.steps is not None:
        run_steps = {name: [f"total_steps={args.steps}"] for name in run_dirs}
    if not args.skip_training:
        commands = {
            name: [
                sys.executable,
                str(HERE / "train.py"),
                f"model={variant}",
                f"model.name={variant}",
                f"seed={name.rsplit('seed', 1)[1]}",
                f"run_dir={run_dir}",
                *run_steps.get(name, []),
                "threads=1",
                *([] if args.preset is None else [f"model.preset={args.preset}"]),
                *(["resume=true"] if args.resume and has_checkpoints(run_dir) else []),
                *args.overrides,
            ]
            for name, (variant, run_dir) in run_dirs.items()
        }
        run_pool(commands, runs / "logs", args.jobs)
        print(f"training done in {time.perf_counter() - started:.0f} s", flush=True)
    # Both budgets of every run, and its data by Δt, beside the sweep (docs/results.md).
    coverage = out / "coverage"
    try:
        write_coverage([run_dir for _, run_dir in run_dirs.values()], coverage)
        budgets = budgets_note(
            coverage / BUDGETS, runs={Path(d).name for _, d in run_dirs.values()}
        )
    except ValueError as err:  # a run kept no replay buffer: its data cannot be counted
        print(f"coverage not written: {err}", flush=True)
        budgets = ""

    # One sweep per run; a baseline's sweeps both variants and runs the Δt at or below its
    # training Δt once for both, where they are the same policy. Baselines first: they take
    # longest (the adjusted variant plans with more model steps), so the pool keeps both
    # cores busy to the end.
    sweeps = []
    for name, (variant, run_dir) in run_dirs.items():
        fixed_dt = not models[variant].model.time_aware
        sweeps.append((name, variant, run_dir, fixed_dt))
    sweeps.sort(key=lambda job: not job[3])
    eval_dts = [float(dt) for dt in cfg.env.eval_dts]
    kept = {
        name
        for name, _, run_dir, fixed_dt in sweeps
        if args.resume
        and finished_sweep(
            out / "runs" / f"{name}.csv",
            run_dir,
            eval_dts,
            episodes,
            len(BASELINE_VARIANTS) if fixed_dt else 1,
        )
    }
    for name in sorted(kept):
        print(f"[sweep-{name}] kept: {out / 'runs' / name}.csv is whole and newer than the run")
    sweep_commands = {
        f"sweep-{name}": [
            sys.executable,
            str(HERE / "evaluate.py"),
            str(run_dir),
            "--out",
            str(out / "runs"),
            "--episodes",
            str(episodes),
            "--num-envs",
            str(episodes),
            "--name",
            name,
            "--threads",
            "1",
            "--episode-set",
            args.episode_set,
            *(["--baseline-variants", *BASELINE_VARIANTS] if fixed_dt else []),
        ]  # fmt: skip
        for name, _, run_dir, fixed_dt in sweeps
        if name not in kept
    }
    run_pool(sweep_commands, runs / "logs", args.jobs)

    rows = []
    for name, _, _, _ in sweeps:
        rows += read_csv(out / "runs" / f"{name}.csv")
    elapsed = time.perf_counter() - started
    notes = (
        provenance(cfg.hydra.runtime.choices.env, wall_time=elapsed)
        + (
            f" Each run trained for the environment steps (and updates) whose data span "
            f"{args.simulated_time:g} s of simulated time (coverage/budgets.csv has each run's),"
            if args.simulated_time is not None
            else f" {steps} environment steps and updates per model,"
        )
        + f" preset `{preset}`, seeds "
        f"{args.seeds}, {episodes} episodes per seed and Δt from the {args.episode_set} "
        f"initial states; time-averaged reward, mean ± "
        f"95% CI (n episodes). "
        + describe_training(models, float(cfg.env.default_dt), train_range(cfg))
        + ("" if args.simulated_time is not None else describe_budget(cfg.env, steps))
        + f" Margin of the claims at and below the training Δt: {env_margin(cfg.env):g}."
        + budgets
    )
    write_report(
        rows,
        out,
        title=f"{task_name(cfg.env)} Δt sweep",
        train_dt=float(cfg.env.default_dt),
        train_range=train_range(cfg),
        command=command,
        notes=notes,
        margin=env_margin(cfg.env),
    )
    print(f"wrote {out}/sweep.csv, sweep.png, sweep.md in {elapsed:.0f} s")


if __name__ == "__main__":
    main()
