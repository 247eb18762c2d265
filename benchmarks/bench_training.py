"""Where a training step's time goes in the recipe's own loop: Meta-World against Pendulum.

Runs ``recipe.training.TrainingRun`` (the loop ``examples/train.py`` runs: TorchRL's
``TdMpc2Trainer``, its collector and the recipe's hooks) for ``--seed-steps`` random steps, the
burst of as many updates, then ``--steps`` learning steps, once per environment config, and
times, over the learning steps only:

- ``plan``: the planner's forward (MPPI over the model), called by the collector;
- ``simulator``: the innermost environment's ``_step`` (MuJoCo and Meta-World's own code, or
  Gymnasium's Pendulum);
- ``env transforms``: the rest of the environment's step (``VariableDtTransform``, step
  counter, the planner's primer, ...);
- ``update``: ``TdMpc2OptimizationStepper.step`` (TD-MPC2's update on ``TAWMLoss``);
- ``replay sample``: the replay buffer's ``sample``;
- ``other``: what is left of the wall time (the collector's and trainer's own work, the
  buffer's ``extend``, the hooks).

It prints each config's learning steps per second, by wall clock and by this process's CPU
time (the second discounts other jobs on a shared machine), the time per step of each part,
and Meta-World's rate as a ratio to Pendulum's measured in the same run, with the rate a
100k-step Meta-World study needs to fit one core-hour per run (28 steps/s). Run from the
repository root::

    PYTHONPATH=. python benchmarks/bench_training.py --steps 300 --task faucet-open
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

from recipe.config import compose_config  # noqa: E402
from recipe.training import TrainingRun  # noqa: E402

#: the rate at which a 100k-step run takes one hour (issue 27's budget), steps/s
HOUR_PER_100K = 100_000 / 3600


class Calls:
    """Start times, durations and ending process CPU times of the calls :meth:`wrap` times."""

    def __init__(self) -> None:
        self.starts: list[float] = []
        self.durations: list[float] = []
        self.cpu_ends: list[float] = []

    def wrap(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.starts.append(start)
                self.durations.append(time.perf_counter() - start)
                self.cpu_ends.append(time.process_time())

        return timed

    def total_between(self, start: float, end: float) -> float:
        return sum(d for s, d in zip(self.starts, self.durations, strict=True) if start <= s < end)


def innermost(env: Any) -> Any:
    while hasattr(env, "base_env"):
        env = env.base_env
    return env


def measure(overrides: list[str], seed_steps: int, steps: int) -> dict[str, float]:
    """One run of ``seed_steps`` random steps and ``steps`` learning steps; its rates and parts."""
    with tempfile.TemporaryDirectory() as run_dir:
        cfg = compose_config(
            [
                *overrides,
                f"seed_steps={seed_steps}",
                f"total_steps={seed_steps + steps}",
                f"run_dir={run_dir}",
                "log=none",
                "progress=false",
                f"checkpoint.interval={10 * (seed_steps + steps)}",
                "checkpoint.include_replay_buffer=false",
            ]
        )
        run = TrainingRun(cfg)
        parts = {name: Calls() for name in ("plan", "env", "simulator", "update", "sample")}
        cpu_at_plan: list[float] = []
        planner_forward = run.planner.forward

        def plan(*args: Any, **kwargs: Any) -> Any:
            cpu_at_plan.append(time.process_time())
            return planner_forward(*args, **kwargs)

        # instance attributes shadow the methods the collector, trainer and env call
        run.planner.forward = parts["plan"].wrap(plan)
        run.env._step = parts["env"].wrap(run.env._step)
        simulator = innermost(run.env)
        simulator._step = parts["simulator"].wrap(simulator._step)
        run.stepper.step = parts["update"].wrap(run.stepper.step)
        run.replay_buffer.sample = parts["sample"].wrap(run.replay_buffer.sample)
        run.run()
        plans, updates = parts["plan"], parts["update"]
        if not updates.starts:
            raise ValueError(
                f"no update ran: --seed-steps {seed_steps} must fill a replay batch "
                f"({run.replay_buffer.batch_size} transitions) before the learning steps."
            )
        # the learning steps start with the first plan after the seed burst (the collector
        # also runs the policy once when it is built) and end with the last update
        start = min(s for s in plans.starts if s > updates.starts[0])
        end = updates.starts[-1] + updates.durations[-1]
        planned = sum(1 for s in plans.starts if start <= s < end)
        if planned != steps:
            raise RuntimeError(f"expected {steps} plans, one per learning step; timed {planned}")
        cpu = updates.cpu_ends[-1] - cpu_at_plan[plans.starts.index(start)]
    wall = end - start
    per_step = {name: calls.total_between(start, end) / steps for name, calls in parts.items()}
    simulator_time = per_step.pop("simulator")
    per_step["env transforms"] = per_step.pop("env") - simulator_time
    per_step["simulator"] = simulator_time
    per_step["replay sample"] = per_step.pop("sample")
    per_step["other"] = wall / steps - sum(per_step.values())
    return {"wall": steps / wall, "cpu": steps / cpu, **per_step}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="learning steps per config")
    parser.add_argument("--seed-steps", type=int, default=200, help="random steps before them")
    parser.add_argument("--task", default="faucet-open", help="the Meta-World task")
    parser.add_argument("--model", default="tawm-euler", help="a model config (e.g. baseline)")
    args = parser.parse_args()
    configs = {
        "pendulum": ["env=pendulum", f"model={args.model}"],
        f"metaworld {args.task}": ["env=metaworld", f"env.task={args.task}", f"model={args.model}"],
    }
    rows = {name: measure(o, args.seed_steps, args.steps) for name, o in configs.items()}
    names = list(rows)
    print(f"model {args.model}, {args.steps} learning steps after {args.seed_steps} random ones")
    print(f"{'ms per learning step':24s}" + "".join(f"{n:>26s}" for n in names))
    for part in ("plan", "update", "replay sample", "simulator", "env transforms", "other"):
        print(f"{part:24s}" + "".join(f"{rows[n][part] * 1e3:26.2f}" for n in names))
    for key, label in (("wall", "steps/s, wall clock"), ("cpu", "steps/s, process CPU")):
        print(f"{label:24s}" + "".join(f"{rows[n][key]:26.1f}" for n in names))
    reference, metaworld = rows[names[0]], rows[names[1]]
    print(
        f"Meta-World / Pendulum steps/s: {metaworld['wall'] / reference['wall']:.2f} (wall), "
        f"{metaworld['cpu'] / reference['cpu']:.2f} (CPU); "
        f"a 100k-step run in one hour needs >= {HOUR_PER_100K:.1f} steps/s"
    )


if __name__ == "__main__":
    main()
