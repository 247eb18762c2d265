"""Each training run's budgets and Δt coverage, from its last checkpoint: CSVs and a plot.

    python examples/coverage.py runs/pendulum_test/*-seed100 --out results/pendulum_test/coverage

For every run directory, writes ``<out>/<run>.csv`` (its transitions, episodes and
simulated seconds in each octave of the training range) and its row of
``<out>/budgets.csv`` (environment steps, updates, episodes, simulated time; rows of
other runs already there are kept, a run's own replaced), then draws
``<out>/coverage.png`` from every run's CSV in ``<out>``: the share of each model's
transitions in each octave, mean over its seeds and each seed as a dot.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recipe.coverage import BIN_FIELDS, BUDGET_FIELDS, run_coverage  # noqa: E402

BUDGETS = "budgets.csv"


def _write(path: Path, fields: tuple[str, ...], rows: list[dict]) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)


def plot_coverage(out: Path) -> Path:
    """``<out>/coverage.png`` from the run CSVs in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shares: dict[str, dict[tuple[float, float], list[float]]] = defaultdict(dict)
    for path in sorted(out.glob("*.csv")):
        if path.name == BUDGETS:
            continue
        rows = list(csv.DictReader(path.open()))
        total = sum(int(r["transitions"]) for r in rows)
        for r in rows:
            key = (float(r["dt_low"]), float(r["dt_high"]))
            shares[r["model"]].setdefault(key, []).append(int(r["transitions"]) / max(1, total))
    bins = sorted({key for model in shares.values() for key in model})
    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=120)
    width = 0.8 / max(1, len(shares))
    for m, (model, by_bin) in enumerate(sorted(shares.items())):
        xs = [i + (m - (len(shares) - 1) / 2) * width for i in range(len(bins))]
        means = [sum(by_bin.get(b, [0])) / max(1, len(by_bin.get(b, [0]))) for b in bins]
        seeds = max(len(v) for v in by_bin.values())
        ax.bar(xs, means, width, label=f"{model} ({seeds} run{'s' if seeds > 1 else ''})")
        for x, b in zip(xs, bins, strict=True):
            values = by_bin.get(b, [])
            ax.plot([x] * len(values), values, ".", color="k", ms=3)
    ax.set_xticks(range(len(bins)))
    ax.set_xticklabels([f"{lo:g}" if lo == hi else f"[{lo:g}, {hi:g})" for lo, hi in bins])
    ax.set_xlabel("training Δt [s]")
    ax.set_ylabel("share of the run's transitions")
    ax.set_title("Training data by Δt (bars: mean over runs; dots: each run)")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "coverage.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run directories")
    parser.add_argument("--out", required=True, help="output directory")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    budgets_path = out / BUDGETS
    budgets = {}
    if budgets_path.exists():
        budgets = {row["run"]: row for row in csv.DictReader(budgets_path.open())}
    for run in args.runs:
        budget, bins = run_coverage(run)
        budgets[budget["run"]] = budget
        _write(out / f"{budget['run']}.csv", BIN_FIELDS, bins)
        print(
            f"{budget['run']}: {budget['steps']} steps, {budget['updates']} updates, "
            f"{budget['episodes']} episodes, {budget['simulated_time']:.1f} s simulated"
        )
    _write(budgets_path, BUDGET_FIELDS, [budgets[k] for k in sorted(budgets)])
    print(f"wrote {budgets_path} and {plot_coverage(out)}")


if __name__ == "__main__":
    main()
