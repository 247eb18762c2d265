"""Deployment-timing report: each model's metric against the jitter σ and the latency ℓ/Δt.

A timing study (``studies/<task>/timing/study.sh``) evaluates its runs once per condition, and
``merge_sweeps.py`` merges each condition's sweeps into ``<study>/<condition>/sweep.csv`` with its
table and seed-level claims (``sweep.md``): ``nominal`` (no jitter, no latency), ``jitter<σ>`` and
``latency<ℓ/Δt>`` (``train/``, the runs' own sweeps, is not one). This script puts the conditions side by side::

    python studies/tools/timing_report.py results/pendulum/timing --env pendulum \\
        --commit abc1234 --wall-time 5400

writes ``timing.md`` (command, commit, wall time; per Δt and model the seed-level mean and
95 % interval at each condition, and where each condition's claims are) and ``timing.png`` (the
metric against σ and against ℓ/Δt, one panel per evaluation Δt, the nominal condition at 0 on
both axes).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.config import compose_config, task_name  # noqa: E402
from recipe.study import command_line, provenance  # noqa: E402

from torchrl_tawm.records import read_csv  # noqa: E402
from torchrl_tawm.report import summarize  # noqa: E402

#: A condition folder's name: the axis it lies on and its value there.
_CONDITION = re.compile(r"^(nominal|jitter(?P<jitter>[0-9.]+)|latency(?P<latency>[0-9.]+))$")


def conditions(study: Path) -> dict[str, tuple[str, float]]:
    """``{folder: (axis, value)}`` of the study's condition folders; nominal is 0 on both axes."""
    found = {}
    # train/: the training runs' own sweeps (main_job.py), at other initial states
    folders = (p for p in study.iterdir() if (p / "sweep.csv").is_file() and p.name != "train")
    for folder in sorted(folders):
        match = _CONDITION.match(folder.name)
        if match is None:
            raise ValueError(
                f"{folder} is not a condition folder: expected nominal, jitter<σ> or "
                "latency<ℓ/Δt> (e.g. jitter0.25, latency0.5)."
            )
        if match["jitter"] is not None:
            found[folder.name] = ("jitter", float(match["jitter"]))
        elif match["latency"] is not None:
            found[folder.name] = ("latency", float(match["latency"]))
        else:
            found[folder.name] = ("nominal", 0.0)
    if "nominal" not in found:
        raise ValueError(f"{study} has no nominal/ condition: both axes start there.")
    return found


def summaries(study: Path) -> list[dict]:
    """Seed-level mean and interval per condition, model and Δt."""
    out = []
    for name, (axis, value) in conditions(study).items():
        rows = read_csv(study / name / "sweep.csv")
        for entry in summarize(rows):
            out.append({"condition": name, "axis": axis, "value": value, **entry})
    return out


def plot(entries: list[dict], path: Path, metric: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dts = sorted({e["dt"] for e in entries})
    models = sorted({e["model"] for e in entries})
    colors = {model: f"C{index % 10}" for index, model in enumerate(models)}
    fig, axes = plt.subplots(2, len(dts), figsize=(4.5 * len(dts), 7.5), squeeze=False)
    for column, dt in enumerate(dts):
        for row, (axis, label) in enumerate(
            (("jitter", "jitter σ"), ("latency", "latency ℓ / Δt"))
        ):
            ax = axes[row][column]
            for model in models:
                points = sorted(
                    (e["value"], e["mean"], e["ci95"])
                    for e in entries
                    if e["model"] == model and e["dt"] == dt and e["axis"] in (axis, "nominal")
                )
                if len(points) > 1:
                    x, y, err = zip(*points, strict=True)
                    ax.errorbar(
                        x, y, yerr=err, marker="o", capsize=3, color=colors[model], label=model
                    )
            ax.set(xlabel=label, ylabel=metric, title=f"Δt = {dt:g} s")
            ax.grid(alpha=0.3)
    handles = [plt.Line2D([], [], color=colors[m], marker="o", label=m) for m in models]
    fig.legend(handles=handles, loc="lower center", ncol=min(len(models), 3), fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", help="the study folder, with one folder per condition")
    parser.add_argument("--env", default="pendulum", help="the env config of the task")
    parser.add_argument("--commit", default=None, help="the commit the records were made at")
    parser.add_argument("--wall-time", type=float, default=None, help="the study's wall time [s]")
    parser.add_argument("--metric", default="time_avg_reward")
    args = parser.parse_args(argv)
    study = Path(args.study)
    entries = summaries(study)
    # the Δt where another condition than the nominal one ran (a study's nominal sweep may hold more)
    timed = {e["dt"] for e in entries if e["axis"] != "nominal"}
    entries = [e for e in entries if e["dt"] in timed]
    task = task_name(compose_config([f"env={args.env}"]).env)
    lines = [
        f"# {task}: deployment timing",
        "",
        f"Command: `{command_line(__file__, argv)}`",
        "",
        provenance(args.env, commit=args.commit, wall_time=args.wall_time)
        + f" {args.metric}, seed-level mean ± 95% CI (n training seeds) per condition; each "
        "condition's claims are in its own `<condition>/sweep.md`; the plot is `timing.png`.",
    ]
    order = {name: index for index, name in enumerate(conditions(study))}
    names = sorted(order, key=lambda n: (conditions(study)[n][0] != "nominal", n))
    for dt in sorted({e["dt"] for e in entries}):
        lines += ["", f"## Δt = {dt:g} s", "", "| model | " + " | ".join(names) + " |"]
        lines.append("|---" * (len(names) + 1) + "|")
        for model in sorted({e["model"] for e in entries if e["dt"] == dt}):
            cells = []
            for name in names:
                found = [
                    e for e in entries if (e["condition"], e["model"], e["dt"]) == (name, model, dt)
                ]
                cells.append(
                    f"{found[0]['mean']:.3f} ± {found[0]['ci95']:.3f} (n={found[0]['n']})"
                    if found
                    else "–"
                )
            lines.append(f"| {model} | " + " | ".join(cells) + " |")
    (study / "timing.md").write_text("\n".join(lines) + "\n")
    plot(entries, study / "timing.png", args.metric)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
