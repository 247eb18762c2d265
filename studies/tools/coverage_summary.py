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
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.coverage import summary_row, summary_table  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402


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
