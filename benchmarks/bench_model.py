"""Speed of TAWM's world model, planner and loss against TorchRL's TD-MPC2, in one run.

Compares, at the same sizes (presets ``cpu`` and ``1M``), with the same thread
count (2 by default):

- one update (``TdMpc2OptimizationStepper.step``, horizon 3) with
  ``TAWMLoss`` (Euler, then paper RK4) against ``TdMpc2Loss``;
- one plan for one environment, ``TAWMPlanner`` (Euler) against
  ``TdMpc2Planner``;
- one plan for 8 environments at once against ``TdMpc2Planner`` (which loops);
- environment steps per second of a training loop at the ``cpu`` preset:
  Pendulum-v1 step + one single-environment plan + one update per step, on one
  thread as the recipe runs this preset (``examples/recipe/runtime.py``, ``SINGLE_THREAD_PRESETS``).

Measurements of the compared pieces are interleaved and the median is kept,
which damps the noise of a shared machine. Run from the repository root::

    python benchmarks/bench_model.py [--threads 2] [--reps 5] [--presets cpu 1M]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from types import SimpleNamespace

import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import TdMpc2Planner
from torchrl.objectives import TdMpc2Loss
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper
from torchrl.trainers.algorithms.configs.modules import (
    _make_tdmpc2_policy_prior,
    _make_tdmpc2_q_ensemble,
    _make_tdmpc2_world_model,
)

from torchrl_tawm import PRESETS, make_tawm

OBS_DIM, ACT_DIM, HORIZON = 3, 1, 3  # Pendulum-v1's sizes


def _specs() -> SimpleNamespace:
    return SimpleNamespace(
        observation_spec=Composite(observation=Unbounded(OBS_DIM), dt=Unbounded(1)),
        full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(ACT_DIM,))),
    )


def _upstream(preset: str):
    p = PRESETS[preset]
    wm = _make_tdmpc2_world_model(
        observation_dim=OBS_DIM,
        action_dim=ACT_DIM,
        latent_dim=p.latent_dim,
        encoder_dim=p.encoder_dim,
        mlp_dim=p.mlp_dim,
    )
    q = _make_tdmpc2_q_ensemble(
        latent_dim=p.latent_dim, action_dim=ACT_DIM, mlp_dim=p.mlp_dim, num_q=p.num_q
    )
    pi = _make_tdmpc2_policy_prior(latent_dim=p.latent_dim, action_dim=ACT_DIM, mlp_dim=p.mlp_dim)
    planner = TdMpc2Planner(
        wm,
        pi,
        q,
        horizon=HORIZON,
        discount=0.99,
        num_samples=p.num_samples,
        num_elites=p.num_elites,
        num_pi_trajs=p.num_pi_trajs,
        iterations=p.iterations,
    )
    loss = TdMpc2Loss(wm, pi, q, horizon=HORIZON, discount=0.99)
    return SimpleNamespace(
        world_model=wm, policy_prior=pi, q_ensemble=q, planner=planner, loss=loss
    )


def _stepper(parts) -> tuple[TdMpc2OptimizationStepper, SimpleNamespace]:
    model = list(parts.world_model.parameters()) + list(
        parts.q_ensemble.q_params.values(True, True)
    )
    stepper = TdMpc2OptimizationStepper(  # the same Adam (fused, as TAWMParts.optimizers) for both
        parts.loss,
        torch.optim.Adam(model, lr=3e-4, fused=True),
        torch.optim.Adam(parts.policy_prior.parameters(), lr=3e-4, fused=True),
    )
    trainer = SimpleNamespace(loss_module=parts.loss, clip_grad_norm=True, clip_norm=20.0)
    return stepper, trainer


def _batch(batch_size: int) -> TensorDict:
    dt = torch.full((batch_size, HORIZON, 1), 0.05)
    return TensorDict(
        {
            "observation": torch.randn(batch_size, HORIZON, OBS_DIM),
            "action": torch.rand(batch_size, HORIZON, ACT_DIM) * 2 - 1,
            "dt": dt,
            "next": {
                "observation": torch.randn(batch_size, HORIZON, OBS_DIM),
                "reward": torch.randn(batch_size, HORIZON, 1),
                "terminated": torch.zeros(batch_size, HORIZON, 1, dtype=torch.bool),
                "dt": dt,
            },
        },
        batch_size=[batch_size, HORIZON],
    )


def _obs(num_envs: int) -> TensorDict:
    return TensorDict(
        {
            "observation": torch.randn(num_envs, OBS_DIM),
            "dt": torch.full((num_envs, 1), 0.05),
            "is_init": torch.zeros(num_envs, 1, dtype=torch.bool),
        },
        batch_size=[num_envs],
    )


def _interleaved(
    fns: dict[str, Callable[[], object]], reps: int, warmup: int = 1
) -> dict[str, float]:
    """Median seconds of each callable, measured in turn ``reps`` times."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    for rep in range(warmup + reps):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            if rep >= warmup:
                times[name].append(time.perf_counter() - start)
    return {name: statistics.median(values) for name, values in times.items()}


def bench_preset(preset: str, reps: int) -> list[tuple[str, float, float, str]]:
    batch_size = PRESETS[preset].batch_size
    torch.manual_seed(0)
    upstream = _upstream(preset)
    euler = make_tawm(_specs(), preset=preset, integrator="euler", discount=0.99)
    rk4 = make_tawm(_specs(), preset=preset, integrator="rk4", discount=0.99)
    rows = []

    batch = _batch(batch_size)
    steppers = {
        name: _stepper(parts) for name, parts in (("up", upstream), ("euler", euler), ("rk4", rk4))
    }
    t = _interleaved(
        {name: (lambda s=s, tr=tr: s.step(tr, batch)) for name, (s, tr) in steppers.items()}, reps
    )
    rows.append((f"{preset}: update, batch {batch_size} (Euler)", t["up"], t["euler"], "<= 1.15"))
    rows.append((f"{preset}: update, batch {batch_size} (RK4)", t["up"], t["rk4"], "stated"))

    with set_exploration_type(ExplorationType.RANDOM):
        t = _interleaved(
            {"up": lambda: upstream.planner(_obs(1)), "euler": lambda: euler.planner(_obs(1))}, reps
        )
        rows.append((f"{preset}: plan, 1 env (Euler)", t["up"], t["euler"], "<= 1.15"))
        t8 = _interleaved(
            {"up": lambda: upstream.planner(_obs(8)), "euler": lambda: euler.planner(_obs(8))},
            max(2, reps // 2),
        )
        target = "<= 0.5" if preset == "cpu" else "<= 0.8"
        rows.append((f"{preset}: plan, 8 envs (Euler, batched)", t8["up"], t8["euler"], target))
    return rows


def bench_training_loop(preset: str = "cpu", steps: int = 40) -> tuple[float, float]:
    """Environment steps per second: Pendulum step + one plan + one update per step.

    Runs on one thread, as the recipe runs the ``tiny`` and ``cpu`` presets, and
    returns the rate by wall-clock time and by this process's CPU time (the latter
    discounts other jobs on a shared machine).
    """
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the recipe's default for this preset: faster than two
    try:
        return _training_loop(preset, steps)
    finally:
        torch.set_num_threads(threads)


def _training_loop(preset: str, steps: int) -> tuple[float, float]:
    from torchrl.envs import GymEnv

    torch.manual_seed(0)
    parts = make_tawm(_specs(), preset=preset, integrator="euler", episode_length=200)
    stepper = TdMpc2OptimizationStepper(parts.loss, *parts.optimizers())  # the recipe's
    trainer = SimpleNamespace(loss_module=parts.loss, clip_grad_norm=True, clip_norm=20.0)
    batch = _batch(PRESETS[preset].batch_size)
    env = GymEnv("Pendulum-v1")
    td = env.reset()
    td["dt"] = torch.full((1,), 0.05)
    td["is_init"] = torch.ones(1, dtype=torch.bool)

    def one_step(td):
        with set_exploration_type(ExplorationType.RANDOM):
            parts.planner(td)
        td["action"] = td["action"] * 2.0  # Pendulum's torque is in [-2, 2]
        td = env.step(td)
        stepper.step(trainer, batch)  # stands in for a replay sample of the same size
        nxt = td["next"].exclude("reward", "done", "terminated", "truncated")
        nxt["dt"] = torch.full((1,), 0.05)
        nxt["is_init"] = torch.zeros(1, dtype=torch.bool)
        nxt["_tdmpc2_prev_mean"] = td["next", "_tdmpc2_prev_mean"]
        return nxt

    td = one_step(one_step(td))  # warm-up
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in range(steps):
        td = one_step(td)
    return steps / (time.perf_counter() - start), steps / (time.process_time() - cpu_start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--presets", nargs="+", default=["cpu", "1M"])
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    rows = []
    for preset in args.presets:
        rows += bench_preset(preset, args.reps)
    print(f"torch threads: {args.threads}; medians of {args.reps} interleaved runs")
    print(f"{'measurement':44s} {'upstream ms':>12s} {'TAWM ms':>10s} {'ratio':>7s}  target")
    for name, up, ours, target in rows:
        print(f"{name:44s} {up * 1e3:12.1f} {ours * 1e3:10.1f} {ours / up:7.2f}  {target}")
    if "cpu" in args.presets:
        wall, cpu = bench_training_loop("cpu")
        print(
            f"cpu preset training loop (env step + plan + update, 1 thread): {wall:.1f} steps/s "
            f"wall, {cpu:.1f} steps/s of process CPU time  (>= 20)"
        )


if __name__ == "__main__":
    main()
