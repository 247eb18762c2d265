"""Two arms of the same seeds, paired by seed: is arm B's sweep arm A's, within a margin?

    python studies/tools/paired_arms.py A/sweep.csv B/sweep.csv --names solo batched \\
        --margin 0.118 --out results/pendulum/batched-vs-solo

Both sweeps hold the same models, training seeds, evaluation Δt and episodes (the same
initial states). For each (model, Δt), each seed's mean ``--metric`` over its episodes is
one observation per arm; the claim is that the paired difference B − A lies within
``±margin``: two one-sided t tests over the seeds (TOST), each at 95 %, the larger of
their p-values the claim's, Holm-adjusted over the sweep's (model, Δt) cells (one family).
Writes ``<out>/paired.csv`` (a row per cell), ``<out>/paired.md`` (command, commit, wall
time, the table, the verdict and each seed's means) and ``<out>/paired.png`` (each seed's mean, B against A).
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.study import command_line, current_commit  # noqa: E402

from torchrl_tawm import read_csv, records  # noqa: E402
from torchrl_tawm.stats import holm, t_test  # noqa: E402


def seed_means(path: Path, metric: str) -> tuple[dict, dict]:
    """``{(model, Δt): {seed: mean of metric over its episodes}}`` of one sweep CSV, and
    ``{(model, Δt, seed): [episode numbers]}``."""
    rows = read_csv(path)
    means: dict[tuple[str, float], dict[int, float]] = {}
    episodes: dict[tuple[str, float, int], list[int]] = {}
    for model, dt in sorted({(row["model"], float(row["dt"])) for row in rows}):
        by_seed = records.seed_means(rows, model, dt, metric)
        means[(model, dt)] = {seed: sum(v.values()) / len(v) for seed, v in by_seed.items()}
        episodes.update({(model, dt, seed): sorted(v) for seed, v in by_seed.items()})
    return means, episodes


def compare(
    a: Path, b: Path, metric: str, margin: float
) -> list[dict[str, float | str | int | bool]]:
    """The table's rows: per (model, Δt), the paired difference B − A and its TOST p-value."""
    if not margin > 0:
        raise ValueError(f"--margin must be positive, got {margin}.")
    (means_a, episodes_a), (means_b, episodes_b) = seed_means(a, metric), seed_means(b, metric)
    if means_a.keys() != means_b.keys():
        raise ValueError(
            f"The two sweeps hold other (model, Δt) cells: {sorted(means_a)} in {a}, "
            f"{sorted(means_b)} in {b}. Pair sweeps of the same models and Δt."
        )
    if {k: sorted(v) for k, v in episodes_a.items()} != {
        k: sorted(v) for k, v in episodes_b.items()
    }:
        raise ValueError(
            f"{a} and {b} hold other seeds or episodes: pair sweeps of the same seeds, each "
            "evaluated on the same episodes."
        )
    rows = []
    for model, dt in sorted(means_a):
        seeds = sorted(means_a[(model, dt)])
        diffs = [means_b[(model, dt)][s] - means_a[(model, dt)][s] for s in seeds]
        above = t_test(diffs, threshold=-margin)  # B − A > −margin
        below = t_test([-d for d in diffs], threshold=-margin)  # B − A < margin
        solo = [means_a[(model, dt)][s] for s in seeds]
        spread = t_test(solo) if len(solo) > 1 else None
        rows.append(
            {
                "model": model,
                "dt": dt,
                "seeds": len(seeds),
                "mean_a": sum(solo) / len(solo),
                "mean_b": sum(means_b[(model, dt)].values()) / len(seeds),
                "difference": above.estimate,
                "low": above.low,
                "high": above.high,
                "a_low": spread.low if spread else float("nan"),
                "a_high": spread.high if spread else float("nan"),
                "p_value": max(above.p_value, below.p_value),
            }
        )
    for row, adjusted in zip(rows, holm([r["p_value"] for r in rows]), strict=True):
        row["p_holm"] = adjusted
        row["shown"] = adjusted < 0.05
    return rows


def verdict_line(rows: list[dict], margin: float) -> str:
    """The verdict in the words of the sweep reports (``results/README.md`` reads it)."""
    n, missed = len(rows), sum(not r["shown"] for r in rows)
    seeds = sorted({r["seeds"] for r in rows})
    detail = (
        f"({n} claims; unit: training seed, n={'/'.join(map(str, seeds))}; 95% intervals, two "
        f"one-sided tests, Holm over {n} claims, margin {margin:g})"
    )
    return (
        f"every claim shown {detail}"
        if missed == 0
        else f"{missed} of {n} claims not shown {detail}"
    )


def plot(a: Path, b: Path, metric: str, names: list[str], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (means_a, _), (means_b, _) = seed_means(a, metric), seed_means(b, metric)
    fig, ax = plt.subplots(figsize=(5, 5))
    for dt in sorted({dt for _, dt in means_a}):
        xs, ys = [], []
        for (model, cell_dt), by_seed in means_a.items():
            if cell_dt == dt:
                xs += [by_seed[s] for s in sorted(by_seed)]
                ys += [means_b[(model, cell_dt)][s] for s in sorted(by_seed)]
        ax.scatter(xs, ys, label=f"Δt = {dt:g} s")
    low, high = ax.get_xlim()
    ax.plot([low, high], [low, high], color="gray", lw=1)
    ax.set_xlabel(f"{names[0]}: seed mean {metric}")
    ax.set_ylabel(f"{names[1]}: seed mean {metric}")
    ax.legend(fontsize=8)
    ax.set_title(f"Each training seed, {names[1]} against {names[0]}")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path, help="arm A's sweep.csv (the reference)")
    parser.add_argument("b", type=Path, help="arm B's sweep.csv")
    parser.add_argument("--names", nargs=2, default=["A", "B"], help="the arms' names")
    parser.add_argument("--metric", default="time_avg_reward")
    parser.add_argument("--margin", type=float, required=True, help="the equivalence margin δ")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    rows = compare(args.a, args.b, args.metric, args.margin)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "paired.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    plot(args.a, args.b, args.metric, args.names, args.out / "paired.png")
    a_name, b_name = args.names
    shown = sum(bool(r["shown"]) for r in rows)
    lines = [
        f"# {b_name} against {a_name}, paired by training seed",
        "",
        f"Command: `{command_line(__file__, argv)}`. Commit: `{current_commit()}`. "
        f"Wall time: {time.perf_counter() - started:.0f} s.",
        "",
        f"Each claim: at that Δt the paired difference {b_name} − {a_name} of a seed's mean "
        f"`{args.metric}` lies within ±{args.margin:g} (two one-sided t tests over the seeds, "
        f"95 %, Holm over the {len(rows)} cells).",
        "",
        verdict_line(rows, args.margin),
        "",
        f"| model | Δt (s) | seeds | {a_name} | {b_name} | {b_name} − {a_name} (95 % CI) "
        f"| {a_name}'s seeds (95 % CI) | p (Holm) | within ±{args.margin:g} |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['model']} | {r['dt']:g} | {r['seeds']} | {r['mean_a']:.3f} | {r['mean_b']:.3f} "
            f"| {r['difference']:+.3f} [{r['low']:+.3f}, {r['high']:+.3f}] "
            f"| [{r['a_low']:.3f}, {r['a_high']:.3f}] | {r['p_holm']:.3g} "
            f"| {'shown' if r['shown'] else 'not shown'} |"
        )
    (means_a, _), (means_b, _) = seed_means(args.a, args.metric), seed_means(args.b, args.metric)
    lines += [
        "",
        f"Each seed's mean `{args.metric}`:",
        "",
        f"| model | Δt (s) | seed | {a_name} | {b_name} | {b_name} − {a_name} |",
        "|---|---|---|---|---|---|",
    ]
    for model, dt in sorted(means_a):
        for seed in sorted(means_a[(model, dt)]):
            a, b = means_a[(model, dt)][seed], means_b[(model, dt)][seed]
            lines.append(f"| {model} | {dt:g} | {seed} | {a:.3f} | {b:.3f} | {b - a:+.3f} |")
    lines += ["", "![each seed](paired.png)", ""]
    (args.out / "paired.md").write_text("\n".join(lines))
    print(f"wrote {args.out}/paired.csv, paired.md, paired.png: {shown} of {len(rows)} shown")


if __name__ == "__main__":
    main()
