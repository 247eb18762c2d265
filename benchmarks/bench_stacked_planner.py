"""Plans per second of K seeds stacked (StackedPlanner) against K solo planner calls, in one run.

For each K, the same K models (``cpu`` preset by default, Pendulum's sizes: observation 3,
action 1) plan for the same observations two ways, measurements interleaved and the
median of ``--reps`` kept: K calls of each seed's ``TAWMPlanner`` on its environments, and
one ``StackedPlanner`` call on all of them (``--envs`` environments per seed, warm-started
from the previous call as in a collector). Prints seed-plans per second of each and
their ratio (a seed-plan: one seed's plan for its environments), on one thread, with the load average of the machine at the start and the end
(it is shared). Run from the repository root::

    python benchmarks/bench_stacked_planner.py [--ks 1 2 4 8 16] [--reps 5] [--plans 10]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import torch
from bench_batched import TASKS, _load, _specs  # the tasks' sizes, the load average
from tensordict import TensorDict

from torchrl_tawm import PRESETS, StackedPlanner, make_tawm

OBS_DIM, ACT_DIM = TASKS["pendulum"]
PREV_MEAN = "_tdmpc2_prev_mean"
HEADER = f"{'K':>3} {'solo seed-plans/s':>18} {'stacked seed-plans/s':>21} {'stacked/solo':>13}"
ROW = "{:>3} {:>18.1f} {:>21.1f} {:>12.2f}x"


def _inputs(k: int, envs: int, generator: torch.Generator) -> TensorDict:
    return TensorDict(
        {
            "observation": torch.randn(k, envs, OBS_DIM, generator=generator),
            "dt": torch.rand(k, envs, 1, generator=generator) * 0.09 + 0.01,
        },
        [k, envs],
    )


def _solo_plans(planners: list, inputs: list[TensorDict]) -> None:
    """Each seed's planner on its environments, warm-started from its previous plan."""
    prev_means = [None] * len(planners)
    for td in inputs:
        for index, planner in enumerate(planners):
            seed_td = td[index].clone()
            if prev_means[index] is not None:
                seed_td[PREV_MEAN] = prev_means[index]
            prev_means[index] = planner(seed_td)["next", PREV_MEAN]


def _stacked_plans(stacked: StackedPlanner, inputs: list[TensorDict]) -> None:
    """One stacked call per step for all seeds, warm-started from the previous one."""
    prev_mean = None
    for td in inputs:
        td = td.clone()
        if prev_mean is not None:
            td[PREV_MEAN] = prev_mean
        prev_mean = stacked(td)["next", PREV_MEAN]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--plans", type=int, default=10, help="plans per measurement")
    parser.add_argument("--envs", type=int, default=1, help="environments per seed")
    parser.add_argument("--preset", default="cpu", choices=sorted(PRESETS))
    args = parser.parse_args()
    torch.set_num_threads(1)
    setup = f"preset {args.preset!r}, Pendulum sizes, {args.envs} env(s) per seed, 1 thread"
    sizes = f"{args.plans} plans x {args.reps} reps (median)"
    print(f"{setup}, {sizes}; load average at start {_load()} ({os.cpu_count()} CPUs)")
    print(HEADER)
    generator = torch.Generator().manual_seed(0)
    for k in args.ks:
        planners = []
        for seed in range(k):
            torch.manual_seed(seed)
            planners.append(make_tawm(_specs(OBS_DIM, ACT_DIM), preset=args.preset).planner)
        stacked = StackedPlanner(planners)
        inputs = [_inputs(k, args.envs, generator) for _ in range(args.plans)]

        runs = {"solo": (_solo_plans, planners), "stacked": (_stacked_plans, stacked)}
        seconds: dict[str, list[float]] = {name: [] for name in runs}
        for rep in range(args.reps + 1):  # rep 0 warms both up
            for name, (run, planner) in runs.items():
                start = time.perf_counter()
                run(planner, inputs)
                if rep:
                    seconds[name].append(time.perf_counter() - start)
        solo, mine = (k * args.plans / statistics.median(seconds[name]) for name in runs)
        print(ROW.format(k, solo, mine, mine / solo))
    print(f"load average at end {_load()}")


if __name__ == "__main__":
    main()
