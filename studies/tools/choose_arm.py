"""Choose a setting on the development set by a rule stated before the runs.

Each candidate model's score is its metric averaged over every Δt of the sweep and over the
given training seeds (each seed's mean over its episodes first, so every seed weighs the same).
The highest score wins; the ``--default`` model is kept unless the winner beats it by more than
``--margin`` (the env config's practical-equivalence margin). Prints the chosen model and writes
the score table with the rule to ``--out``::

    python studies/tools/choose_arm.py results/study/dev/runs/*.csv results/base/sweep.csv \\
        --seeds 0 1 --default tawm-euler --margin 0.0074 --out results/study/dev/choice.md

Only models of role ``time-aware`` compete (the fixed-Δt baselines and references are what the
candidates are judged against, not candidates). Every candidate must have rows for every Δt and
every seed given: a missing cell is refused, never averaged over.

A CSV given as ``TAG=PATH`` has its models renamed ``MODEL@TAG``: two settings of the same
models (another training option, the same model names) compete that way::

    python studies/tools/choose_arm.py scaled=results/a/runs/tawm-euler-seed0.csv ... \
        default=results/b/runs/tawm-euler-seed0.csv ... --default tawm-euler@default ...
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from torchrl_tawm.records import read_csv, roles_of, seed_means


def read_tagged(argument: str) -> list[dict]:
    """The rows of a CSV argument: ``PATH``, or ``TAG=PATH`` with each model renamed ``MODEL@TAG``."""
    tag, _, path = argument.rpartition("=")
    rows = read_csv(path)
    if tag:
        rows = [{**row, "model": f"{row['model']}@{tag}"} for row in rows]
    return rows


def scores(
    rows: list[dict], seeds: list[int], metric: str = "time_avg_reward"
) -> dict[str, dict[float, float]]:
    """``{candidate: {Δt: mean over seeds of the seed's episode mean}}`` of the time-aware models.

    Examples:
        >>> rows = [{"model": "a", "role": "time-aware", "seed": s, "dt": dt, "episode": e,
        ...          "time_avg_reward": s + e + dt} for s in (0, 1) for dt in (0.25, 0.5)
        ...         for e in (0, 1)]
        >>> scores(rows, [0, 1])
        {'a': {0.25: 1.25, 0.5: 1.5}}
        >>> scores(rows, [0, 2])
        Traceback (most recent call last):
        ...
        ValueError: 'a' has no rows at Δt 0.25 for seeds [2]: every candidate needs every seed and Δt.
    """
    dts = sorted({float(row["dt"]) for row in rows})
    table: dict[str, dict[float, float]] = {}
    for model, role in sorted(roles_of(rows).items()):
        if role != "time-aware":
            continue
        table[model] = {}
        for dt in dts:
            by_seed = seed_means(rows, model, dt, metric)
            missing = [s for s in seeds if not by_seed.get(s)]
            if missing:
                raise ValueError(
                    f"{model!r} has no rows at Δt {dt:g} for seeds {missing}: every candidate "
                    "needs every seed and Δt."
                )
            table[model][dt] = statistics.fmean(
                statistics.fmean(by_seed[s].values()) for s in seeds
            )
    return table


def choose(table: dict[str, dict[float, float]], default: str, margin: float) -> str:
    """The highest-scoring candidate, unless it beats ``default`` by ``margin`` or less.

    Examples:
        >>> choose({"a": {0.1: 1.0}, "b": {0.1: 1.05}}, default="a", margin=0.1)
        'a'
        >>> choose({"a": {0.1: 1.0}, "b": {0.1: 1.2}}, default="a", margin=0.1)
        'b'
    """
    if default not in table:
        raise ValueError(f"--default {default!r} is not among the candidates {sorted(table)}.")
    if margin < 0:
        raise ValueError(f"margin must be non-negative, got {margin}.")
    score = {model: statistics.fmean(by_dt.values()) for model, by_dt in table.items()}
    best = max(score, key=score.__getitem__)
    return best if score[best] - score[default] > margin else default


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("csvs", nargs="+", help="sweep CSV files, each PATH or TAG=PATH")
    parser.add_argument("--seeds", type=int, nargs="+", required=True, help="development seeds")
    parser.add_argument("--default", required=True, help="the model kept unless beaten")
    parser.add_argument("--margin", type=float, required=True, help="the env config's margin")
    parser.add_argument("--metric", default="time_avg_reward")
    parser.add_argument("--out", type=Path, required=True, help="the choice's markdown file")
    args = parser.parse_args(argv)
    rows = [row for argument in args.csvs for row in read_tagged(argument)]
    table = scores(rows, args.seeds, args.metric)
    chosen = choose(table, args.default, args.margin)
    dts = sorted(next(iter(table.values())))
    lines = [
        f"# The choice: `{chosen}`",
        "",
        f"Rule (stated before the runs): each candidate's {args.metric} averaged over the Δt "
        f"and the training seeds {args.seeds} (each seed's episode mean first); the highest "
        f"wins, and `{args.default}` is kept unless the winner beats it by more than "
        f"{args.margin:g}. From: {', '.join(args.csvs)}.",
        "",
        "| model | " + " | ".join(f"{dt:g} s" for dt in dts) + " | score |",
        "|---|" + "---|" * (len(dts) + 1),
    ]
    for model, by_dt in table.items():
        cells = " | ".join(f"{by_dt[dt]:.4f}" for dt in dts)
        lines.append(f"| {model} | {cells} | {statistics.fmean(by_dt.values()):.4f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(chosen)


if __name__ == "__main__":
    main()
