"""Collection throughput of the recipe's collectors: environment steps per second, and one weight sync.

Collects with the ``cpu`` preset's planner (untrained weights: planning costs the same) on
Pendulum (Δt 0.05 s) and on Burgers at a large Δt (0.5 s, where each decision integrates
the PDE for half a second), with each of the ``collector`` group's setups, as the training
recipe builds them (``recipe.collectors.make_collector``):

- ``single-1``: TorchRL's ``Collector``, one environment (the recipe's default);
- ``single-2``: one ``Collector`` over 2 environments (a ``SerialEnv``, or the PDE's batch);
- ``multi-1`` / ``multi-2``: ``MultiSyncCollector``, 1 or 2 worker processes of one environment;
- ``ray-1`` / ``ray-2``: ``RayCollector`` (sync), 1 or 2 Ray actors of one environment, on a
  local Ray started here (3 logical CPUs: one per actor; the machine's cores are shared).

The setups run side by side, in rounds of ``--steps`` steps each in rotating order; each
setup's best round is kept (the one the machine's other load disturbed least) and its worst
is shown. It prints each setup's steps per second and its ratio to ``single-1``;
the per-worker rate (the 1-worker setups: one worker with its messaging, the number to
multiply by the cores of a larger machine); and the time of one weight sync
(``update_policy_weights_`` with the planner's weights, as the trainer's hook sends them
after each batch), with the time of one batch it is paid for. Beside the wall-clock rates,
which a shared machine's load disturbs, it prints the CPU time per step of the training
process and of the ``multi`` workers (from ``/proc``): the load changes them less, and a
free core runs one worker at about ``1000 / (worker cpu ms per step)`` steps/s.

Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_collectors.py --rounds 3 --steps 96 --pde-steps 32
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import torch
from tensordict import TensorDict

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

from recipe.collectors import frames_per_batch, local_ray_options, make_collector  # noqa: E402
from recipe.config import compose_config  # noqa: E402
from recipe.envs import make_env, make_sampler  # noqa: E402
from recipe.models import make_model  # noqa: E402
from recipe.runtime import configure_torch, seed_everything  # noqa: E402

#: task -> the overrides of its env config (a fixed Δt: every setup steps alike), and the
#: argument giving its number of timed steps
TASKS = {
    "pendulum (dt 0.05 s)": (["env=pendulum", "dt=fixed"], "steps"),
    "pde-burgers (dt 0.5 s)": (["env=pde-burgers", "dt=fixed", "env.default_dt=0.5"], "pde_steps"),
}
#: setup -> (collector overrides, environments per collector)
SETUPS = {
    "single-1": (["collector=single"], 1),
    "single-2": (["collector=single"], 2),
    "multi-1": (["collector=multi", "collector.workers=1"], 1),
    "multi-2": (["collector=multi", "collector.workers=2"], 1),
    "ray-1": (["collector=ray", "collector.workers=1"], 1),
    "ray-2": (["collector=ray", "collector.workers=2"], 1),
}


def _worker_cpu_seconds(collector) -> float | None:
    """CPU seconds the worker processes of a ``MultiSyncCollector`` have used (Linux), else None."""
    procs = getattr(collector, "procs", None)
    if not procs or not Path("/proc").is_dir():
        return None
    ticks = 0
    for proc in procs:
        fields = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        ticks += int(fields[11]) + int(fields[12])  # utime, stime
    return ticks / os.sysconf("SC_CLK_TCK")


class Setup:
    """One setup's collector, built as the recipe builds it, kept running between rounds."""

    def __init__(self, overrides: list[str], steps: int, rounds: int) -> None:
        cfg = compose_config(["model.preset=cpu", *overrides])
        configure_torch(cfg.threads, cfg.model.preset)
        seed_everything(0)
        env = make_env(cfg, make_sampler(cfg, 0), 0)
        self.planner = make_model(cfg, env).planner
        env.append_transform(self.planner.make_tensordict_primer())
        num_envs = int(env.batch_size.numel()) if len(env.batch_size) else 1
        self.batch = frames_per_batch(cfg, num_envs)
        self.batches = max(1, -(-steps // self.batch))
        self.collector = make_collector(
            cfg,
            env,
            self.planner,
            frames_per_batch=self.batch,
            total_frames=self.batch * (self.batches * rounds + 1),
            init_random_frames=0,
        )
        self.iterator = iter(self.collector)
        next(self.iterator)  # warm-up: worker start, first planning

    def measure(self, syncs: int) -> dict[str, float]:
        """Steps per second over one round of batches, and the median time of one weight sync."""
        start, cpu, workers = (
            time.perf_counter(),
            time.process_time(),
            _worker_cpu_seconds(self.collector),
        )
        for _ in range(self.batches):
            next(self.iterator)
        elapsed = time.perf_counter() - start
        cpu = time.process_time() - cpu
        if workers is not None:
            workers = _worker_cpu_seconds(self.collector) - workers
        steps = self.batches * self.batch
        weights = TensorDict.from_module(self.planner)
        sync = []
        for _ in range(syncs):
            tick = time.perf_counter()
            self.collector.update_policy_weights_(weights)
            sync.append(time.perf_counter() - tick)
        return {
            # CPU per step: of the training process, and of all worker processes (multi only;
            # the single collector plans and steps in the training process)
            "cpu_ms": 1000 * cpu / steps,
            "worker_cpu_ms": float("nan") if workers is None else 1000 * workers / steps,
            "steps_per_s": steps / elapsed,
            "batch_s": elapsed / self.batches,
            "sync_ms": 1000 * sorted(sync)[len(sync) // 2],
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=96, help="timed Pendulum steps per round")
    parser.add_argument("--pde-steps", type=int, default=32, help="timed Burgers steps per round")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (best kept)")
    parser.add_argument("--syncs", type=int, default=20, help="weight syncs timed per round")
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--setups", nargs="*", default=list(SETUPS), choices=list(SETUPS))
    args = parser.parse_args()

    if any(name.startswith("ray") for name in args.setups):
        import ray

        # a logical CPU for each actor of ray-1 and ray-2, which run side by side
        ray.init(num_cpus=3, **local_ray_options())
    torch.set_num_threads(1)
    for task in args.tasks:
        task_overrides, steps_arg = TASKS[task]
        steps = getattr(args, steps_arg)
        setups = {}
        for name in args.setups:
            overrides, num_envs = SETUPS[name]
            setups[name] = Setup(
                [*task_overrides, *overrides, f"num_envs={num_envs}"], steps, args.rounds
            )
        # rounds in rotating order; each setup's best round is the one the machine's other
        # load disturbed least
        rounds: dict[str, list[dict[str, float]]] = {name: [] for name in setups}
        names = list(setups)
        for r in range(args.rounds):
            for name in names[r % len(names) :] + names[: r % len(names)]:
                rounds[name].append(setups[name].measure(args.syncs))
        for setup in setups.values():
            setup.collector.shutdown()
        results = {
            name: {
                "steps_per_s": max(x["steps_per_s"] for x in runs),
                "batch_s": min(x["batch_s"] for x in runs),
                "sync_ms": min(x["sync_ms"] for x in runs),
                "worst": min(x["steps_per_s"] for x in runs),
                "cpu_ms": min(x["cpu_ms"] for x in runs),
                "worker_cpu_ms": min(x["worker_cpu_ms"] for x in runs),
            }
            for name, runs in rounds.items()
        }
        base = results.get("single-1", next(iter(results.values())))["steps_per_s"]
        print(
            f"\n{task}: best of {args.rounds} rounds of {steps} steps, cpu preset planner",
            flush=True,
        )
        print(
            f"{'setup':<10} {'steps/s':>8} {'ratio':>6} {'worst':>6} {'batch s':>8} "
            f"{'sync ms':>8} {'cpu ms/step':>11} {'worker cpu ms/step':>18}"
        )
        for name, r in results.items():
            print(
                f"{name:<10} {r['steps_per_s']:8.1f} {r['steps_per_s'] / base:6.2f} "
                f"{r['worst']:6.1f} {r['batch_s']:8.3f} {r['sync_ms']:8.2f} "
                f"{r['cpu_ms']:11.1f} {r['worker_cpu_ms']:18.1f}",
                flush=True,
            )
    if any(name.startswith("ray") for name in args.setups):
        ray.shutdown()


if __name__ == "__main__":
    main()
