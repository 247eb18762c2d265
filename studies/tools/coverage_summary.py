"""What each Δt draw puts in the training data, across studies: one table from their coverage records.

    python studies/tools/coverage_summary.py \\
        "cartpole-swingup, per episode=results/dmc-cartpole-swingup/test/coverage:tawm-euler" \\
        "cartpole-swingup, balanced=results/dmc-cartpole-swingup/coverage/test/coverage:tawm-euler-loguniform-balanced" \\
        --out results/all-tasks/coverage-summary

Each entry is ``LABEL=FOLDER:MODEL``: a study's ``coverage/`` folder (``studies/tools/coverage.py``,
``main_job.py``) and the model whose runs it lists there. The label names the task and the draw
(the part before the first comma is the task, the panel it is drawn in). For each entry the
runs' steps, simulated time and episodes, and the share of their transitions in each octave of
the training range (mean over the runs) and in the top one (mean and range, with its episodes)
go to ``<out>/summary.md``; ``<out>/summary.png`` draws the shares by octave, one panel per task.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.coverage import BUDGETS  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402


def read_coverage(folder: str | Path, model: str) -> tuple[list[dict], dict[str, list[dict]]]:
    """``model``'s budget rows and histogram rows (by run) in a coverage folder.

    Raises:
        FileNotFoundError: if ``folder`` holds no budgets or no run of ``model``.
    """
    folder = Path(folder)
    with (folder / BUDGETS).open() as file:
        budgets = [row for row in csv.DictReader(file) if row["model"] == model]
    if not budgets:
        raise FileNotFoundError(f"{folder / BUDGETS} lists no run of {model!r}.")
    bins = {}
    for row in budgets:
        with (folder / f"{row['run']}.csv").open() as file:
            bins[row["run"]] = list(csv.DictReader(file))
    return budgets, bins


def summary_row(label: str, folder: str | Path, model: str) -> dict:
    """One draw's coverage over its runs: budgets, and the share of transitions by octave.

    ``shares`` and ``top_*`` are means over the runs; ``top_share_range`` and
    ``top_episodes_range`` their ranges. The top octave is the last bin of the training
    range (values outside it, a fixed Δt, are not octaves and are left out of the shares).
    """
    budgets, bins = read_coverage(folder, model)
    octaves = sorted(
        {(float(r["dt_low"]), float(r["dt_high"])) for rows in bins.values() for r in rows
         if float(r["dt_low"]) < float(r["dt_high"])}
    )  # fmt: skip
    shares, tops, top_episodes = [], [], []
    for rows in bins.values():
        total = sum(int(r["transitions"]) for r in rows)
        by_bin = {(float(r["dt_low"]), float(r["dt_high"])): r for r in rows}
        share = [int(by_bin[o]["transitions"]) / total if o in by_bin else 0.0 for o in octaves]
        shares.append(share)
        tops.append(share[-1])
        top_episodes.append(int(by_bin[octaves[-1]]["episodes"]) if octaves[-1] in by_bin else 0)
    times = [float(b["simulated_time"]) for b in budgets]
    return {
        "label": label,
        "folder": str(folder),
        "model": model,
        "runs": len(budgets),
        "steps": sorted({int(b["steps"]) for b in budgets}),
        "simulated_time": sum(times) / len(times),
        "simulated_time_range": (min(times), max(times)),
        "episodes": sum(int(b["episodes"]) for b in budgets) / len(budgets),
        "octaves": octaves,
        "shares": [sum(s[i] for s in shares) / len(shares) for i in range(len(octaves))],
        "top_share": sum(tops) / len(tops),
        "top_share_range": (min(tops), max(tops)),
        "top_episodes": sum(top_episodes) / len(top_episodes),
        "top_episodes_range": (min(top_episodes), max(top_episodes)),
    }


def summary_table(rows: list[dict]) -> str:
    """The markdown table of :func:`summary_row` rows.

    Examples:
        >>> import tempfile
        >>> folder = Path(tempfile.mkdtemp())
        >>> _ = (folder / BUDGETS).write_text(
        ...     "run,model,seed,steps,updates,episodes,simulated_time,mean_dt,buffer_transitions\\n"
        ...     "a-seed0,a,0,100,90,3,5.0,0.05,100\\na-seed1,a,1,100,90,4,7.0,0.07,100\\n"
        ... )
        >>> head = "run,model,seed,dt_low,dt_high,transitions,episodes,time\\n"
        >>> _ = (folder / "a-seed0.csv").write_text(head + "a-seed0,a,0,0.1,0.2,80,2,1\\n"
        ...                                         "a-seed0,a,0,0.2,0.4,20,1,4\\n")
        >>> _ = (folder / "a-seed1.csv").write_text(head + "a-seed1,a,1,0.1,0.2,100,4,7\\n")
        >>> print(summary_table([summary_row("toy, per episode", folder, "a")]))
        | draw | runs | steps | simulated time [s] | episodes | transitions by octave, from the bottom | top octave: transitions | top octave: episodes |
        |---|---|---|---|---|---|---|---|
        | toy, per episode | 2 | 100 | 6.0 (5.0–7.0) | 3.5 | 90.0 % · 10.0 % | 10.0 % (0.0–20.0) | 0.5 (0–1) |
        <BLANKLINE>
    """
    lines = [
        "| draw | runs | steps | simulated time [s] | episodes | transitions by octave, from the "
        "bottom | top octave: transitions | top octave: episodes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        low, high = row["simulated_time_range"]
        top_low, top_high = row["top_share_range"]
        ep_low, ep_high = row["top_episodes_range"]
        lines.append(
            f"| {row['label']} | {row['runs']} | {'/'.join(str(s) for s in row['steps'])} | "
            f"{row['simulated_time']:.1f} ({low:.1f}–{high:.1f}) | {row['episodes']:.1f} | "
            + " · ".join(f"{100 * s:.1f} %" for s in row["shares"])
            + f" | {100 * row['top_share']:.1f} % ({100 * top_low:.1f}–{100 * top_high:.1f}) | "
            f"{row['top_episodes']:.1f} ({ep_low}–{ep_high}) |"
        )
    return "\n".join(lines) + "\n"


def parse_entry(entry: str) -> tuple[str, str, str]:
    """``LABEL=FOLDER:MODEL`` as its three parts."""
    label, sep, rest = entry.partition("=")
    folder, colon, model = rest.rpartition(":")
    if not (sep and colon and label and folder and model):
        raise ValueError(f"An entry is LABEL=FOLDER:MODEL, got {entry!r}.")
    return label, folder, model


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(row["label"].split(",")[0] for row in rows))
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.4 * len(tasks), 5.0), dpi=120, squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        draws = [row for row in rows if row["label"].split(",")[0] == task]
        width = 0.8 / len(draws)
        for k, row in enumerate(draws):
            xs = [i + (k - (len(draws) - 1) / 2) * width for i in range(len(row["octaves"]))]
            draw = row["label"].split(",", 1)[1].strip() if "," in row["label"] else row["label"]
            ax.bar(xs, row["shares"], width, label=f"{draw} ({row['runs']})")
        octaves = draws[0]["octaves"]
        ax.set_xticks(
            range(len(octaves)), [f"{lo:g}–{hi:g}" for lo, hi in octaves], fontsize=7, rotation=30
        )
        ax.set_xlabel("training Δt [s]")
        ax.set_ylabel("share of the transitions")
        ax.set_title(task)
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(
            fontsize=7,
            title="draw (runs)",
            title_fontsize=7,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.22),
        )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("entries", nargs="+", help="LABEL=FOLDER:MODEL")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    try:
        entries = [parse_entry(entry) for entry in args.entries]
    except ValueError as err:
        parser.error(str(err))
    rows = [summary_row(label, folder, model) for label, folder, model in entries]
    args.out.mkdir(parents=True, exist_ok=True)
    sources = "; ".join(f"{row['label']}: `{row['folder']}` ({row['model']})" for row in rows)
    text = "\n".join(
        [
            "# What each Δt draw puts in the training data",
            "",
            f"Command: `{command_line(__file__, argv)}`",
            "",
            f"Commit: `{current_commit()}`. From the studies' coverage records: {sources}. Shares "
            "of the transitions are means over the runs (each run's share first); the top octave "
            "is the last of the training range.",
            "",
            summary_table(rows),
        ]
    )
    (args.out / "summary.md").write_text(text)
    plot(rows, args.out / "summary.png")
    print(text)


if __name__ == "__main__":
    main()
