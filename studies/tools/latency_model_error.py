"""How well a trained model predicts an interval whose command arrived late, planning each way.

    python studies/tools/latency_model_error.py RUN [RUN ...] --out DIR [--dt 0.05] [--fractions 0.25 0.5 0.75]

A late command splits an interval in two: the action in force for ``ℓ``, the new one for
``Δt − ℓ``. ``TAWMPlanner(latency=True)`` models that as two dynamics steps; a planner without
it, as one step of ``Δt`` with the new action. Which of the two matches what the world does is
what a trained model's consistency loss measures on data collected with late commands. For each
run and ``ℓ / Δt`` this collects episodes with the run's own planner (planning as its run was
trained: latency modelled only by a model trained with it), from the development initial
states, and evaluates the run's ``TAWMLoss`` on every sub-trajectory of them twice, with
``latency=False`` (one step of ``Δt``) and ``latency=True`` (the two phases): the consistency
loss (the latent predicted over the horizon against the encoded observations that followed,
TD-MPC2's weighting) and the reward loss, without updating anything. It writes
``<out>/latency_model_error.csv`` (a row per run, ``ℓ / Δt`` and way) and a markdown table
``<out>/latency_model_error.md`` (the mean over runs of each model and way).
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.config import episode_seed, episode_sets  # noqa: E402
from recipe.model_error import collect, model_error  # noqa: E402
from recipe.models import load_run  # noqa: E402
from recipe.runtime import configure_torch  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402
from recipe.sweep import deploy_timing  # noqa: E402

FIELDS = (
    "run",
    "model",
    "seed",
    "dt",
    "latency_fraction",
    "way",
    "slices",
    "consistency",
    "reward",
)
#: the two ways a model can take an interval whose command arrived late
WAYS = {"one step of Δt": False, "two phases": True}


def measure(run: str, dt: float, fraction: float, episodes: int, seed: int) -> list[dict]:
    cfg, parts, _ = load_run(run)
    deploy_timing(
        cfg,
        parts,
        {"jitter": None, "jitter_bound": 2.0, "latency": fraction, "latency_per_step": False},
    )
    rollout = collect(cfg, parts, dt, episodes, seed)
    rows = []
    for way, latency in WAYS.items():
        parts.loss.latency = latency
        error = model_error(parts, rollout)
        rows.append(
            {
                "run": Path(run).name,
                "model": str(cfg.model.name),
                "seed": int(cfg.seed),
                "dt": dt,
                "latency_fraction": fraction,
                "way": way,
                **error,
            }
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="trained run directories")
    parser.add_argument("--out", required=True)
    parser.add_argument("--dt", type=float, default=0.05, help="the control Δt, s")
    parser.add_argument("--fractions", type=float, nargs="+", default=[0.25, 0.5, 0.75])
    parser.add_argument("--episodes", type=int, default=4, help="episodes per run and ℓ / Δt")
    parser.add_argument("--episode-set", default="dev", choices=episode_sets())
    args = parser.parse_args(argv)
    configure_torch(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.time()
    rows = []
    for run in args.runs:
        for fraction in args.fractions:
            rows += measure(run, args.dt, fraction, args.episodes, episode_seed(args.episode_set))
            print(
                f"{Path(run).name} ℓ/Δt {fraction:g}: "
                + ", ".join(f"{r['way']} {r['consistency']:.3e}" for r in rows[-len(WAYS) :]),
                flush=True,
            )
    with (out / "latency_model_error.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        "# What a trained model predicts of an interval whose command arrived late",
        "",
        f"Command: `{command_line(__file__, argv)}`",
        "",
        f"Commit: `{current_commit()}`. Wall time: {time.time() - start:.0f} s. Control Δt "
        f"{args.dt:g} s, {args.episodes} episodes per run and ℓ/Δt from the {args.episode_set} "
        "initial states, collected with each run's own planner; the loss of the run's model on "
        "every sub-trajectory, its command taken as one step of Δt or as the two phases (mean "
        "over runs, and the runs' range).",
        "",
        "| model | ℓ / Δt | way | consistency loss | reward loss | runs |",
        "|---|---|---|---|---|---|",
    ]
    for model in sorted({r["model"] for r in rows}):
        for fraction in args.fractions:
            for way in WAYS:
                cell = [
                    r
                    for r in rows
                    if r["model"] == model and r["latency_fraction"] == fraction and r["way"] == way
                ]
                c = [r["consistency"] for r in cell]
                w = [r["reward"] for r in cell]
                lines.append(
                    f"| {model} | {fraction:g} | {way} | {statistics.fmean(c):.3e} "
                    f"({min(c):.3e} to {max(c):.3e}) | {statistics.fmean(w):.4f} | {len(cell)} |"
                )
    (out / "latency_model_error.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
