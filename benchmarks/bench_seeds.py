"""Seed-steps per second of K seeds trained in one process (seeds=[...]) against K solo runs.

The whole recipe loop, measured on its learning phase (from the end of the first batch
with updates: planning, environment steps, replay samples, updates, logging): for each
K, the K solo runs ``seed=0..K-1`` one after the other (one core: their seed-steps per
second is K over the sum of their seconds per step) and one ``seeds=[0..K-1]`` run, both
with the same settings, on one thread. Prints both rates, their ratio and the load
average (the machine is shared). Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_seeds.py [--ks 1 2 4 8] [--steps 200] \\
        [--env pendulum] [--preset cpu]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import logging
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))  # the recipe

from recipe.config import compose_config  # noqa: E402
from recipe.seeds import SeedsRun  # noqa: E402
from recipe.training import TrainingRun  # noqa: E402


def _load() -> str:
    return " ".join(f"{value:.2f}" for value in os.getloadavg())


def _settings(args: argparse.Namespace, run_dir: str) -> list[str]:
    return [
        f"env={args.env}",
        f"model.preset={args.preset}",
        f"seed_steps={args.seed_steps}",
        "seed_updates=0",
        f"total_steps={args.seed_steps + args.steps}",
        "threads=1",
        "progress=false",
        "log=none",
        "checkpoint.interval=1000000",
        "checkpoint.include_replay_buffer=false",
        f"run_dir={run_dir}",
    ]


def _quiet(run) -> list[dict] | dict:
    with contextlib.redirect_stdout(io.StringIO()):
        return run.run()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--steps", type=int, default=200, help="learning steps per run")
    parser.add_argument("--seed-steps", type=int, default=200, help="random steps first")
    parser.add_argument("--env", default="pendulum", help="an env config (examples/config/env)")
    parser.add_argument("--preset", default="cpu")
    args = parser.parse_args()
    logging.getLogger("torchrl").setLevel(
        logging.WARNING
    )  # its per-run storage and checkpoint lines
    print(
        f"env {args.env!r}, preset {args.preset!r}, {args.steps} learning steps per run after "
        f"{args.seed_steps} random ones, 1 thread; load average at start {_load()} "
        f"({os.cpu_count()} CPUs)"
    )
    print(f"{'K':>3} {'solo seed-steps/s':>18} {'seeds=[...] seed-steps/s':>25} {'ratio':>7}")
    with tempfile.TemporaryDirectory() as tmp:
        for k in args.ks:
            seconds = 0.0
            for seed in range(k):
                cfg = compose_config([*_settings(args, f"{tmp}/solo-{k}-{seed}"), f"seed={seed}"])
                seconds += 1.0 / _quiet(TrainingRun(cfg))["learning_steps_per_second"]
            solo = k / seconds
            cfg = compose_config(
                [*_settings(args, f"{tmp}/seeds-{k}-" + "${seed}"), f"seeds={list(range(k))}"]
            )
            stacked = k * _quiet(SeedsRun(cfg))[0]["learning_steps_per_second"]
            print(f"{k:>3} {solo:>18.1f} {stacked:>25.1f} {stacked / solo:>6.2f}x", flush=True)
    print(f"load average at end {_load()}")


if __name__ == "__main__":
    main()
