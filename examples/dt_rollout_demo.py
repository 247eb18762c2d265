"""Roll an environment out at several Δt and print what the simulator saw.

A first look at :class:`~torchrl_tawm.VariableDtTransform`: for each Δt the
same physical span (``--time`` seconds) is simulated with random actions, and
the script prints the number of decisions, the Δt written under ``"dt"``, the
simulator's own clock and the time-averaged reward.

    python examples/dt_rollout_demo.py --env Pendulum-v1 --dts 0.01 0.05 0.2
    python examples/dt_rollout_demo.py --env InvertedPendulum-v5 --dts 0.004 0.04 0.1
"""

from __future__ import annotations

import argparse

import torch
from torchrl.envs import GymEnv, TransformedEnv

from torchrl_tawm import FixedDt, VariableDtTransform


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="Pendulum-v1")
    parser.add_argument("--dts", type=float, nargs="+", default=[0.01, 0.02, 0.05, 0.1, 0.2])
    parser.add_argument("--time", type=float, default=5.0, help="physical seconds per episode")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    env = TransformedEnv(
        GymEnv(args.env, max_episode_steps=100_000),
        VariableDtTransform(FixedDt(args.dts[0]), max_time=args.time),
    )
    sim = env.base_env._env.unwrapped
    print(f"{args.env}: adapter {type(env.transform._bound_adapter()).__name__}")
    print(
        f"{'dt [s]':>8} {'decisions':>10} {'dt key':>8} {'simulated [s]':>14} {'mean reward':>12}"
    )
    for dt in args.dts:
        env.transform.set_dt(dt)
        env.set_seed(args.seed)
        td = env.rollout(100_000, break_when_any_done=True)
        clock = getattr(getattr(sim, "data", None), "time", None)
        clock = len(td) * float(sim.dt) if clock is None else clock
        print(
            f"{dt:8.4f} {len(td):10d} {td['dt'][0].item():8.4f} {clock:14.4f} "
            f"{td['next', 'reward'].mean().item():12.4f}"
        )
    torch.set_printoptions(precision=4)


if __name__ == "__main__":
    main()
