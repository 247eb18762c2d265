"""Each training run's budgets and Δt coverage, from its last checkpoint: CSVs and a plot.

    python studies/tools/coverage.py runs/pendulum_test/*-seed100 --out results/pendulum/test/coverage

For every run directory, writes ``<out>/<run>.csv`` (its transitions, episodes and
simulated seconds in each octave of the training range) and its row of
``<out>/budgets.csv`` (environment steps, updates, episodes, simulated time; rows of
other runs already there are kept, a run's own replaced), then draws
``<out>/coverage.png`` from every run's CSV in ``<out>``: the share of each model's
transitions in each octave, mean over its seeds and each seed as a dot. Each run's
training episodes (Δt, return, success) go to ``<out>/episodes/<run>.csv``, drawn in
``<out>/learning.png``: their success (or return) against the environment steps, by octave.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.coverage import write_coverage  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run directories")
    parser.add_argument("--out", required=True, help="output directory")
    args = parser.parse_args(argv)
    plot = write_coverage(args.runs, args.out)
    print(f"wrote {Path(args.out) / 'budgets.csv'} and {plot}")


if __name__ == "__main__":
    main()
