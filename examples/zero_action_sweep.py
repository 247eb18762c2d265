"""The zero-action reference: a task's Δt sweep of the controller that does nothing.

    python examples/zero_action_sweep.py env=pde-wave --out results/pde-wave/runs --episodes 10

On the PDE tasks the reward is ``−(xᵀQx + aᵀRa)``: a controller that applies no
force keeps the uncontrolled state's cost, and a learned one is only doing something
useful where it gets more than that. This sweep runs zero actions with the
evaluation's protocol (``recipe.sweep.run_agents``, as ``evaluate.py``: the env config's ``eval_dts``
and episode lengths, the same ``--env-seed`` as ``evaluate.py``'s, so the same
initial states and episodes) and writes ``<out>/<name>.csv`` (model ``zero-action``,
integrator ``reference``, seed 0), to merge into a study's report with
``merge_sweeps.py ... --exclude zero-action`` (a reference, not a competitor).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Callable
from pathlib import Path

import torch
from tensordict import TensorDictBase

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recipe.config import compose_config  # noqa: E402
from recipe.envs import make_env  # noqa: E402
from recipe.sweep import run_agents  # noqa: E402

from torchrl_tawm import FixedDt, SweepAgent  # noqa: E402
from torchrl_tawm.evaluation import closing  # noqa: E402
from torchrl_tawm.report import write_csv  # noqa: E402

#: the reference's model name in the sweep's records
ZERO_ACTION = "zero-action"


def zero_action_policy(
    action_shape: torch.Size, action_key: str = "action"
) -> Callable[[TensorDictBase], TensorDictBase]:
    """A policy that writes zeros of ``action_shape`` (per environment) at ``action_key``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> policy = zero_action_policy(torch.Size([8]))
        >>> action = policy(TensorDict(batch_size=[3]))["action"]
        >>> action.shape, bool((action == 0).all())
        (torch.Size([3, 8]), True)
    """

    def policy(tensordict: TensorDictBase) -> TensorDictBase:
        zeros = torch.zeros(*tensordict.batch_size, *action_shape, device=tensordict.device)
        return tensordict.set(action_key, zeros)

    return policy


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--dts", type=float, nargs="+", default=None, help="default: eval_dts")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--num-envs", type=int, default=10, help="episodes run side by side")
    parser.add_argument("--env-seed", type=int, default=12345, help="evaluate.py's default")
    parser.add_argument("--name", default=ZERO_ACTION, help="the CSV's name")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. env=pde-wave")
    args = parser.parse_intermixed_args(argv)
    if args.episodes < 1 or args.num_envs < 1:
        parser.error(f"--episodes and --num-envs must be positive, got {args.episodes}, "
                     f"{args.num_envs}")  # fmt: skip
    cfg = compose_config(args.overrides)
    eval_dts = [float(dt) for dt in (cfg.env.eval_dts if args.dts is None else args.dts)]
    with closing(make_env(cfg, FixedDt(eval_dts[0]), args.env_seed, num_envs=1)) as probe:
        action_shape = probe.action_spec_unbatched.shape
    agent = SweepAgent(ZERO_ACTION, lambda dt: zero_action_policy(action_shape), "reference")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    records: list = []

    def save(record) -> None:
        records.append(record)
        write_csv(records, out / f"{args.name}.csv")

    run_agents(
        cfg,
        [agent],
        eval_dts,
        episodes=args.episodes,
        num_envs=args.num_envs,
        env_seed=args.env_seed,
        on_record=save,
    )
    command = shlex.join(
        ["python", *(sys.argv if argv is None else ["zero_action_sweep.py", *argv])]
    )
    print(f"wrote {out / args.name}.csv ({len(records)} episodes): {command}")


if __name__ == "__main__":
    main()
