"""Collection throughput of the recipe's collectors: environment steps per second, and one weight sync.

Collects with the ``cpu`` preset's planner (untrained weights: planning costs the same) on
Pendulum (Δt 0.05 s) and on Burgers at a large Δt (0.5 s, where each decision integrates
the PDE for half a second), with each of the ``collector`` group's setups, as the training
recipe builds them (``recipe.collectors.make_collector``):

- ``single-1``: TorchRL's ``Collector``, one environment (the recipe's default);
- ``single-2``: one ``Collector`` over 2 environments (a ``SerialEnv``, or the PDE's batch);
- ``multi-1`` / ``multi-2``: ``MultiSyncCollector``, 1 or 2 worker processes of one environment;
- ``ray-1`` / ``ray-2``: ``RayCollector`` (sync), 1 or 2 Ray actors of one environment, on a
  local Ray of 2 CPUs started here.

It prints each setup's steps per second and its ratio to ``single-1``, measured in one run;
the per-worker rate (the 1-worker setups: one worker with its messaging, the number to
multiply by the cores of a larger machine); and the time of one weight sync
(``update_policy_weights_`` with the planner's weights, as the trainer's hook sends them
after each batch), with the time of one batch it is paid for.

Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_collectors.py --steps 192 --pde-steps 64
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch
from tensordict import TensorDict

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

from recipe.collectors import frames_per_batch, make_collector, ray_runtime_env  # noqa: E402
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


def measure(overrides: list[str], steps: int, syncs: int) -> dict[str, float]:
    """Steps per second over ``steps`` planner steps (after one warm-up batch), and sync times."""
    cfg = compose_config(["model.preset=cpu", *overrides])
    configure_torch(cfg.threads, cfg.model.preset)
    seed_everything(0)
    env = make_env(cfg, make_sampler(cfg, 0), 0)
    parts = make_model(cfg, env)
    env.append_transform(parts.planner.make_tensordict_primer())
    num_envs = int(env.batch_size.numel()) if len(env.batch_size) else 1
    batch = frames_per_batch(cfg, num_envs)
    batches = max(1, -(-steps // batch))
    collector = make_collector(
        cfg,
        env,
        parts.planner,
        frames_per_batch=batch,
        total_frames=batch * (batches + 1),
        init_random_frames=0,
    )
    try:
        iterator = iter(collector)
        next(iterator)  # warm-up: worker start, first planning
        start = time.perf_counter()
        for _ in range(batches):
            next(iterator)
        elapsed = time.perf_counter() - start
        weights = TensorDict.from_module(parts.planner)
        sync = []
        for _ in range(syncs):
            tick = time.perf_counter()
            collector.update_policy_weights_(weights)
            sync.append(time.perf_counter() - tick)
    finally:
        collector.shutdown()
    return {
        "steps_per_s": batches * batch / elapsed,
        "batch_s": elapsed / batches,
        "sync_ms": 1000 * sorted(sync)[len(sync) // 2],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=192, help="timed Pendulum steps per setup")
    parser.add_argument("--pde-steps", type=int, default=64, help="timed Burgers steps per setup")
    parser.add_argument("--syncs", type=int, default=20, help="weight syncs timed (median)")
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--setups", nargs="*", default=list(SETUPS), choices=list(SETUPS))
    args = parser.parse_args()

    if any(name.startswith("ray") for name in args.setups):
        import ray

        ray.init(num_cpus=2, include_dashboard=False, runtime_env=ray_runtime_env())
    torch.set_num_threads(1)
    for task in args.tasks:
        task_overrides, steps_arg = TASKS[task]
        steps = getattr(args, steps_arg)
        results = {}
        for name in args.setups:
            overrides, num_envs = SETUPS[name]
            results[name] = measure(
                [*task_overrides, *overrides, f"num_envs={num_envs}"], steps, args.syncs
            )
        base = results.get("single-1", next(iter(results.values())))["steps_per_s"]
        print(f"\n{task}: {steps} steps per setup, cpu preset planner", flush=True)
        print(f"{'setup':<10} {'steps/s':>8} {'ratio':>6} {'batch s':>8} {'sync ms':>8}")
        for name, r in results.items():
            print(
                f"{name:<10} {r['steps_per_s']:8.1f} {r['steps_per_s'] / base:6.2f} "
                f"{r['batch_s']:8.3f} {r['sync_ms']:8.2f}"
            )
    if any(name.startswith("ray") for name in args.setups):
        ray.shutdown()


if __name__ == "__main__":
    main()
