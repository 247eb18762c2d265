"""Merge sweep CSVs (of evaluate.py or main_job.py) into one CSV, plot, table and verdict.

Studies run at different times (other variants, other seeds) are compared in one table::

    python studies/tools/merge_sweeps.py results/study_a/runs/tawm-euler-seed*.csv \\
        results/study_b/runs/*.csv --out results/merged --reference zero-action

writes ``sweep.csv``, ``sweep.png`` and ``sweep.md`` (command, commit, wall time, table, claims)
under ``--out``. Rows are kept as they are; a (model, seed, Δt, episode) found in two
files is an error, not a silent duplicate. Each row's ``role`` says what its model is to
the verdict (a reference such as ``zero-action`` is reported beside it). ``--reference``
adds the table of every model's paired difference from one model: a reference swept once
(zero action) is paired by episode with every training seed, since episode ``i`` starts
from the same initial state for all of them. The task's training Δt, range, name and
margin come from an env config (``--env``, Pendulum's by default, with ``--overrides`` such
as ``env.task=faucet-open``); where the family ends its episodes in a success flag
(Meta-World), success is judged too, with the rate interval and the task's success margin.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.config import compose_config, env_margin, env_rate_margins, task_name  # noqa: E402
from recipe.coverage import budgets_note  # noqa: E402
from recipe.envs import train_range  # noqa: E402
from recipe.study import command_line, provenance  # noqa: E402

from torchrl_tawm.records import merge_csvs  # noqa: E402
from torchrl_tawm.report import write_report  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csvs", nargs="+", help="sweep CSV files")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--env", default="pendulum", help="the env config of the task")
    parser.add_argument(
        "--overrides",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="overrides of that config, e.g. env.task=faucet-open",
    )
    parser.add_argument(
        "--train-dt", type=float, default=None, help="the baselines' training Δt (the env's)"
    )
    parser.add_argument("--title", default=None, help="default: '<task> Δt sweep (merged)'")
    parser.add_argument(
        "--commit", default=None, help="the commit the records were made at (default: HEAD's)"
    )
    parser.add_argument(
        "--wall-time", type=float, default=None, help="the study's wall time, in seconds"
    )
    parser.add_argument("--notes", default="", help="a sentence on the study's settings")
    parser.add_argument(
        "--budgets",
        default=None,
        help="a coverage/budgets.csv (studies/tools/coverage.py): its per-model means go in the report",
    )
    parser.add_argument(
        "--reference",
        help="a model: also tabulate every other model's per-episode difference from it",
    )
    parser.add_argument(
        "--design",
        default=None,
        help="the study's design.yaml (studies/tools/design.py): only its claims are judged, "
        "and the report says they come from it; its env config and margin are the study's",
    )
    parser.add_argument(
        "--specialist",
        action="append",
        default=[],
        metavar="MODEL=DT",
        help="a reference model trained at one Δt (TD-MPC2 at an evaluation Δt): the claim that "
        "the time-aware model is not below it there joins the family (repeat for each)",
    )
    args = parser.parse_args(argv)
    specialists = {}
    for entry in args.specialist:
        model, sep, dt = entry.partition("=")
        try:
            specialists[model] = float(dt)
        except ValueError:
            sep = ""
        if not sep or not model:
            parser.error(f"--specialist is MODEL=DT (e.g. oracle-dt0.1=0.1), got {entry!r}")
    rows = merge_csvs(args.csvs)
    models = sorted({row["model"] for row in rows})
    if args.reference is not None and args.reference not in models:
        parser.error(f"--reference {args.reference!r} not among the models {models}")
    cfg = compose_config([f"env={args.env}", *args.overrides])
    stated, stated_note, margin = None, "", env_margin(cfg.env)
    if args.design is not None:
        from design import family, first_commit, load_design
        from design import specialists as design_specialists

        design = load_design(args.design)
        if (design["env"], list(design["overrides"])) != (args.env, list(args.overrides)):
            parser.error(
                f"--design {args.design} is a study of env={design['env']} with "
                f"{design['overrides']}, not --env {args.env} --overrides {args.overrides}"
            )
        stated = family(design)
        stated_specialists = design_specialists(design)
        if specialists and specialists != stated_specialists:
            parser.error(
                f"--specialist {specialists} differs from the design's {stated_specialists}: "
                "the design states them"
            )
        specialists = stated_specialists
        margin = float(design["margin"])  # the margin it was stated with (design.py)
        commit = first_commit(args.design)
        stated_note = (
            f" Claims: the {len(stated)} stated in {args.design}"
            + (f" (committed at {commit[:7]})" if commit else " (not committed)")
            + ", judged alone."
        )
    out = Path(args.out)
    command = command_line(__file__, argv)
    write_report(
        rows,
        out,
        title=args.title or f"{task_name(cfg.env)} Δt sweep (merged)",
        train_dt=float(cfg.env.default_dt if args.train_dt is None else args.train_dt),
        train_range=train_range(cfg),
        command=command,
        notes=provenance(
            args.env, commit=args.commit, wall_time=args.wall_time, overrides=args.overrides
        )
        + (f" {args.notes.strip()}" if args.notes else "")
        + f" From: {', '.join(args.csvs)}."
        + (budgets_note(args.budgets) if args.budgets else "")
        + stated_note,
        reference=args.reference,
        margin=margin,
        rate_margins=env_rate_margins(cfg.env),
        family=stated,
        specialists=specialists or None,
    )


if __name__ == "__main__":
    main()
