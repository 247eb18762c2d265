"""Propose Δt_max from a trained model: the largest Δt whose prediction error stays within a tolerance.

    python examples/dt_max.py RUN --dts 0.05 0.1 0.2 0.4 0.8 --tolerance 0.5 --out DIR

The paper sets the top of the training range "empirically". This measures it: for each Δt the
run's own planner collects episodes at that fixed Δt (``--episodes`` side by side, from the
``--episode-set`` initial states), and the run's model is scored on every sub-trajectory with
its own losses, nothing updated (``recipe.model_error``): the consistency loss (the latents it
predicts over the horizon against the encoded observations that followed) and the reward loss.
The reference is the error at ``--reference`` (the run's training default Δt unless given); the
proposal is the largest Δt of ``--dts`` at or above it such that at every Δt from the reference
up to it both losses stay within ``(1 + tolerance)`` times the reference's. Train a model over
``[dt_min, proposal]`` from there; a model trained on a wide range shows where its predictions
stop holding up, a model trained on a narrow one where it stops extrapolating.

It writes ``DIR/dt_max.csv`` (a row per Δt), ``DIR/dt_max.md`` (command, commit, wall time, the
table and the proposal) and ``DIR/dt_max.png`` (each loss over the reference's, against Δt).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recipe.config import episode_seed, episode_sets  # noqa: E402
from recipe.envs import train_range  # noqa: E402
from recipe.model_error import collect, model_error  # noqa: E402
from recipe.models import load_run  # noqa: E402
from recipe.runtime import configure_torch  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402

from torchrl_tawm import check_dt  # noqa: E402

FIELDS = ("dt", "slices", "consistency", "reward", "consistency_ratio", "reward_ratio", "within")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a trained run directory (or checkpoint)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--dts", type=float, nargs="+", required=True, help="the Δt to probe, s")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=0.5,
        help="how much larger than the reference's an error may be: 0.5 allows 1.5 times",
    )
    parser.add_argument(
        "--reference", type=float, default=None, help="the reference Δt (default: the run's)"
    )
    parser.add_argument("--episodes", type=int, default=4, help="episodes per Δt")
    parser.add_argument("--episode-set", default="dev", choices=episode_sets())
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    for dt in args.dts:
        try:
            check_dt(dt, "each of --dts")
        except ValueError as err:
            parser.error(str(err))
    if len(set(args.dts)) != len(args.dts):
        parser.error(f"--dts lists a Δt twice: {args.dts}")
    if not (math.isfinite(args.tolerance) and args.tolerance > 0):
        parser.error(f"--tolerance must be a positive number, got {args.tolerance}")
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    return args


def propose(rows: list[dict], reference: float, tolerance: float) -> float:
    """The largest Δt at or above ``reference`` up to which every row's errors stay within tolerance."""
    proposal = reference
    for row in sorted(rows, key=lambda r: r["dt"]):
        if row["dt"] < reference:
            continue
        if not row["within"]:
            break
        proposal = row["dt"]
    return proposal


def plot(rows: list[dict], reference: float, tolerance: float, proposal: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = sorted(rows, key=lambda r: r["dt"])
    figure, axis = plt.subplots(figsize=(6, 4))
    for key, label in (("consistency_ratio", "consistency"), ("reward_ratio", "reward")):
        axis.plot([r["dt"] for r in rows], [r[key] for r in rows], marker="o", label=label)
    axis.axhline(
        1 + tolerance, color="grey", linestyle="--", label=f"1 + tolerance ({tolerance:g})"
    )
    axis.axvline(reference, color="grey", linestyle=":", label=f"reference {reference:g} s")
    axis.axvline(proposal, color="black", label=f"proposed Δt_max {proposal:g} s")
    axis.set_xscale("log")
    axis.set_yscale("log")
    axis.set_xlabel("Δt [s]")
    axis.set_ylabel("loss / the reference's")
    axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main(argv: list[str] | None = None) -> float:
    args = parse_args(argv)
    configure_torch(args.threads)
    start = time.time()
    cfg, parts, checkpoint = load_run(args.run)
    reference = float(cfg.env.default_dt if args.reference is None else args.reference)
    dts = sorted({*args.dts, reference})
    seed = episode_seed(args.episode_set)
    errors = {}
    for dt in dts:
        errors[dt] = model_error(parts, collect(cfg, parts, dt, args.episodes, seed))
        print(
            f"Δt {dt:g} s: consistency {errors[dt]['consistency']:.3e}, reward "
            f"{errors[dt]['reward']:.3e} ({errors[dt]['slices']} sub-trajectories)",
            flush=True,
        )
    base = errors[reference]
    rows = []
    for dt in dts:
        ratios = {key: errors[dt][key] / base[key] for key in ("consistency", "reward")}
        rows.append(
            {
                "dt": dt,
                **errors[dt],
                "consistency_ratio": ratios["consistency"],
                "reward_ratio": ratios["reward"],
                "within": all(ratio <= 1 + args.tolerance for ratio in ratios.values()),
            }
        )
    proposal = propose(rows, reference, args.tolerance)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "dt_max.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows({key: row[key] for key in FIELDS} for row in rows)
    plot(rows, reference, args.tolerance, proposal, out / "dt_max.png")
    low, high = train_range(cfg)
    lines = [
        f"# Δt_max from {cfg.model.name} (seed {cfg.seed})",
        "",
        f"Command: `{command_line(__file__, argv)}`",
        "",
        f"Commit: `{current_commit()}`. Wall time: {time.time() - start:.0f} s. Checkpoint "
        f"{checkpoint}, trained on Δt in [{low:g}, {high:g}] s. {args.episodes} episodes per Δt "
        f"from the {args.episode_set} initial states, collected by the run's own planner; the "
        f"run's losses on every sub-trajectory, over those at the reference {reference:g} s.",
        "",
        "| Δt [s] | sub-trajectories | consistency loss | reward loss | consistency / ref | "
        "reward / ref | within |",
        "|---|---|---|---|---|---|---|",
        *(
            f"| {r['dt']:g} | {r['slices']} | {r['consistency']:.3e} | {r['reward']:.4f} | "
            f"{r['consistency_ratio']:.2f} | {r['reward_ratio']:.2f} | "
            f"{'yes' if r['within'] else 'no'} |"
            for r in rows
        ),
        "",
        f"Proposed Δt_max: {proposal:g} s (the largest Δt from the reference up to which both "
        f"losses stay within {1 + args.tolerance:g} times the reference's).",
    ]
    (out / "dt_max.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-1:]))
    return proposal


if __name__ == "__main__":
    main()
