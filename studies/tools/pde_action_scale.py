"""What actions of a given size cost on the PDE tasks: the measurement behind "why nothing beats zero".

    python studies/tools/pde_action_scale.py --out results/pde/action-scale

On Burgers, Allen-Cahn and Wave the reward is ``−(xᵀQx + aᵀRa)`` (``Q = R = I``), the
actuators' ``B`` does not scale with Δt (control-gym's), and on Wave nothing dissipates. This
runs each task's episodes (the env config's ``eval_dts`` and episode lengths, the development
initial states, 10 episodes) under open-loop actions of known size: none, Gaussian noise of
standard deviation σ clipped to the action bounds (MPPI's exploration is Gaussian; 0.05 is
TD-MPC2's smallest std), and uniform actions in [-1, 1] (what the seed phase collects). For each
it writes the return and how it splits into the state's cost and the actions' own cost, and the
state's cost on the last decision against the first (what the actions did to the energy that
the next decisions pay for), and the share of decisions whose discounted value (the recipe's
discount) lies beyond the largest the critic's two-hot bins represent (``symexp(vmax)``), to
``<out>/action_scale.csv``, a table ``<out>/action_scale.md``
and a plot ``<out>/action_scale.png``.
"""

from __future__ import annotations

import argparse
import csv
import inspect
import math
import sys
import time
from pathlib import Path

import torch
from tensordict import TensorDictBase

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.config import compose_config, episode_seed  # noqa: E402
from recipe.envs import episode_steps, make_env  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402

from torchrl_tawm import FixedDt, make_q_ensemble, tdmpc2_discount  # noqa: E402
from torchrl_tawm.episodes import closing  # noqa: E402

TASKS = ("pde-wave", "pde-burgers", "pde-allen-cahn")
#: the action policies: (name, σ of the Gaussian, or "uniform", or 0 for no action)
POLICIES = (("zero", 0.0), ("gauss-0.05", 0.05), ("gauss-0.2", 0.2), ("uniform", "uniform"))
FIELDS = (
    "env",
    "policy",
    "dt",
    "episodes",
    "steps",
    "return",
    "time_avg_reward",
    "state_cost",
    "action_cost",
    "first_state_cost",
    "last_state_cost",
    "value_beyond_support",
)


def noise_policy(scale: float | str, low: torch.Tensor, high: torch.Tensor, seed: int):
    """Open-loop actions of a known size, from a generator of their own (seeded)."""
    generator = torch.Generator().manual_seed(seed)

    def policy(tensordict: TensorDictBase) -> TensorDictBase:
        shape = (*tensordict.batch_size, *low.shape[-1:])
        if scale == "uniform":
            u = torch.rand(shape, generator=generator)
            action = low + (high - low) * u
        else:
            action = (scale * torch.randn(shape, generator=generator)).clamp(low, high)
        return tensordict.set("action", action.to(low.dtype))

    return policy


def value_support() -> float:
    """The largest |value| the critic's two-hot bins represent: ``symexp(vmax)``."""
    vmax = inspect.signature(make_q_ensemble).parameters["vmax"].default
    return math.expm1(vmax)


def cost_to_go(reward: torch.Tensor, discount: float) -> torch.Tensor:
    """Discounted return from each decision to the episode's end, ``[..., steps]``.

    Examples:
        >>> cost_to_go(torch.tensor([1.0, 1.0, 1.0]), 0.5)
        tensor([1.7500, 1.5000, 1.0000])
    """
    out, running = torch.empty_like(reward), torch.zeros_like(reward[..., 0])
    for t in range(reward.shape[-1] - 1, -1, -1):
        running = reward[..., t] + discount * running
        out[..., t] = running
    return out


def measure(task: str, dt: float, scale: float | str, episodes: int, seed: int) -> dict:
    """One cell: ``episodes`` episodes of ``task`` at ``dt`` under actions of size ``scale``."""
    cfg = compose_config([f"env={task}", f"num_envs={episodes}"])
    steps = episode_steps(cfg, dt)
    # the recipe's discount: TD-MPC2's heuristic for an episode at the task's default Δt
    discount = tdmpc2_discount(episode_steps(cfg, float(cfg.env.default_dt)))
    with closing(make_env(cfg, FixedDt(dt), seed)) as env:
        spec = env.action_spec
        low, high = (
            spec.space.low.reshape(-1)[: spec.shape[-1]],
            spec.space.high.reshape(-1)[: spec.shape[-1]],
        )
        policy = noise_policy(scale, low, high, seed)
        td = env.rollout(steps, policy, break_when_any_done=False)
    reward = td["next", "reward"].squeeze(-1).double()  # [episodes, steps]
    action_cost = td["action"].double().square().sum(-1)  # R = I, the clipped action
    state_cost = -reward - action_cost
    return {
        "env": task,
        "policy": "zero"
        if scale == 0
        else (f"gauss-{scale:g}" if scale != "uniform" else "uniform"),
        "dt": dt,
        "episodes": episodes,
        "steps": steps,
        "return": round(float(reward.sum(-1).mean()), 4),
        "time_avg_reward": round(float(reward.mean()), 4),
        "state_cost": round(float(state_cost.sum(-1).mean()), 4),
        "action_cost": round(float(action_cost.sum(-1).mean()), 4),
        "first_state_cost": round(float(state_cost[:, 0].mean()), 6),
        "last_state_cost": round(float(state_cost[:, -1].mean()), 6),
        # the share of decisions whose value target lies beyond what the critic represents
        "value_beyond_support": round(
            float((cost_to_go(reward, discount).abs() > value_support()).double().mean()), 4
        ),
    }


def _number(value: str) -> float | int | str:
    """A CSV cell back as the number it was written from."""
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def markdown(rows: list[dict]) -> str:
    lines = []
    for task in dict.fromkeys(r["env"] for r in rows):
        lines += [
            f"### {task}",
            "",
            "| Δt [s] | policy | decisions | reward per decision | return | state cost | "
            "action cost | state cost, last / first decision | values beyond the critic's bins |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in (r for r in rows if r["env"] == task):
            growth = r["last_state_cost"] / r["first_state_cost"]
            lines.append(
                f"| {r['dt']:g} | {r['policy']} | {r['steps']} | {r['time_avg_reward']:.2f} | "
                f"{r['return']:.1f} | {r['state_cost']:.1f} | "
                f"{r['action_cost']:.1f} | {growth:.2f} | {100 * r['value_beyond_support']:.0f} % |"
            )
        lines.append("")
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(r["env"] for r in rows))
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.2 * len(tasks), 3.6), dpi=120, squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for policy, _ in POLICIES:
            cells = [r for r in rows if r["env"] == task and r["policy"] == policy]
            costs = [-r["time_avg_reward"] for r in cells]
            ax.plot([r["dt"] for r in cells], costs, "o-", label=policy)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("Δt [s]")
        ax.set_ylabel("cost per decision (−reward)")
        ax.set_title(task)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--episode-set", default="dev")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be positive, got {args.episodes}.")
    try:
        seed = episode_seed(args.episode_set)
    except ValueError as err:
        parser.error(str(err))
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "action_scale.csv"
    # cells already measured (a run that stopped) are kept: each cell is appended when done
    done: dict[tuple, dict] = {}
    if path.exists():
        with path.open() as file:
            for row in csv.DictReader(file):
                done[row["env"], row["policy"], float(row["dt"]), int(row["episodes"])] = row
    else:
        with path.open("w", newline="") as file:
            csv.DictWriter(file, fieldnames=FIELDS).writeheader()
    start, rows = time.time(), []
    for task in args.tasks:
        for dt in compose_config([f"env={task}"]).env.eval_dts:
            for name, scale in POLICIES:
                key = (task, name, float(dt), args.episodes)
                if key in done:
                    rows.append({k: _number(v) for k, v in done[key].items()})
                    continue
                rows.append(measure(task, float(dt), scale, args.episodes, seed))
                with path.open("a", newline="") as file:
                    csv.DictWriter(file, fieldnames=FIELDS).writerow(rows[-1])
                print(f"{task} Δt={dt:g} {name}: return {rows[-1]['return']:.1f}", flush=True)
    command = command_line(__file__, argv)
    text = f"# Open-loop actions of known size on the PDE tasks\n\nCommand: `{command}`\n\n"
    text += (
        f"Commit: `{current_commit()}`. Wall time: {time.time() - start:.0f} s (this run; cells "
        "kept from an earlier one not counted).\n\n"
    )
    text += markdown(rows)
    (args.out / "action_scale.md").write_text(text)
    plot(rows, args.out / "action_scale.png")
    print(f"wrote {args.out}/action_scale.csv, .md and .png")


if __name__ == "__main__":
    main()
