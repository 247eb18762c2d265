"""What a trained planner chooses on a PDE task, and what its model and the world say of doing nothing.

    python studies/tools/pde_plan_probe.py RUN [RUN ...] --out DIR [--dts 0.01 0.1 1.0]

At every decision of episodes run with each run's own planner (deterministic, as the sweep
runs it, from the development initial states), three action sequences over the planner's
horizon are scored twice: by the run's model (TD-MPC2's estimate: the discounted rewards the
model predicts over the horizon, then the discounted terminal Q at the policy prior's action)
and by the world (the same sequence played open-loop from a copy of the simulator's state; the
discounted rewards over the horizon). The sequences: what the planner does (the action it
takes, then its fitted mean's later steps), the fitted mean itself, and no action. It also
records how far the action taken lies from the fitted mean (the spread of the elite the action
is drawn from: TD-MPC2 acts on one elite sample, not on the mean). It writes a row per run and
Δt to ``<out>/plan_probe.csv``, how large the actions of each run's training data are (its
replay buffer) to ``<out>/plan_probe_data.csv``, and both as tables (the decisions' means over
runs) to ``<out>/plan_probe.md``, with a plot of how often each prefers no action
(``<out>/plan_probe.png``).

A planner whose model ranks its own plan above no action while the world ranks it below is
misled by its model; one whose model ranks no action first has a search that does not find it.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.config import episode_seed, episode_sets  # noqa: E402
from recipe.coverage import training_data  # noqa: E402
from recipe.envs import episode_steps, make_env, train_dt  # noqa: E402
from recipe.models import load_run  # noqa: E402
from recipe.runtime import configure_torch  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402

from torchrl_tawm import FixedDt  # noqa: E402
from torchrl_tawm.envs.pde import make_pde_env  # noqa: E402
from torchrl_tawm.episodes import closing  # noqa: E402

#: the scored sequences, in the order they are stacked
SEQUENCES = ("taken", "mean", "zero")
MEASURES = ("model_value", "model_reward", "world_reward")
#: an action is "small" below this rms (a quarter of the bound)
SMALL = 0.25
DATA_FIELDS = (
    "run",
    "model",
    "seed",
    "transitions",
    "action_rms",
    "smallest_action_rms",
    "share_small",
)
FIELDS = (
    "run",
    "model",
    "seed",
    "dt",
    "decisions",
    "action_rms",
    "mean_rms",
    "spread_rms",
    *(f"{m}_{s}" for m in MEASURES for s in SEQUENCES),
    "model_prefers_zero",
    "model_reward_prefers_zero",
    "world_prefers_zero",
)


def simulator(env) -> object:
    """The bare PDE environment under a recipe environment's transforms."""
    while isinstance(env, TransformedEnv):
        env = env.base_env
    return env


def model_scores(planner, latent: torch.Tensor, actions: torch.Tensor, dt) -> tuple:
    """The model's value (with the terminal Q) and its discounted reward over the horizon.

    ``latent`` ``[E, S, L]``, ``actions`` ``[E, horizon, S, A]``: both ``[E, S]``.
    """
    rewards, last, discount = planner._rollout(latent, actions, dt)
    value = rewards + discount * planner._terminal_value(last, dt)
    return value.squeeze(-1), rewards.squeeze(-1)


def world_rewards(twin, saved: dict, actions: torch.Tensor, discount) -> torch.Tensor:
    """The world's discounted rewards over the horizon of each sequence, ``[E, S]``."""
    sums = []
    for k in range(actions.shape[2]):
        twin.load_simulator_state(saved)
        total, weight = torch.zeros(actions.shape[0]), 1.0
        for index in range(actions.shape[1]):
            step = twin.step(TensorDict({"action": actions[:, index, k]}, twin.batch_size))
            total = total + weight * step.get(("next", "reward")).reshape(-1)
            weight = weight * discount
        sums.append(total)
    return torch.stack(sums, -1)


def probe(run: str, dt: float, episodes: int, seed: int) -> dict:
    cfg, parts, _ = load_run(run)
    planner = parts.planner
    if cfg.env.kind != "pde":
        raise ValueError(f"{run} was trained on {cfg.env.name!r}: this probe is for the PDE tasks.")
    if float(cfg.env.get("action_limit", 1.0)) != 1.0:
        raise ValueError(f"{run} maps its actions onto ±{cfg.env.action_limit}: probe runs at 1.")
    if not planner.reads_dt and dt != train_dt(cfg):
        raise ValueError(
            f"{run} is a fixed-Δt model (trained at {train_dt(cfg)} s): probe it at that Δt, "
            f"not {dt}."
        )
    OmegaConf.update(cfg, "num_envs", episodes)
    env = make_env(cfg, FixedDt(dt), seed, num_envs=episodes)
    env.append_transform(planner.make_tensordict_primer())
    twin = make_pde_env(cfg.env.task, num_envs=episodes, seed=seed)
    dt_tensor = torch.full((episodes, 1, 1), dt) if planner.reads_dt else None
    discount = float(planner._step_discount(torch.tensor(dt)))
    totals: dict[str, list[torch.Tensor]] = {name: [] for name in FIELDS[5:]}
    env.set_seed(seed)
    torch.manual_seed(seed)
    with closing(env), set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = env.reset()
        for _ in range(episode_steps(cfg, dt)):
            saved = simulator(env).simulator_state()
            planner(td)
            taken, mean = td.get("action"), td.get(("next", planner.prev_mean_key))
            plan = mean.clone()
            plan[:, 0] = taken
            actions = torch.stack([plan, mean, torch.zeros_like(mean)], 2)  # [E, H, 3, A]
            observation = td.get(planner.observation_key)
            encoded = planner.world_model.encode(
                TensorDict(
                    {planner.world_model_observation_key: observation},
                    batch_size=observation.shape[:-1],
                )
            )
            latent = encoded.get(planner.latent_key).unsqueeze(1).expand(-1, len(SEQUENCES), -1)
            value, reward = model_scores(planner, latent, actions, dt_tensor)
            world = world_rewards(twin, saved, actions, discount)
            totals["action_rms"].append(taken.pow(2).mean(-1).sqrt())
            totals["mean_rms"].append(mean[:, 0].pow(2).mean(-1).sqrt())
            totals["spread_rms"].append((taken - mean[:, 0]).pow(2).mean(-1).sqrt())
            for name, scores in zip(MEASURES, (value, reward, world), strict=True):
                for k, sequence in enumerate(SEQUENCES):
                    totals[f"{name}_{sequence}"].append(scores[:, k])
            totals["model_prefers_zero"].append((value[:, 2] > value[:, 0]).float())
            totals["model_reward_prefers_zero"].append((reward[:, 2] > reward[:, 0]).float())
            totals["world_prefers_zero"].append((world[:, 2] > world[:, 0]).float())
            td = step_mdp(env.step(td))
    row = {
        "run": Path(run).name,
        "model": str(cfg.model.name),
        "seed": int(cfg.seed),
        "dt": dt,
        "decisions": episodes * episode_steps(cfg, dt),
    }
    row.update({name: float(torch.cat(values).mean()) for name, values in totals.items()})
    return row


def data_row(run: str) -> dict:
    """How large the actions of the run's training data are (its replay buffer)."""
    cfg, _, data = training_data(run)
    rms = data.get("action").pow(2).mean(-1).sqrt()
    return {
        "run": Path(run).name,
        "model": str(cfg.model.name),
        "seed": int(cfg.seed),
        "transitions": rms.numel(),
        "action_rms": float(rms.mean()),
        "smallest_action_rms": float(rms.min()),
        "share_small": float((rms < SMALL).float().mean()),
    }


def report(rows: list[dict], data: list[dict], header: list[str]) -> str:
    lines = [
        *header,
        f"The training data (each run's replay buffer; small: action rms below {SMALL:g}):",
        "",
        "| run | transitions | action rms | smallest action rms | share small |",
        "|---|---|---|---|---|",
        *(
            f"| {r['run']} | {r['transitions']} | {r['action_rms']:.3f} | "
            f"{r['smallest_action_rms']:.3f} | {r['share_small']:.2%} |"
            for r in data
        ),
        "",
        "At the decisions:",
        "",
        "| model | Δt [s] | runs | action rms | mean rms | taken − mean rms | model: taken | "
        "model: zero | model prefers zero | model reward: taken | world: taken | "
        "model reward: zero | world: zero | model reward prefers zero | world prefers zero |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for model in sorted({r["model"] for r in rows}):
        for dt in sorted({r["dt"] for r in rows if r["model"] == model}):
            cell = [r for r in rows if r["model"] == model and r["dt"] == dt]

            def mean(field: str, cell=cell) -> float:
                return statistics.fmean(r[field] for r in cell)

            lines.append(
                f"| {model} | {dt:g} | {len(cell)} | {mean('action_rms'):.3f} | "
                f"{mean('mean_rms'):.3f} | {mean('spread_rms'):.3f} | "
                f"{mean('model_value_taken'):.1f} | {mean('model_value_zero'):.1f} | "
                f"{mean('model_prefers_zero'):.0%} | {mean('model_reward_taken'):.1f} | "
                f"{mean('world_reward_taken'):.1f} | {mean('model_reward_zero'):.1f} | "
                f"{mean('world_reward_zero'):.1f} | {mean('model_reward_prefers_zero'):.0%} | "
                f"{mean('world_prefers_zero'):.0%} |"
            )
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path) -> None:
    """Per model and Δt, the share of decisions where the model and the world prefer no action."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = sorted({(r["model"], r["dt"]) for r in rows})
    fig, ax = plt.subplots(figsize=(1.2 * len(cells) + 2.5, 3.6), dpi=120)
    for offset, (field, label) in zip(
        (-0.2, 0.2),
        (("model_prefers_zero", "the model"), ("world_prefers_zero", "the world")),
        strict=True,
    ):
        shares = [
            statistics.fmean(r[field] for r in rows if (r["model"], r["dt"]) == cell)
            for cell in cells
        ]
        ax.bar([i + offset for i in range(len(cells))], shares, width=0.4, label=label)
    ax.axhline(0.5, color="grey", lw=0.8, ls="--")
    ax.set_xticks(range(len(cells)), [f"{m}\n{dt:g} s" for m, dt in cells], fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_ylabel("decisions where no action\nbeats the plan")
    ax.legend(fontsize=8, title="ranked by", title_fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="trained run directories (PDE tasks)")
    parser.add_argument("--out", required=True)
    parser.add_argument(
        "--dts",
        type=float,
        nargs="+",
        default=None,
        help="control Δt for time-aware runs, s (default: the fixed-Δt model's; 0.01 0.1 1 else)",
    )
    parser.add_argument("--episodes", type=int, default=10, help="episodes per run and Δt")
    parser.add_argument("--episode-set", default="dev", choices=episode_sets())
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be positive, got {args.episodes}.")
    configure_torch(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.time()
    rows, data = [], []
    for run in args.runs:
        cfg, parts, _ = load_run(run)
        data.append(data_row(run))
        dts = args.dts or [0.01, 0.1, 1.0]
        if not parts.planner.reads_dt:
            dts = [train_dt(cfg)]
        for dt in dts:
            rows.append(probe(run, dt, args.episodes, episode_seed(args.episode_set)))
            r = rows[-1]
            print(
                f"{r['run']} Δt {dt:g}: action rms {r['action_rms']:.3f}, model prefers zero "
                f"{r['model_prefers_zero']:.0%}, world {r['world_prefers_zero']:.0%}",
                flush=True,
            )
    for name, fields, table in (
        ("plan_probe", FIELDS, rows),
        ("plan_probe_data", DATA_FIELDS, data),
    ):
        with (out / f"{name}.csv").open("w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=fields)
            writer.writeheader()
            writer.writerows(table)
    header = [
        "# What a trained planner chooses, and what its model and the world say of doing nothing",
        "",
        f"Command: `{command_line(__file__, argv)}`",
        "",
        f"Commit: `{current_commit()}`. Wall time: {time.time() - start:.0f} s. "
        f"{args.episodes} episodes per run and Δt from the {args.episode_set} initial states, "
        "each run's own planner (deterministic). At every decision, three sequences over the "
        "planner's horizon: the action taken then the fitted mean's later steps (taken), the "
        "fitted mean, and no action (zero). Model: the planner's value estimate (rewards over "
        "the horizon and the terminal Q); model reward: its discounted rewards over the horizon "
        "alone; world: the discounted rewards of the same sequence from the simulator's state. "
        "Means over decisions, then over runs.",
        "",
    ]
    text = report(rows, data, header)
    (out / "plan_probe.md").write_text(text)
    plot(rows, out / "plan_probe.png")
    print(text)


if __name__ == "__main__":
    main()
