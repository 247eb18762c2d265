"""The trade-off of a planner that chooses its step: reward against decisions per second.

    python examples/durations_sweep.py runs/Pendulum-v1/tawm-euler-seed0 runs/Pendulum-v1/tawm-euler-seed1 \\
        --low 0.01 --high 0.2 --costs 0 0.02 0.1 --out runs/Pendulum-v1/durations \\
        --sweep runs/Pendulum_main/report/sweep.csv

Each time-aware run's planner is given a :class:`~torchrl_tawm.DurationSearch` over
``[--low, --high]`` with each ``--costs`` value as its cost per decision, and runs
``--episodes`` episodes in which it chooses how long each decision lasts
(``recipe.durations``). The episodes start from the initial states that the Δt sweep's
episodes at ``--paired-dt`` start from (the task's default Δt unless given; ``--episode-set``
and ``--states`` as ``evaluate.py``'s), so each is paired with the sweep's episode there.
A higher cost buys fewer decisions; a higher ``--low`` caps the decisions per second.

A row is a Δt sweep's row (``torchrl_tawm.records.FIELDS``, the model named
``<model>-chosen<low>-<high>-c<cost>``, ``dt`` the paired Δt: the verdict compares it there with
the sweep's models, ``merge_sweeps.py`` reads it as a sweep's; its ``decisions_per_second``
filled) with the cost, the range and the simulated time after it.
Each run's rows go to ``OUT/runs/<run>.csv`` once its costs are done (a run whose file is
there is kept when the command runs again: an interrupted sweep loses the run in progress only). Then ``OUT/durations.csv`` (every row: the
reward over simulated time, the simulated time, the decisions, the decisions per second),
``OUT/durations.md`` (command, commit, wall time; per model and cost the seeds' mean reward and
decisions per second with Student-t 95% intervals over seeds) and ``OUT/durations.png``: the
reward against the decisions per second of simulated time, one point per model and cost, and
with ``--sweep`` (a Δt sweep's CSV) each of its models at each fixed Δt, ``1/Δt`` decisions
per second.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from omegaconf import OmegaConf  # noqa: E402
from recipe.checkpoints import intact_checkpoint  # noqa: E402
from recipe.config import STATES, episode_seed, episode_sets  # noqa: E402
from recipe.durations import chosen_duration_episodes, run_search  # noqa: E402
from recipe.models import load_run  # noqa: E402
from recipe.runtime import configure_torch  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402
from torchrl.checkpoint import Checkpoint  # noqa: E402

from torchrl_tawm import DurationSearch, check_dt, read_csv  # noqa: E402
from torchrl_tawm.dt import same_dt  # noqa: E402
from torchrl_tawm.records import FIELDS as SWEEP_FIELDS  # noqa: E402
from torchrl_tawm.stats import confidence_interval  # noqa: E402

#: a Δt sweep's columns (``dt``: the sweep Δt whose initial states the episode starts from, at
#: which the verdict compares it), then what a chosen duration adds
FIELDS = (*SWEEP_FIELDS, "decision_cost", "low", "high", "time", "run")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="trained time-aware run directories")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--low", type=float, required=True, help="the shortest duration, s")
    parser.add_argument("--high", type=float, required=True, help="the longest duration, s")
    parser.add_argument(
        "--costs", type=float, nargs="+", default=[0.0], help="costs per decision to sweep"
    )
    parser.add_argument("--episodes", type=int, default=10, help="episodes per run and cost")
    parser.add_argument("--paired-dt", type=float, default=None, help="default: the task's Δt")
    parser.add_argument("--episode-set", default="dev", choices=episode_sets())
    parser.add_argument("--states", choices=list(STATES), default="shared")
    parser.add_argument("--sweep", nargs="*", default=[], help="Δt sweep CSVs to plot beside")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    try:
        DurationSearch(args.low, args.high, ref=1.0)  # its own checks on the range
        if args.paired_dt is not None:
            check_dt(args.paired_dt, "--paired-dt")
    except ValueError as err:
        parser.error(str(err))
    bad = [c for c in args.costs if not (math.isfinite(c) and c >= 0)]
    if bad or len(set(args.costs)) != len(args.costs):
        parser.error(f"--costs must be distinct numbers >= 0, got {args.costs}")
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    names = [Path(run).name for run in args.runs]
    if len(set(names)) != len(names):
        parser.error(f"two runs share a folder name (their records' name): {names}")
    return args


def chosen_name(model: str, search: DurationSearch) -> str:
    """A model's planner choosing durations: ``tawm-euler-chosen0.01-0.2-c0.02`` (range, cost)."""
    return f"{model}-chosen{search.low:g}-{search.high:g}-c{search.decision_cost:g}"


def run_rows(run: Path, args: argparse.Namespace) -> list[dict]:
    """Every cost's episodes of one run (each its own row)."""
    cfg, parts, _ = load_run(run)
    if not cfg.model.time_aware:
        raise ValueError(
            f"{run} holds a fixed-Δt TD-MPC2 ({cfg.model.name}): it cannot predict a step of "
            "another length, so it cannot choose one. Its points come from a Δt sweep (--sweep)."
        )
    eval_dts = [float(dt) for dt in cfg.env.eval_dts]
    paired = float(cfg.env.default_dt if args.paired_dt is None else args.paired_dt)
    index = [i for i, dt in enumerate(eval_dts) if same_dt(dt, paired)]
    if not index:
        raise ValueError(
            f"--paired-dt {paired:g} s is none of the task's eval_dts {eval_dts}: the episodes "
            "start from the initial states of the sweep's episodes at that Δt."
        )
    seed = int(cfg.seed)
    base = episode_seed(args.episode_set, seed if args.states == "per-seed" else None)
    rows = []
    for cost in args.costs:
        search = run_search(cfg, parts, args.low, args.high, cost)
        episodes = chosen_duration_episodes(
            cfg, parts, search, episodes=args.episodes, env_seed=base + 1000 * index[0]
        )
        for number, episode in enumerate(episodes):
            rows.append(
                {
                    "model": chosen_name(str(cfg.model.name), search),
                    "role": "time-aware",
                    "integrator": str(cfg.model.integrator),
                    "run": run.name,
                    "seed": seed,
                    "decision_cost": cost,
                    "low": args.low,
                    "high": args.high,
                    "dt": paired,
                    "episode": number,
                    "episode_set": args.episode_set,
                    **{key: episode.get(key) for key in FIELDS if key in episode},
                }
            )
        these = rows[-len(episodes) :]
        print(
            f"{run.name} cost {cost:g}: reward {mean(r['time_avg_reward'] for r in these):.4f}, "
            f"{mean(r['decisions_per_second'] for r in these):.1f} decisions/s",
            flush=True,
        )
    return rows


def mean(values) -> float:
    values = list(values)
    return sum(values) / len(values)


def write_rows(rows: list[dict], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    staged = path.with_name(path.name + ".partial")
    with staged.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows({key: row.get(key, "") for key in FIELDS} for row in rows)
    staged.replace(path)


def points(rows: list[dict], sweeps: list[dict]) -> list[dict]:
    """Per model (and cost, or Δt): the seeds' mean reward and decisions per second, with intervals."""
    groups: dict[tuple, dict[int, list[tuple[float, float]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for row in rows:
        key = (row["model"], "chosen", float(row["decision_cost"]))
        groups[key][int(row["seed"])].append(
            (float(row["time_avg_reward"]), float(row["decisions_per_second"]))
        )
    for row in sweeps:
        key = (row["model"], "fixed", float(row["dt"]))
        groups[key][int(row["seed"])].append((float(row["time_avg_reward"]), 1 / float(row["dt"])))
    out = []
    for (model, kind, value), by_seed in sorted(groups.items()):
        rewards = [mean(r for r, _ in episodes) for episodes in by_seed.values()]
        rates = [mean(d for _, d in episodes) for episodes in by_seed.values()]
        reward, reward_half, n = confidence_interval(rewards)
        rate, rate_half, _ = confidence_interval(rates)
        out.append(
            {
                "model": model,
                "kind": kind,
                "value": value,
                "seeds": n,
                "reward": reward,
                "reward_half": reward_half,
                "rate": rate,
                "rate_half": rate_half,
            }
        )
    return out


def plot(summary: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(7, 4.5))
    for model in sorted({p["model"] for p in summary}):
        mine = sorted((p for p in summary if p["model"] == model), key=lambda p: p["rate"])
        chosen = mine[0]["kind"] == "chosen"
        axis.errorbar(
            [p["rate"] for p in mine],
            [p["reward"] for p in mine],
            xerr=[0 if math.isnan(p["rate_half"]) else p["rate_half"] for p in mine],
            yerr=[0 if math.isnan(p["reward_half"]) else p["reward_half"] for p in mine],
            marker="o" if chosen else "s",
            linestyle="-" if not chosen else "none",
            capsize=2,
            label=model,
        )
        for p in mine:
            label = f"c={p['value']:g}" if chosen else f"{p['value']:g} s"
            axis.annotate(label, (p["rate"], p["reward"]), fontsize=6, xytext=(3, 3),
                          textcoords="offset points")  # fmt: skip
    axis.set_xscale("log")
    axis.set_xlabel("decisions per second of simulated time")
    axis.set_ylabel("reward over simulated time")
    axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main(argv: list[str] | None = None) -> list[dict]:
    args = parse_args(argv)
    configure_torch(args.threads)
    start = time.time()
    out = Path(args.out)
    seen: dict[tuple[str, int], str] = {}
    for run in map(Path, args.runs):  # before anything runs: two runs of one model and seed
        cfg = OmegaConf.create(
            Checkpoint.read_component(intact_checkpoint(run / "checkpoints"), "config")
        )
        key = (str(cfg.model.name), int(cfg.seed))
        if seen.setdefault(key, run.name) != run.name:
            raise ValueError(
                f"Two runs are both {key[0]} seed {key[1]} ({seen[key]} and {run.name}): their "
                "episodes would count as one seed's. Sweep one of them, or rename a model "
                "(model.name)."
            )
    rows = []
    for run in map(Path, args.runs):
        path = out / "runs" / f"{run.name}.csv"
        if path.exists():
            print(f"{run.name}: kept, {path} is whole", flush=True)
            rows += read_csv(path)
            continue
        mine = run_rows(run, args)
        write_rows(mine, path)
        rows += mine
    write_rows(rows, out / "durations.csv")
    sweeps = [row for csv_path in args.sweep for row in read_csv(csv_path)]
    summary = points(rows, sweeps)
    plot(summary, out / "durations.png")
    lines = [
        "# Reward against decisions per second: a planner that chooses its step",
        "",
        f"Command: `{command_line(__file__, argv)}`",
        "",
        f"Commit: `{current_commit()}`. Wall time: {time.time() - start:.0f} s. Durations in "
        f"[{args.low:g}, {args.high:g}] s, {args.episodes} episodes per run and cost from the "
        f"{args.episode_set} initial states ({args.states}), paired with the Δt sweep's at the "
        "paired Δt. Means over seeds, each seed's the mean of its episodes; ± a Student-t 95% "
        "interval over seeds.",
        "",
        "| model | cost or Δt | seeds | reward over time | decisions per second |",
        "|---|---|---|---|---|",
        *(
            f"| {p['model']} | {'c = ' if p['kind'] == 'chosen' else 'Δt = '}{p['value']:g}"
            f"{'' if p['kind'] == 'chosen' else ' s'} | {p['seeds']} | {p['reward']:.4f} ± "
            f"{p['reward_half']:.4f} | {p['rate']:.2f} ± {p['rate_half']:.2f} |"
            for p in summary
        ),
    ]
    (out / "durations.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-len(summary) - 2 :]))
    return summary


if __name__ == "__main__":
    main()
