"""Updates per second of K seeds stacked (StackedTAWM) against K solo updates, in one run.

For each K, the same K models (``cpu`` preset by default, Pendulum's sizes, horizon 3)
are updated on the same replay batches two ways, measurements interleaved and the
median of ``--reps`` kept: K solo updates of today's code (TorchRL's
``TdMpc2OptimizationStepper`` on each ``TAWMParts``) and one ``StackedTAWM.update``.
Prints seed-updates per second of each and their ratio, on one thread, with the load
average of the machine at the start and the end (it is shared). Run from the repository
root::

    python benchmarks/bench_batched.py [--ks 1 2 4 8] [--reps 5] [--updates 10] [--preset cpu]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from types import SimpleNamespace

import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper

from torchrl_tawm import PRESETS, StackedTAWM, make_tawm

OBS_DIM, ACT_DIM, HORIZON = 3, 1, 3  # Pendulum-v1's sizes


def _specs() -> SimpleNamespace:
    return SimpleNamespace(
        observation_spec=Composite(observation=Unbounded(OBS_DIM), dt=Unbounded(1)),
        full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(ACT_DIM,))),
    )


def _batch(k: int, batch_size: int, generator: torch.Generator) -> TensorDict:
    shape = (k, batch_size, HORIZON)
    dt = torch.rand(*shape, 1, generator=generator) * 0.1 + 0.01
    return TensorDict(
        {
            "observation": torch.randn(*shape, OBS_DIM, generator=generator),
            "action": torch.rand(*shape, ACT_DIM, generator=generator) * 2 - 1,
            "dt": dt,
            "next": {
                "observation": torch.randn(*shape, OBS_DIM, generator=generator),
                "reward": torch.randn(*shape, 1, generator=generator),
                "terminated": torch.zeros(*shape, 1, dtype=torch.bool),
                "dt": dt,
            },
        },
        list(shape),
    )


def _load() -> str:
    return " ".join(f"{value:.2f}" for value in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--updates", type=int, default=10, help="updates per measurement")
    parser.add_argument("--preset", default="cpu", choices=sorted(PRESETS))
    args = parser.parse_args()
    torch.set_num_threads(1)
    batch_size = PRESETS[args.preset].batch_size
    print(
        f"preset {args.preset!r}, Pendulum sizes, batch {batch_size} x horizon {HORIZON}, "
        f"1 thread, {args.updates} updates x {args.reps} reps (median); "
        f"load average at start {_load()} ({os.cpu_count()} CPUs)"
    )
    print(f"{'K':>3} {'solo seed-upd/s':>16} {'stacked seed-upd/s':>19} {'stacked/solo':>13}")
    generator = torch.Generator().manual_seed(0)
    for k in args.ks:
        seeds = list(range(k))
        stacked = StackedTAWM.from_seeds(_specs(), seeds, preset=args.preset)
        solo = []
        for seed in seeds:
            torch.manual_seed(seed)
            parts = make_tawm(_specs(), preset=args.preset)
            stepper = TdMpc2OptimizationStepper(parts.loss, *parts.optimizers())
            trainer = SimpleNamespace(loss_module=parts.loss, clip_grad_norm=True, clip_norm=20.0)
            solo.append((stepper, trainer))
        batches = [_batch(k, batch_size, generator) for _ in range(args.updates)]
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
        print(
            f"{k:>3} {rate['solo']:>16.1f} {rate['stacked']:>19.1f} "
            f"{rate['stacked'] / rate['solo']:>12.2f}x"
        )
    print(f"load average at end {_load()}")


if __name__ == "__main__":
    main()
