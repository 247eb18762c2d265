"""Choose Δt_max with a bandit: one model per candidate, each pulled to train it further.

    python examples/dt_max_bandit.py --arms 0.1 0.2 0.4 --total-steps 8000 --pull-steps 1000 \\
        --out runs/Pendulum-v1/dt_max_bandit

The published baseline for choosing the top of the training range (Chatterjee & Khardon,
NeurIPS 2025, in their manner, not their code): each arm is a candidate Δt_max with a TAWM
model of its own, trained by the recipe (``train.py``'s run) on Δt drawn from
``[env.dt_min, arm]``; a pull trains the arm's model ``--pull-steps`` more steps, then scores
it: ``--score-episodes`` episodes from the ``--episode-set`` initial states (the same for every
pull and arm) in which its planner chooses each decision's duration in ``[env.dt_min, arm]``
(:class:`~torchrl_tawm.DurationSearch`, ``--decision-cost`` per decision), and the score is
their mean reward over simulated time. A discounted UCB (``recipe.bandit.DiscountedUCB``)
picks the next arm; every arm is pulled once first. The pulls share one budget of
``--total-steps`` environment steps in all, one run's: the bandit spends on its arms the data
that one model would get. The proposal is the arm of highest discounted mean score at the end.

``examples/dt_max.py`` proposes Δt_max from one trained model's prediction errors instead.

Writes ``OUT/bandit.json`` (the settings and every pull: what ``--resume`` continues from),
``OUT/bandit.csv`` (a row per pull), ``OUT/bandit.md`` (command, commit, wall time, the arms'
table and the proposal) and ``OUT/bandit.png`` (each arm's score against its steps, and its
pulls). The arms' runs go to ``--runs`` (default ``OUT/runs``), one folder per arm. An
interrupted bandit (Ctrl-C or SIGTERM stop the pull in progress at its episode's end, with a
checkpoint) continues exactly with ``--resume``, and ``--resume`` with a larger
``--total-steps`` pulls on. Hydra overrides after the options go to every arm's run.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from omegaconf import DictConfig, OmegaConf  # noqa: E402
from recipe.bandit import DiscountedUCB  # noqa: E402
from recipe.checkpoints import has_checkpoints  # noqa: E402
from recipe.config import compose_config, episode_seed, episode_sets  # noqa: E402
from recipe.durations import chosen_duration_episodes, run_search  # noqa: E402
from recipe.envs import make_env, make_sampler  # noqa: E402
from recipe.models import load_run  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402
from recipe.training import train  # noqa: E402

from torchrl_tawm import check_dt  # noqa: E402
from torchrl_tawm.episodes import closing  # noqa: E402

#: what a resumed bandit must share with the one it continues
SETTINGS = ("arms", "pull_steps", "seed", "score_episodes", "episode_set", "decision_cost",
            "discount", "exploration", "overrides")  # fmt: skip
FIELDS = ("pull", "arm", "dt_max", "steps", "pull_steps", "score", "decisions_per_second",
          "success")  # fmt: skip


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", type=float, nargs="+", required=True, help="candidate Δt_max, s")
    parser.add_argument("--total-steps", type=int, required=True, help="steps of all pulls")
    parser.add_argument("--pull-steps", type=int, required=True, help="steps a pull trains")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--runs", default=None, help="the arms' runs (default: OUT/runs)")
    parser.add_argument("--seed", type=int, default=0, help="every arm's training seed")
    parser.add_argument("--score-episodes", type=int, default=4, help="episodes a score averages")
    parser.add_argument("--episode-set", default="dev", choices=episode_sets())
    parser.add_argument(
        "--decision-cost", type=float, default=0.0, help="DurationSearch's decision_cost"
    )
    parser.add_argument("--discount", type=float, default=0.9, help="the bandit's γ in (0, 1]")
    parser.add_argument("--exploration", type=float, default=0.6, help="the bandit's ξ > 0")
    parser.add_argument("--resume", action="store_true", help="continue OUT/bandit.json")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for every arm's run")
    args = parser.parse_intermixed_args(argv)
    for arm in args.arms:
        try:
            check_dt(arm, "each of --arms")
        except ValueError as err:
            parser.error(str(err))
    if len(set(args.arms)) != len(args.arms) or len(args.arms) < 2:
        parser.error(f"--arms needs at least two different Δt_max, got {args.arms}")
    if args.pull_steps < 1:
        parser.error(f"--pull-steps must be at least 1, got {args.pull_steps}")
    if args.total_steps < len(args.arms) * args.pull_steps:
        parser.error(
            f"--total-steps {args.total_steps} is less than one pull of each of the "
            f"{len(args.arms)} arms ({len(args.arms)} x {args.pull_steps})"
        )
    if args.score_episodes < 1:
        parser.error(f"--score-episodes must be at least 1, got {args.score_episodes}")
    if not (math.isfinite(args.decision_cost) and args.decision_cost >= 0):
        parser.error(f"--decision-cost must be >= 0, got {args.decision_cost}")
    if not 0 < args.discount <= 1:
        parser.error(f"--discount must be in (0, 1], got {args.discount}")
    if not (math.isfinite(args.exploration) and args.exploration > 0):
        parser.error(f"--exploration must be a positive number, got {args.exploration}")
    return args


def arm_config(args: argparse.Namespace, arm: float, runs: Path) -> DictConfig:
    """The recipe's config of the arm's run: Δt in ``[env.dt_min, arm]``, the bandit's buffer."""
    cfg = compose_config(
        [
            *args.overrides,
            f"env.dt_max={arm}",
            f"seed={args.seed}",
            f"run_dir={runs / f'dt_max{arm:g}'}",
            f"buffer_size={args.total_steps}",  # the arm's pulls grow total_steps; not its buffer
        ]
    )
    OmegaConf.set_struct(cfg, False)
    cfg.pop("hydra")
    if not cfg.model.time_aware:
        raise ValueError(
            f"The bandit's arms plan with durations up to their Δt_max, which needs a time-aware "
            f"model; model {cfg.model.name!r} is a fixed-Δt TD-MPC2. Choose a TAWM model."
        )
    if not float(cfg.env.dt_min) < arm:
        raise ValueError(
            f"Each arm must lie above env.dt_min={float(cfg.env.dt_min):g} s (the range "
            f"[dt_min, arm] it trains on), got {arm:g} s."
        )
    # the environment refuses (at its first reset) a range its simulator cannot run: here,
    # before any arm trains
    with closing(make_env(cfg, make_sampler(cfg, args.seed), args.seed, num_envs=1)) as env:
        env.reset()
    if args.pull_steps < int(cfg.seed_steps):
        raise ValueError(
            f"--pull-steps {args.pull_steps} is shorter than seed_steps={int(cfg.seed_steps)}: an "
            "arm's first pull would end before its model trained, and score random actions. "
            "Pull longer or lower seed_steps."
        )
    return cfg


def score(cfg: DictConfig, args: argparse.Namespace, arm: float) -> dict:
    """The arm's model, choosing durations in ``[dt_min, arm]``: its mean reward over time."""
    run_cfg, parts, _ = load_run(cfg.run_dir)
    search = run_search(run_cfg, parts, float(run_cfg.env.dt_min), arm, args.decision_cost)
    episodes = chosen_duration_episodes(
        run_cfg,
        parts,
        search,
        episodes=args.score_episodes,
        env_seed=episode_seed(args.episode_set),
    )
    out = {
        "score": sum(e["time_avg_reward"] for e in episodes) / len(episodes),
        "decisions_per_second": sum(e["decisions_per_second"] for e in episodes) / len(episodes),
    }
    if all(e.get("success") is not None for e in episodes):
        out["success"] = sum(float(e["success"]) for e in episodes) / len(episodes)
    return out


def load_state(args: argparse.Namespace, path: Path) -> dict:
    settings = {key: getattr(args, key) for key in SETTINGS}
    if not path.exists():
        return {"settings": settings, "pulls": [], "pending": None, "seconds": 0.0}
    if not args.resume:
        raise FileExistsError(
            f"{path} holds a bandit already. Pass --resume to continue it, or choose another "
            "--out; nothing was overwritten."
        )
    state = json.loads(path.read_text())
    differ = [
        f"{key}: {state['settings'].get(key)!r} there, {value!r} here"
        for key, value in settings.items()
        if state["settings"].get(key) != value
    ]
    if differ:
        raise ValueError(
            f"--resume continues the bandit in {path} with its own settings; these differ: "
            + "; ".join(differ)
            + "."
        )
    return state


def save_state(state: dict, path: Path) -> None:
    staged = path.with_name(path.name + ".tmp")
    staged.write_text(json.dumps(state, indent=1) + "\n")
    staged.replace(path)  # atomic: an interrupted write leaves the last whole state


def plot(state: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    arms = state["settings"]["arms"]
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4), width_ratios=(3, 1))
    for index, arm in enumerate(arms):
        pulls = [p for p in state["pulls"] if p["arm"] == index]
        left.plot([p["steps"] for p in pulls], [p["score"] for p in pulls], marker="o",
                  label=f"Δt_max {arm:g} s")  # fmt: skip
    left.set_xlabel("the arm's training steps")
    left.set_ylabel("score: reward over simulated time")
    left.legend(fontsize=8)
    counts = [sum(p["arm"] == i for p in state["pulls"]) for i in range(len(arms))]
    right.bar([f"{arm:g}" for arm in arms], counts)
    right.set_xlabel("Δt_max [s]")
    right.set_ylabel("pulls")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def report(state: dict, bandit: DiscountedUCB, args: argparse.Namespace, argv, out: Path) -> str:
    arms = state["settings"]["arms"]
    with (out / "bandit.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows({key: pull.get(key, "") for key in FIELDS} for pull in state["pulls"])
    plot(state, out / "bandit.png")
    means, indices = bandit.means(), bandit.indices()
    last = {p["arm"]: p for p in state["pulls"]}
    rows = [
        f"| {arm:g} | {bandit.pulls[i]} | {last[i]['steps'] if i in last else 0} | "
        f"{last[i]['score']:.4f} | {means[i]:.4f} | {indices[i]:.4f} |"
        if i in last
        else f"| {arm:g} | 0 | 0 | – | – | – |"
        for i, arm in enumerate(arms)
    ]
    proposal = arms[bandit.best()]
    steps = sum(p["pull_steps"] for p in state["pulls"])
    lines = [
        "# Δt_max by a bandit over candidates, one model each",
        "",
        f"Command: `{command_line(__file__, argv)}`",
        "",
        f"Commit: `{current_commit()}`. Wall time: {state['seconds']:.0f} s. {len(state['pulls'])} "
        f"pulls, {steps} of {args.total_steps} steps. Each pull trains the arm's model "
        f"{args.pull_steps} steps (seed {args.seed}) and scores it on {args.score_episodes} "
        f"episodes from the {args.episode_set} initial states, its planner choosing each "
        f"decision's duration up to the arm's Δt_max (decision cost {args.decision_cost:g}); "
        f"discounted UCB with γ = {args.discount:g} and ξ = {args.exploration:g}.",
        "",
        "| Δt_max [s] | pulls | steps | last score | discounted mean | index |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
        f"Proposed Δt_max: {proposal:g} s (the arm of highest discounted mean score).",
    ]
    (out / "bandit.md").write_text("\n".join(lines) + "\n")
    return lines[-1]


def main(argv: list[str] | None = None) -> float:
    args = parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = Path(args.runs) if args.runs else out / "runs"
    path = out / "bandit.json"
    state = load_state(args, path)
    configs = [arm_config(args, arm, runs) for arm in args.arms]
    kwargs = {"discount": args.discount, "exploration": args.exploration}
    bandit = DiscountedUCB.replay(
        len(args.arms), [(p["arm"], p["score"]) for p in state["pulls"]], **kwargs
    )
    steps = [0] * len(args.arms)
    for pull in state["pulls"]:
        steps[pull["arm"]] = pull["steps"]
    spent = sum(steps)
    while spent < args.total_steps or state["pending"] is not None:
        start = time.time()
        if state["pending"] is None:  # a new pull: every arm once, then the bandit's choice
            unpulled = [i for i in range(len(args.arms)) if bandit.pulls[i] == 0]
            arm = unpulled[0] if unpulled else bandit.choose()
            length = min(args.pull_steps, args.total_steps - spent)
            state["pending"] = {"arm": arm, "steps": steps[arm] + length}
            save_state(state, path)
        arm, target = state["pending"]["arm"], state["pending"]["steps"]
        cfg = configs[arm]
        cfg.total_steps, cfg.resume = target, has_checkpoints(Path(cfg.run_dir) / "checkpoints")
        print(f"pull {len(state['pulls']) + 1}: Δt_max {args.arms[arm]:g} s to step {target}",
              flush=True)  # fmt: skip
        summary = train(cfg)
        if summary["collected_frames"] < target:
            state["seconds"] += time.time() - start
            save_state(state, path)
            sys.exit(
                f"The pull of Δt_max {args.arms[arm]:g} s stopped at step "
                f"{summary['collected_frames']} of {target}; --resume continues it."
            )
        result = score(cfg, args, args.arms[arm])
        state["pulls"].append(
            {
                "pull": len(state["pulls"]) + 1,
                "arm": arm,
                "dt_max": args.arms[arm],
                "steps": target,
                "pull_steps": target - steps[arm],
                **result,
            }
        )
        bandit.update(arm, result["score"])
        spent += target - steps[arm]
        steps[arm] = target
        state["pending"] = None
        state["seconds"] += time.time() - start
        save_state(state, path)
        print(
            f"  score {result['score']:.4f}, {result['decisions_per_second']:.1f} decisions/s; "
            f"{spent} of {args.total_steps} steps spent",
            flush=True,
        )
        report(state, bandit, args, argv, out)
    print(report(state, bandit, args, argv, out))
    return args.arms[bandit.best()]


if __name__ == "__main__":
    main()
