"""Across the (task, Δt) cells of several studies: IQM, probability of improvement, tolerance.

    python studies/tools/aggregate_report.py \\
        "pendulum=results/pendulum/final/sweep.csv" \\
        "dmc-cartpole-swingup=results/dmc-cartpole-swingup/final/sweep.csv" \\
        --candidate tawm-euler --baseline baseline-repeat --out results/all-tasks/final

Beside each study's per-cell claims (the verdict), the summaries Agarwal et al. (2021) ask
for, over every (task, Δt) cell at once. A training seed's score in a cell is its mean
paired difference ``candidate − baseline`` over the cell's episodes, in units of the task's
margin δ (the env config's; so a score of −1 is "one margin below"), which makes cells of
different tasks comparable. Reported: the interquartile mean of the scores with its
stratified-bootstrap interval (the cells the strata), the probability that a seed of the
candidate beats a seed of the baseline in the same cell (each seed's mean metric), and per
cell the tolerance interval that holds 90 % of what a new seed would score (95 %
confidence). Writes ``<out>/aggregate.md`` and ``<out>/aggregate.csv``.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.config import compose_config, env_margin  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402

from torchrl_tawm import read_csv  # noqa: E402
from torchrl_tawm.records import seed_means  # noqa: E402
from torchrl_tawm.stats import (  # noqa: E402
    interquartile_mean,
    probability_of_improvement,
    stratified_bootstrap_interval,
    tolerance_interval,
)


def parse_task(text: str) -> tuple[str, Path]:
    """``"env-config=path/to/sweep.csv"`` as ``(env config, path)``."""
    task, sep, path = text.partition("=")
    if not sep or not task.strip() or not path.strip():
        raise argparse.ArgumentTypeError(f"a task is ENV_CONFIG=SWEEP.csv, got {text!r}")
    return task.strip(), Path(path.strip())


def cells(tasks, candidate: str, baseline: str, metric: str = "time_avg_reward") -> dict:
    """``{(task, Δt): {"scores", "candidate", "baseline"}}``: per seed, the margin-scaled mean
    paired difference and each model's mean metric, over the seeds both models have."""
    found = {}
    for task, path in tasks:
        margin = env_margin(compose_config([f"env={task}"]).env)
        if not margin > 0:
            raise ValueError(f"{task}'s env config states no margin: its cells have no unit.")
        rows = read_csv(path)
        by_dt: dict = {}
        for dt in sorted({float(r["dt"]) for r in rows if r["model"] in (candidate, baseline)}):
            ours, theirs = (seed_means(rows, model, dt, metric) for model in (candidate, baseline))
            cell = {"scores": [], "candidate": [], "baseline": []}
            for seed in sorted(ours.keys() & theirs.keys()):  # seeds in order in every cell
                episodes = sorted(ours[seed].keys() & theirs[seed].keys())
                a = [ours[seed][e] for e in episodes]
                b = [theirs[seed][e] for e in episodes]
                cell["scores"].append(
                    sum(x - y for x, y in zip(a, b, strict=True)) / len(a) / margin
                )
                cell["candidate"].append(sum(a) / len(a))
                cell["baseline"].append(sum(b) / len(b))
            if cell["scores"]:
                by_dt[dt] = cell
        if not by_dt:
            raise ValueError(f"{path} holds no paired rows of {candidate!r} and {baseline!r}.")
        found.update({(task, dt): cell for dt, cell in by_dt.items()})
    seeds = {len(cell["scores"]) for cell in found.values()}
    if len(seeds) != 1:
        raise ValueError(
            f"the cells hold different numbers of seeds ({sorted(seeds)}): the bootstrap "
            "resamples each cell's seeds, so every cell needs the same seeds."
        )
    return found


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tasks", nargs="+", type=parse_task, metavar="ENV_CONFIG=SWEEP.csv")
    parser.add_argument("--candidate", required=True, help="the time-aware model")
    parser.add_argument("--baseline", required=True, help="the fixed-Δt model it is set against")
    parser.add_argument("--reps", type=int, default=5000, help="bootstrap replicates")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    found = cells(args.tasks, args.candidate, args.baseline)
    keys = sorted(found)
    scores = [
        [found[key]["scores"][i] for key in keys] for i in range(len(found[keys[0]]["scores"]))
    ]
    iqm, low, high = stratified_bootstrap_interval(scores, interquartile_mean, reps=args.reps)
    candidate = [[found[key]["candidate"][i] for key in keys] for i in range(len(scores))]
    baseline = [[found[key]["baseline"][i] for key in keys] for i in range(len(scores))]
    improvement = probability_of_improvement(candidate, baseline)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for key in keys:
        tolerance = tolerance_interval(found[key]["scores"], 0.9, 0.95)
        rows.append(
            dict(task=key[0], dt=key[1], seeds=len(found[key]["scores"]),
                 mean=sum(found[key]["scores"]) / len(found[key]["scores"]),
                 tolerance_low=tolerance[0], tolerance_high=tolerance[1])
        )  # fmt: skip
    with (args.out / "aggregate.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        f"# {args.candidate} against {args.baseline} across {len(keys)} (task, Δt) cells",
        "",
        f"Command: `{command_line(__file__, argv)}`. Commit: `{current_commit()}`. "
        f"Wall time: {time.perf_counter() - started:.0f} s.",
        "",
        "A seed's score in a cell: its mean paired difference over the cell's episodes, in units "
        "of the task's margin δ (−1: one margin below the baseline).",
        "",
        f"- interquartile mean of the scores: {iqm:+.3f}, 95 % stratified-bootstrap interval "
        f"[{low:+.3f}, {high:+.3f}] ({args.reps} replicates, the cells the strata);",
        f"- probability of improvement (a seed of {args.candidate} above a seed of "
        f"{args.baseline} in the same cell): {improvement:.3f}.",
        "",
        "Each cell: the seeds' mean score and the tolerance interval holding 90 % of what a new "
        "seed would score (95 % confidence):",
        "",
        "| task | Δt (s) | seeds | mean score | 90 % / 95 % tolerance interval |",
        "|---|---|---|---|---|",
        *(
            f"| {r['task']} | {r['dt']:g} | {r['seeds']} | {r['mean']:+.3f} | "
            f"[{r['tolerance_low']:+.3f}, {r['tolerance_high']:+.3f}] |"
            for r in rows
        ),
        "",
    ]
    (args.out / "aggregate.md").write_text("\n".join(lines))
    print(f"wrote {args.out}/aggregate.md and aggregate.csv")


if __name__ == "__main__":
    main()
