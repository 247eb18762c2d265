"""The main job: TAWM against TD-MPC2 when the control rate changes, on one task.

    python examples/main_job.py                     # Pendulum, ~8 minutes on two idle CPU cores
    python examples/main_job.py env=pde-wave        # another task: any env config

1. trains each model (a ``model`` config: by default TAWM-Euler and the TD-MPC2
   baseline) with ``examples/train.py``, side by side, one core each, with the same
   number of environment steps and updates (``total_steps`` of ``config.yaml``);
   on Pendulum TAWM draws Δt uniformly in [0.01, 0.2] s per 10-s episode (the
   ``dt`` choice of ``env/pendulum.yaml``) and the baseline trains at 0.05 s;
2. runs the Δt sweep (the env config's ``eval_dts``) for TAWM and for both baseline
   variants (``repeat`` and ``adjusted``), ``eval_episodes`` episodes per Δt;
3. writes ``sweep.csv``, ``sweep.png`` and ``sweep.md`` (its command, commit and wall time
   first) under ``--out`` (default ``runs/<env config>_main/report``, scratch that git ignores)
   and prints the table and the verdict (:func:`torchrl_tawm.verdict`); ``coverage/``
   beside them holds each run's budgets (steps, updates, episodes, simulated time) and
   its transitions by octave of Δt, which the report lists; ``history.csv`` gains a row for
   each invocation that swept a run (its commit, wall time, runs and command), and
   a report that kept records of earlier invocations (``--resume``) says which made which;
4. run with every option at its default, compares its ``sweep.csv`` with the committed record
   ``results/<env config>/main/sweep.csv`` where there is one, and says whether it made the
   same bytes (two runs of one commit do; a change of behaviour shows here first).

Training logs and checkpoints go to ``--runs``; a killed job continues where it
stopped when run again with ``--resume``, and a run whose whole sweep and coverage are
on record under ``--out`` but which left no checkpoint under ``--runs`` (a fresh clone of
a study's results) is kept as it is. Hydra overrides after the options go to
every training run (and choose the task), e.g.

    python examples/main_job.py --variants tawm-euler tawm-rk4 baseline --seeds 0 1 2 \
        --out runs/pendulum-seeds/report --runs runs/pendulum-seeds
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
#: the committed records: ``results/<env config>/main/`` is what this job makes by default
RECORDS = HERE.parent / "results"

from omegaconf import DictConfig  # noqa: E402
from recipe.config import (  # noqa: E402
    STATES,
    compose_config,
    config_dir_override,
    config_dirs,
    env_margin,
    env_rate_margins,
    episode_sets,
    task_name,
)
from recipe.coverage import BUDGETS, budgets_note, write_coverage  # noqa: E402
from recipe.envs import train_range  # noqa: E402
from recipe.study import (  # noqa: E402
    command_line,
    committed_run,
    describe_budget,
    describe_environment,
    describe_history,
    describe_training,
    finished_sweep,
    has_checkpoints,
    model_variants,
    provenance,
    record_history,
    run_pool,
)

from torchrl_tawm import read_csv  # noqa: E402
from torchrl_tawm.evaluation import BASELINE_VARIANTS  # noqa: E402
from torchrl_tawm.report import write_report  # noqa: E402


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line: the options, then Hydra overrides for every training run."""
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
        help="training seeds (default: 0 with --episode-set dev, else config.yaml's "
        "<set>_seeds: test_seeds with test, final_seeds with final, ...)",
    )
    parser.add_argument(
        "--episode-set",
        choices=episode_sets(),
        default="dev",
        help="the sweep's initial states (config.yaml's episode_seeds): dev to choose settings "
        "on, test (held out) for a headline study, final for the final test "
        "(studies/test-sets.yaml)",
    )
    parser.add_argument(
        "--states",
        choices=list(STATES),
        default="shared",
        help="the sweep's initial states: shared by every training seed, or per-seed (each "
        "seed's own; TAWM's and the baseline's of one seed stay paired)",
    )
    parser.add_argument(
        "--variants",
        nargs="+",
        default=["tawm-euler", "baseline"],
        help="model configs (examples/config/model, and those of --config-dir); a config with "
        "reference: true is swept and reported beside the verdict (role reference), not compared",
    )
    parser.add_argument(
        "--config-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="another folder of configs (e.g. a lab's study arms under DIR/model), searched "
        "after examples/config; passed to every run as Hydra's search path",
    )
    parser.add_argument("--preset", default=None, help="model size (the model config's)")
    parser.add_argument(
        "--episodes", type=int, default=None, help="episodes per model and Δt (eval_episodes)"
    )
    parser.add_argument("--jobs", type=int, default=2, help="processes at a time, one core each")
    parser.add_argument(
        "--equal-updates",
        action="store_true",
        help="with --simulated-time: each run also makes the updates of a run of config.yaml's "
        "total_steps (updates_per_step raised or lowered to spread them over its own steps): "
        "equal simulated time with equal updates",
    )
    parser.add_argument(
        "--batch-seeds",
        action="store_true",
        help="train each variant's seeds in one process (train.py seeds=[...]: one stacked "
        "update for all, each seed on its own random stream; docs/batched-seeds.md); not with "
        "--simulated-time, whose seeds train for different step counts",
    )
    parser.add_argument(
        "--out", default=None, help="the records' folder (default: runs/<env config>_main/report)"
    )
    parser.add_argument("--runs", default=None, help="default: runs/<env config>_main")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the runs that have checkpoints (killed or finished), start the others; "
        "keep the sweeps that are whole and newer than their run's last checkpoint, and the "
        "runs with no checkpoint whose whole sweep and coverage are under --out",
    )
    parser.add_argument("--skip-training", action="store_true", help="evaluate existing runs")
    parser.add_argument(
        "overrides", nargs="*", help="Hydra overrides for train.py, e.g. env=pde-wave"
    )
    args = parser.parse_intermixed_args(argv)  # Hydra overrides may follow the options
    if args.config_dir:
        missing = [d for d in args.config_dir if not Path(d).is_dir()]
        if missing:
            parser.error(f"--config-dir {missing[0]!r} is not a folder")
        args.overrides = [config_dir_override(*args.config_dir), *args.overrides]
    variants = model_variants(config_dirs(args.overrides))
    unknown = [v for v in args.variants if v not in variants]
    if unknown:
        parser.error(
            f"--variants {unknown[0]!r} is no model config; the configs found: {variants} "
            "(a study's arms: pass their folder with --config-dir)"
        )
    if args.steps is not None and args.simulated_time is not None:
        parser.error("--steps and --simulated-time are two budgets: give one")
    if args.simulated_time is not None and not args.simulated_time > 0:
        parser.error(f"--simulated-time must be positive seconds, got {args.simulated_time}")
    if args.equal_updates and args.simulated_time is None:
        parser.error("--equal-updates spreads a step budget's updates over a --simulated-time one")
    if args.batch_seeds and args.simulated_time is not None:
        parser.error(
            "--batch-seeds trains a variant's seeds in lockstep, and --simulated-time gives each "
            "seed its own step count: drop one of them"
        )
    return args


@dataclass
class Study:
    """What the options resolve to: the task, the models, the runs and where the records go."""

    args: argparse.Namespace
    cfg: DictConfig
    models: dict[str, DictConfig]
    out: Path
    runs: Path
    steps: int
    episodes: int
    preset: str
    #: ``{"<variant>-seed<seed>": (variant, run directory)}``
    run_dirs: dict[str, tuple[str, Path]] = field(default_factory=dict)
    #: runs kept as on record under ``out`` (``--resume``): neither trained nor swept
    committed: set[str] = field(default_factory=set)
    #: runs this invocation swept (each after its training): the records it made
    swept: set[str] = field(default_factory=set)
    command: str = ""

    def sweep_models(self, variant: str) -> int:
        """How many models a run's sweep holds: the baseline's variants, or the one model."""
        return 1 if self.models[variant].model.time_aware else len(BASELINE_VARIANTS)


def plan(args: argparse.Namespace) -> Study:
    """Resolve the options; refuse ``--skip-training`` without trained runs before writing."""
    cfg = compose_config(args.overrides)
    if args.seeds is None:
        # a held-out set's training seeds are config.yaml's <set>_seeds
        default = [0] if args.episode_set == "dev" else cfg.get(f"{args.episode_set}_seeds")
        if default is None:
            raise SystemExit(
                f"--episode-set {args.episode_set} names no training seeds (config.yaml has no "
                f"{args.episode_set}_seeds): give --seeds."
            )
        args.seeds = [int(s) for s in default]
    name = f"{cfg.hydra.runtime.choices.env}_main"
    runs = Path(args.runs or Path("runs") / name)
    study = Study(
        args=args,
        cfg=cfg,
        models={v: compose_config([*args.overrides, f"model={v}"]) for v in args.variants},
        out=Path(args.out or runs / "report"),
        runs=runs,
        steps=int(cfg.total_steps if args.steps is None else args.steps),
        episodes=int(cfg.eval_episodes if args.episodes is None else args.episodes),
        preset=str(cfg.model.preset if args.preset is None else args.preset),
        run_dirs={
            f"{variant}-seed{seed}": (variant, runs / f"{variant}-seed{seed}")
            for variant in args.variants
            for seed in args.seeds
        },
    )
    if args.resume:
        eval_dts = [float(dt) for dt in cfg.env.eval_dts]
        study.committed = {
            name
            for name, (variant, run_dir) in study.run_dirs.items()
            if committed_run(
                study.out,
                name,
                run_dir,
                eval_dts,
                study.episodes,
                study.sweep_models(variant),
                steps=None if args.simulated_time is not None else study.steps,
            )
        }
    untrained = [
        str(d)
        for name, (_, d) in study.run_dirs.items()
        if name not in study.committed and not has_checkpoints(d)
    ]
    if args.skip_training and untrained:
        raise FileNotFoundError(
            f"--skip-training evaluates trained runs, but these hold no checkpoints: "
            f"{', '.join(untrained)}. Train them first (drop --skip-training) or pass the "
            f"--runs directory that holds them."
        )
    return study


def train(study: Study) -> None:
    """Train every run with ``train.py``, ``--jobs`` at a time (each continued under ``--resume``)."""
    args = study.args
    for name in sorted(study.committed):
        print(f"[{name}] kept: its sweep and coverage are on record under {study.out}")
    run_steps: dict[str, list[str]] = {}
    if args.simulated_time is not None:
        from recipe.coverage import steps_for_simulated_time
        from recipe.training import ratio_for_updates, scheduled_updates

        for name, (variant, _) in study.run_dirs.items():
            run_cfg = compose_config(
                [*args.overrides, f"model={variant}", f"seed={name.rsplit('seed', 1)[1]}"]
            )
            n = steps_for_simulated_time(run_cfg, args.simulated_time)
            run_steps[name] = [f"total_steps={n}"]
            said = f"[{name}] {n} steps span {args.simulated_time:g} s of simulated time"
            if args.equal_updates:
                updates = scheduled_updates(run_cfg, int(run_cfg.total_steps))
                ratio = ratio_for_updates(run_cfg, n, updates)
                run_steps[name].append(f"updates_per_step={ratio!r}")
                said += f", with {updates} updates ({ratio:.4f} per step)"
            print(said)
    elif args.steps is not None:
        run_steps = {name: [f"total_steps={args.steps}"] for name in study.run_dirs}

    def command(variant: str, seeds: str, run_dir: str, steps: list[str], resume: bool):
        return [
            sys.executable,
            str(HERE / "train.py"),
            f"model={variant}",
            f"model.name={variant}",
            seeds,
            f"run_dir={run_dir}",
            "threads=1",
            *([] if args.preset is None else [f"model.preset={args.preset}"]),
            *(["resume=true"] if resume else []),
            *args.overrides,
            # the budget last: an override's total_steps is the reference --equal-updates matches
            *steps,
        ]

    to_train = {n: r for n, r in study.run_dirs.items() if n not in study.committed}
    if not args.batch_seeds:
        commands = {
            name: command(
                variant,
                f"seed={name.rsplit('seed', 1)[1]}",
                str(run_dir),
                run_steps.get(name, []),
                args.resume and has_checkpoints(run_dir),
            )
            for name, (variant, run_dir) in to_train.items()
        }
    else:
        # one process per variant and state (resumed or new): seeds=[...] resumes all or none
        groups: dict[tuple[str, bool], list[str]] = {}
        for name, (variant, run_dir) in to_train.items():
            resume = args.resume and has_checkpoints(run_dir)
            groups.setdefault((variant, resume), []).append(name.rsplit("seed", 1)[1])
        commands = {
            f"{variant}-seeds{'-'.join(seeds)}": command(
                variant,
                f"seeds=[{','.join(seeds)}]",
                str(study.runs / variant) + "-seed${seed}",
                [f"total_steps={args.steps}"] if args.steps is not None else [],
                resume,
            )
            for (variant, resume), seeds in groups.items()
        }
    run_pool(commands, study.runs / "logs", args.jobs)


def record_budgets(study: Study) -> str:
    """Both budgets of every run and its data by Δt under ``coverage/``; the report's paragraph."""
    coverage = study.out / "coverage"
    try:
        write_coverage(
            [d for name, (_, d) in study.run_dirs.items() if name not in study.committed],
            coverage,
        )
        return budgets_note(
            coverage / BUDGETS, runs={Path(d).name for _, d in study.run_dirs.values()}
        )
    except ValueError as err:  # a run kept no replay buffer: its data cannot be counted
        print(f"coverage not written: {err}", flush=True)
        return ""


def sweep(study: Study) -> list[dict]:
    """Each run's Δt sweep (kept under ``--resume`` when whole and newer than the run); the rows.

    A baseline's sweep runs both variants and the Δt at or below its training Δt once for
    both, where they are the same policy. Baselines go first: they take longest (the adjusted
    variant plans with more model steps), so the pool keeps both cores busy to the end.
    """
    args = study.args
    sweeps = [
        (name, run_dir, not study.models[variant].model.time_aware)
        for name, (variant, run_dir) in study.run_dirs.items()
    ]
    sweeps.sort(key=lambda job: not job[2])
    eval_dts = [float(dt) for dt in study.cfg.env.eval_dts]
    kept = {
        name
        for name, (variant, run_dir) in study.run_dirs.items()
        if args.resume
        and name not in study.committed
        and finished_sweep(
            study.out / "runs" / f"{name}.csv",
            run_dir,
            eval_dts,
            study.episodes,
            study.sweep_models(variant),
        )
    }
    for name in sorted(kept):
        print(
            f"[sweep-{name}] kept: {study.out / 'runs' / name}.csv is whole and newer than the run"
        )
    commands = {
        f"sweep-{name}": [
            sys.executable,
            str(HERE / "evaluate.py"),
            str(run_dir),
            "--out",
            str(study.out / "runs"),
            "--episodes",
            str(study.episodes),
            "--num-envs",
            str(study.episodes),
            "--name",
            name,
            "--threads",
            "1",
            "--episode-set",
            args.episode_set,
            "--states",
            args.states,
            *(["--baseline-variants", *BASELINE_VARIANTS] if fixed_dt else []),
        ]  # fmt: skip
        for name, run_dir, fixed_dt in sweeps
        if name not in kept | study.committed
    }
    run_pool(commands, study.runs / "logs", args.jobs)
    study.swept = {name.removeprefix("sweep-") for name in commands}
    rows = []
    for name, _, _ in sweeps:
        rows += read_csv(study.out / "runs" / f"{name}.csv")
    return rows


def report(study: Study, rows: list[dict], budgets: str, elapsed: float) -> None:
    """``sweep.csv``, ``sweep.png`` and ``sweep.md`` (provenance, table, claims) under ``--out``."""
    args, cfg = study.args, study.cfg
    notes = (
        provenance(cfg.hydra.runtime.choices.env, wall_time=elapsed, overrides=args.overrides)
        + f" {describe_environment()}"
        + (
            f" Each run trained for the environment steps whose data span "
            f"{args.simulated_time:g} s of simulated time, with "
            + (
                "the updates of a run of config.yaml's total_steps spread over them"
                if args.equal_updates
                else "one update per step"
            )
            + " (coverage/budgets.csv has each run's),"
            if args.simulated_time is not None
            else f" {study.steps} environment steps and updates per model,"
        )
        + f" preset `{study.preset}`, seeds "
        f"{args.seeds}, {study.episodes} episodes per seed and Δt from the {args.episode_set} "
        f"initial states{', each training seed its own' if args.states == 'per-seed' else ''}; "
        f"time-averaged reward, mean ± "
        f"95% CI (n episodes). "
        + describe_training(study.models, float(cfg.env.default_dt), train_range(cfg))
        + ("" if args.simulated_time is not None else describe_budget(cfg.env, study.steps))
        + f" Margin of the claims at and below the training Δt: {env_margin(cfg.env):g}"
        + "".join(f", on {k} {v:g}" for k, v in env_rate_margins(cfg.env).items())
        + "."
        + describe_history(study.out, sorted(study.run_dirs), sorted(study.swept))
        + budgets
    )
    write_report(
        rows,
        study.out,
        title=f"{task_name(cfg.env)} Δt sweep",
        train_dt=float(cfg.env.default_dt),
        train_range=train_range(cfg),
        command=study.command,
        notes=notes,
        margin=env_margin(cfg.env),
        rate_margins=env_rate_margins(cfg.env),
    )


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    defaults = vars(args) == vars(parse_args([]))  # before plan() fills in the seeds
    study = plan(args)
    study.out.mkdir(parents=True, exist_ok=True)
    study.command = command_line(__file__, argv)
    started = time.perf_counter()
    if not study.args.skip_training:
        train(study)
        print(f"training done in {time.perf_counter() - started:.0f} s", flush=True)
    budgets = record_budgets(study)
    rows = sweep(study)
    elapsed = time.perf_counter() - started
    if study.swept:
        record_history(study.out, study.command, sorted(study.swept), elapsed)
    report(study, rows, budgets, elapsed)
    print(f"wrote {study.out}/sweep.csv, sweep.png, sweep.md in {elapsed:.0f} s")
    if defaults:
        compare_with_record(study)


def compare_with_record(study: Study) -> bool | None:
    """Whether the default job's ``sweep.csv`` is, byte for byte, the committed record's.

    ``None`` where the task has no record (``results/<env config>/main/sweep.csv``).
    """
    record = RECORDS / str(study.cfg.hydra.runtime.choices.env) / "main" / "sweep.csv"
    if not record.is_file():
        return None
    made, kept = (study.out / "sweep.csv").read_bytes(), record.read_bytes()
    if made == kept:
        print(f"same bytes as the committed record {record.relative_to(RECORDS.parent)}")
        return True
    ours, theirs = made.decode().splitlines(), kept.decode().splitlines()
    differ = sum(a != b for a, b in zip(ours, theirs, strict=False)) + abs(len(ours) - len(theirs))
    print(
        f"NOT the committed record {record.relative_to(RECORDS.parent)}: {differ} of "
        f"{len(theirs)} lines differ. The record says the commit it was made at; CHANGELOG.md "
        "says which changes of behaviour came after it (docs/reliability.md, fingerprints)."
    )
    return False


if __name__ == "__main__":
    main()
