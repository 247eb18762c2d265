"""The controllers that learn nothing: a task's Δt sweep of zero or random actions.

    python studies/tools/reference_sweep.py env=pde-wave --out results/pde-wave/dev-seeds/runs --episodes 10
    python studies/tools/reference_sweep.py --policy random --dts 0.05 --out runs/random

Two references a learned controller is read against. ``zero`` applies no force: on the
PDE tasks (reward ``−(xᵀQx + aᵀRa)``) it keeps the uncontrolled state's cost, and a
learned controller is only doing something useful where it gets more. ``random`` draws
each action uniformly from the action spec (seeded with the episode): the floor from
which each env config's margin ``margin`` is measured (docs/results.md, "How a claim is
judged"). The sweep runs with the evaluation's protocol (``recipe.sweep.run_agents``, as
``evaluate.py``: the env config's ``eval_dts`` and episode lengths, the same
``--episode-set``, so the same initial states) and writes ``<out>/<name>.csv`` (model
``zero-action`` or ``random-action``, role ``reference``, seed 0), to merge into a
study's report with ``merge_sweeps.py`` (the verdict reports references beside the
comparison, never as one of its sides).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import RandomPolicy

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.config import compose_config, episode_sets  # noqa: E402
from recipe.envs import make_env  # noqa: E402
from recipe.study import command_line  # noqa: E402
from recipe.sweep import recording, run_agents  # noqa: E402

from torchrl_tawm import FixedDt, SweepAgent, read_csv  # noqa: E402
from torchrl_tawm.episodes import closing  # noqa: E402

#: each reference's model name in the sweep's records
REFERENCES = {"zero": "zero-action", "random": "random-action"}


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
    parser.add_argument(
        "--policy", choices=sorted(REFERENCES), default="zero", help="no force, or random actions"
    )
    parser.add_argument(
        "--episode-set", choices=episode_sets(), default="dev", help="evaluate.py's"
    )
    parser.add_argument("--name", default=None, help="the CSV's name (default: the model's)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. env=pde-wave")
    args = parser.parse_intermixed_args(argv)
    if args.episodes < 1 or args.num_envs < 1:
        parser.error(f"--episodes and --num-envs must be positive, got {args.episodes}, "
                     f"{args.num_envs}")  # fmt: skip
    cfg = compose_config(args.overrides)
    eval_dts = [float(dt) for dt in (cfg.env.eval_dts if args.dts is None else args.dts)]
    model = REFERENCES[args.policy]
    name = args.name or model
    # the sweep's environments, as run_agents builds them: the random policy draws for each
    with closing(
        make_env(cfg, FixedDt(eval_dts[0]), 0, num_envs=min(args.num_envs, args.episodes))
    ) as probe:
        probe.reset()  # a batched environment closes only once started
        action_shape, action_spec = probe.action_spec_unbatched.shape, probe.full_action_spec
    # torch's generator, seeded by the sweep per batch of episodes, draws the random actions
    policy = (
        zero_action_policy(action_shape) if args.policy == "zero" else RandomPolicy(action_spec)
    )
    agent = SweepAgent(model, lambda dt: policy, "reference", role="reference")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with recording(out / f"{name}.csv") as save:
        run_agents(
            cfg,
            [agent],
            eval_dts,
            episodes=args.episodes,
            num_envs=args.num_envs,
            episode_set=args.episode_set,
            on_record=save,
        )
    command = command_line(__file__, argv)
    print(f"wrote {out / name}.csv ({len(read_csv(out / f'{name}.csv'))} episodes): {command}")


if __name__ == "__main__":
    main()
