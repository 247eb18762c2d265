"""Merge sweep CSVs (of evaluate.py or main_job.py) into one CSV, plot, table and verdict.

Studies run at different times (other variants, other seeds) are compared in one table::

    python examples/merge_sweeps.py results/pendulum_seeds/runs/tawm-euler-seed*.csv \\
        results/pendulum_options/runs/*.csv --out results/pendulum_options/three_seeds \\
        --reference tawm-euler

writes ``sweep.csv``, ``sweep.png``, ``sweep.md`` (table, verdict) and ``command.txt``
under ``--out``. Rows are kept as they are; a (model, seed, Δt, episode) found in two
files is an error, not a silent duplicate.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from main_job import verdict  # noqa: E402

from torchrl_tawm.evaluation import markdown_table, plot_sweep, read_csv, write_csv  # noqa: E402


def merge(paths: list[str | Path]) -> list[dict]:
    """The rows of every CSV in ``paths``; raises on a row that two files both hold."""
    rows, seen = [], {}
    for path in paths:
        for row in read_csv(path):
            key = (row["model"], row["seed"], float(row["dt"]), int(row["episode"]))
            if key in seen:
                raise ValueError(f"{key} is in both {seen[key]} and {path}.")
            seen[key] = path
            rows.append(row)
    if not rows:
        raise ValueError(f"No rows in {[str(p) for p in paths]}.")
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csvs", nargs="+", help="sweep CSV files")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--train-dt", type=float, default=0.05, help="the baseline's training Δt")
    parser.add_argument("--title", default="Pendulum-v1: time-averaged reward vs Δt")
    parser.add_argument(
        "--reference",
        help="a model: also tabulate every other model's per-episode difference from it",
    )
    args = parser.parse_args(argv)
    rows = merge(args.csvs)
    models = sorted({row["model"] for row in rows})
    if args.reference is not None and args.reference not in models:
        parser.error(f"--reference {args.reference!r} is not among the models {models}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "sweep.csv")
    plot_sweep(rows, out / "sweep.png", title=args.title, train_dt=args.train_dt)
    lines = verdict(rows, train_dt=args.train_dt)
    table = markdown_table(rows)
    if args.reference is not None:
        table += (
            f"\nPer-episode difference from {args.reference} (same training seed and episode):"
            f"\n\n{markdown_table(rows, reference=args.reference)}"
        )
    (out / "sweep.md").write_text(
        f"# Merged Δt sweep\n\nFrom: {', '.join(args.csvs)}\n\n"
        + table
        + "\n"
        + "\n".join(f"- {line}" for line in lines)
        + "\n"
    )
    (out / "command.txt").write_text(shlex.join(["python", *sys.argv]) + "\n")
    print(table)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
