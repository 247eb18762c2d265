"""Overhead of VariableDtTransform on Meta-World at the default Δt (2.5 ms).

Steps the same Meta-World task with and without the transform (both the bare
``make_metaworld_env`` and a StepCounter of 100 decisions), interleaving
repetitions so that a shared CPU's noise hits both alike, and prints decisions
per second and their ratio.

Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_metaworld.py --task assembly --reps 10
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from torchrl.envs import Compose, StepCounter, TransformedEnv

from torchrl_tawm import FixedDt, VariableDtTransform
from torchrl_tawm.envs.metaworld import DEFAULT_DT, EPISODE_DECISIONS, make_metaworld_env


def without_transform(task: str, seed: int) -> TransformedEnv:
    env = TransformedEnv(
        make_metaworld_env(task, seed=seed), StepCounter(max_steps=EPISODE_DECISIONS)
    )
    env.set_seed(seed)
    return env


def with_transform(task: str, seed: int) -> TransformedEnv:
    # the same stack with the Δt transform in front (adapter="auto": MetaWorldDtAdapter)
    env = TransformedEnv(
        make_metaworld_env(task, seed=seed),
        Compose(VariableDtTransform(FixedDt(DEFAULT_DT)), StepCounter(max_steps=EPISODE_DECISIONS)),
    )
    env.set_seed(seed)
    return env


def time_episodes(env, actions: torch.Tensor, episodes: int) -> tuple[float, float]:
    """Wall-clock and CPU seconds per decision over ``episodes`` episodes (resets excluded)."""
    wall, cpu, steps = 0.0, 0.0, 0
    for _ in range(episodes):
        td = env.reset()
        start, start_cpu = time.perf_counter(), time.process_time()
        for action in actions:
            td.set("action", action)
            _, td = env.step_and_maybe_reset(td)
        wall += time.perf_counter() - start
        cpu += time.process_time() - start_cpu
        steps += len(actions)
    return wall / steps, cpu / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="assembly")
    parser.add_argument("--reps", type=int, default=10, help="interleaved repetitions")
    parser.add_argument("--episodes", type=int, default=2, help="episodes per repetition")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)

    envs = {"without": without_transform(args.task, args.seed)}
    envs["with"] = with_transform(args.task, args.seed)
    generator = torch.Generator().manual_seed(args.seed)
    actions = torch.rand(EPISODE_DECISIONS, 4, generator=generator) * 2 - 1
    for env in envs.values():  # warm up
        time_episodes(env, actions, 1)

    # clock -> name -> seconds per decision, one entry per repetition
    times = {clock: {name: [] for name in envs} for clock in ("wall", "cpu")}
    for rep in range(args.reps):
        order = ["without", "with"] if rep % 2 == 0 else ["with", "without"]
        for name in order:
            wall, cpu = time_episodes(envs[name], actions, args.episodes)
            times["wall"][name].append(wall)
            times["cpu"][name].append(cpu)

    print(
        f"Meta-World {args.task}, Δt = {DEFAULT_DT * 1e3:g} ms (25 ms of simulated time per decision)"
    )
    print(f"{args.reps} interleaved repetitions of {args.episodes} x {EPISODE_DECISIONS} decisions")
    for clock, label in (("wall", "wall-clock"), ("cpu", "process CPU time")):
        ratios = [a / b for a, b in zip(times[clock]["without"], times[clock]["with"], strict=True)]
        rates = {name: 1 / statistics.median(times[clock][name]) for name in envs}
        ratio = statistics.median(ratios)
        print(
            f"  {label:>16}: without {rates['without']:7.1f} decisions/s, with "
            f"{rates['with']:7.1f} decisions/s; speed with/without {ratio:.3f} "
            f"(median of per-repetition ratios, range {min(ratios):.3f}-{max(ratios):.3f}), "
            f"overhead {100 * (1 / ratio - 1):+.1f}%"
        )


if __name__ == "__main__":
    main()
