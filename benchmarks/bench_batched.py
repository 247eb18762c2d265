"""Updates per second of K seeds stacked (StackedTAWM) against K solo updates, in one run.

For each K, the same K models (``--preset``, the sizes of ``--task``: Pendulum-v1 or DMC
cartpole-swingup, horizon 3) are updated on the same replay batches two ways,
measurements interleaved and the median of ``--reps`` kept: K solo updates of today's
code (TorchRL's ``TdMpc2OptimizationStepper`` on each ``TAWMParts``) and one
``StackedTAWM.update``. Prints seed-updates per second of each and their ratio, on one
thread, the bytes each extra seed adds (its parameters, target Qs and Adam moments) and
the process's peak RSS so far, with the load average of the machine at the start and
the end (it is shared). ``--profile K`` adds where the stacked update's time goes at
that K (its labelled regions under :mod:`torch.profiler`). Run from the repository root
(``PYTHONPATH=.`` so that this checkout's package is the one imported)::

    PYTHONPATH=. python benchmarks/bench_batched.py [--ks 1 2 4 8 16] [--reps 5] [--updates 10]
        [--preset cpu] [--task pendulum] [--profile 8]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time
from types import SimpleNamespace

import torch
from tensordict import TensorDict
from torch.profiler import ProfilerActivity, profile
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper

from torchrl_tawm import PRESETS, StackedTAWM, make_tawm

HORIZON = 3
# (observation, action) sizes: Pendulum-v1, and DMC cartpole-swingup (no need to build the env)
TASKS = {"pendulum": (3, 1), "cartpole": (5, 1)}
REGIONS = ("model_phase", "actor_phase", "optimizer", "targets")


def _specs(obs_dim: int, act_dim: int) -> SimpleNamespace:
    return SimpleNamespace(
        observation_spec=Composite(observation=Unbounded(obs_dim), dt=Unbounded(1)),
        full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(act_dim,))),
    )


def _batch(
    k: int, batch_size: int, obs_dim: int, act_dim: int, generator: torch.Generator
) -> TensorDict:
    shape = (k, batch_size, HORIZON)
    dt = torch.rand(*shape, 1, generator=generator) * 0.1 + 0.01
    return TensorDict(
        {
            "observation": torch.randn(*shape, obs_dim, generator=generator),
            "action": torch.rand(*shape, act_dim, generator=generator) * 2 - 1,
            "dt": dt,
            "next": {
                "observation": torch.randn(*shape, obs_dim, generator=generator),
                "reward": torch.randn(*shape, 1, generator=generator),
                "terminated": torch.zeros(*shape, 1, dtype=torch.bool),
                "dt": dt,
            },
        },
        list(shape),
    )


def _load() -> str:
    return " ".join(f"{value:.2f}" for value in os.getloadavg())


def _bytes_per_seed(stacked: StackedTAWM) -> tuple[int, int]:
    """One seed's share of the stack: (parameters and buffers, optimizer state) in bytes."""
    tensors = [*stacked.params.values(), *stacked.buffers.values()]
    weights = sum(t.numel() * t.element_size() for t in tensors)
    state = sum(
        value.numel() * value.element_size()
        for optimizer in (stacked.optimizer_model, stacked.optimizer_actor)
        for entry in optimizer.state.values()
        for value in entry.values()
        if torch.is_tensor(value) and value.ndim > 0  # Adam's step counts are shared scalars
    )
    return weights // stacked.num_seeds, state // stacked.num_seeds


def _profile(stacked: StackedTAWM, batches: list[TensorDict]) -> str:
    """Milliseconds per update in each labelled region of StackedTAWM.update."""
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        start = time.perf_counter()
        for batch in batches:
            stacked.update(batch)
        total = (time.perf_counter() - start) * 1e3 / len(batches)
    spent = {event.key: event.cpu_time_total for event in prof.key_averages()}
    parts = [
        f"{region} {spent.get(f'StackedTAWM.{region}', 0.0) / 1e3 / len(batches):.1f}"
        for region in REGIONS
    ]
    return f"{', '.join(parts)} of {total:.1f} ms per update (under the profiler)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--updates", type=int, default=10, help="updates per measurement")
    parser.add_argument("--preset", default="cpu", choices=sorted(PRESETS))
    parser.add_argument("--task", default="pendulum", choices=sorted(TASKS))
    parser.add_argument(
        "--profile", type=int, default=8, help="the K whose stacked time is broken down (0: none)"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    obs_dim, act_dim = TASKS[args.task]
    batch_size = PRESETS[args.preset].batch_size
    print(
        f"preset {args.preset!r}, {args.task} sizes (obs {obs_dim}, act {act_dim}), batch "
        f"{batch_size} x horizon {HORIZON}, 1 thread, {args.updates} updates x {args.reps} reps "
        f"(median), eager (no fused kernels: docs/batched-seeds.md); load average at start "
        f"{_load()} ({os.cpu_count()} CPUs)"
    )
    print(
        f"{'K':>3} {'solo seed-upd/s':>16} {'stacked seed-upd/s':>19} {'stacked/solo':>13} "
        f"{'weights B/seed':>15} {'optim B/seed':>13} {'peak RSS MiB':>13}"
    )
    generator = torch.Generator().manual_seed(0)
    breakdown = None
    for k in args.ks:
        seeds = list(range(k))
        specs = _specs(obs_dim, act_dim)
        stacked = StackedTAWM.from_seeds(specs, seeds, preset=args.preset)
        solo = []
        for seed in seeds:
            torch.manual_seed(seed)
            parts = make_tawm(specs, preset=args.preset)
            stepper = TdMpc2OptimizationStepper(parts.loss, *parts.optimizers())
            trainer = SimpleNamespace(loss_module=parts.loss, clip_grad_norm=True, clip_norm=20.0)
            solo.append((stepper, trainer))
        batches = [_batch(k, batch_size, obs_dim, act_dim, generator) for _ in range(args.updates)]
        stacked.update(batches[0])  # warm-up of both
        for index, (stepper, trainer) in enumerate(solo):
            stepper.step(trainer, batches[0][index])
        times = {"solo": [], "stacked": []}
        for _ in range(args.reps):
            start = time.perf_counter()
            for batch in batches:
                for index, (stepper, trainer) in enumerate(solo):
                    stepper.step(trainer, batch[index])
            times["solo"].append(time.perf_counter() - start)
            start = time.perf_counter()
            for batch in batches:
                stacked.update(batch)
            times["stacked"].append(time.perf_counter() - start)
        rate = {name: k * args.updates / statistics.median(ts) for name, ts in times.items()}
        weights, state = _bytes_per_seed(stacked)
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
        print(
            f"{k:>3} {rate['solo']:>16.1f} {rate['stacked']:>19.1f} "
            f"{rate['stacked'] / rate['solo']:>12.2f}x {weights:>15,} {state:>13,} {rss:>13.0f}"
        )
        if k == args.profile:
            breakdown = (
                f"where the stacked update's time goes at K = {k}: {_profile(stacked, batches)}"
            )
    if breakdown is not None:
        print(breakdown)
    print(f"load average at end {_load()}")


if __name__ == "__main__":
    main()
