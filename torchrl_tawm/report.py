"""Reporting a Δt sweep: summary, table, plot and the report with its verdict, for any task.

The sweep's records are tidy rows (one per episode, columns
:data:`~torchrl_tawm.records.FIELDS`): :func:`~torchrl_tawm.write_csv` and
:func:`~torchrl_tawm.read_csv` store them, :func:`summarize`,
:func:`paired_difference` and :func:`markdown_table` condense them (over training seeds
where there are several), :func:`plot_sweep` draws them,
:func:`~torchrl_tawm.claims.verdict` judges the paper's claims on them and
:func:`write_report` does all of it for one output folder.

This module knows rows, not how they were made: it imports nothing of the
evaluation's runners. A row is a mapping, or any object with a ``row()`` method
returning one (an :class:`~torchrl_tawm.evaluation.EpisodeRecord`). The statistics
(the t interval, the pooling over training seeds) are :mod:`torchrl_tawm.stats`', the
same as the verdict's. matplotlib and scipy are imported by the functions that need them.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from torchrl_tawm import claims as _claims
from torchrl_tawm.records import rows_of as _rows
from torchrl_tawm.stats import confidence_interval, seed_observations

if TYPE_CHECKING:
    from torchrl_tawm.claims import Verdict

__all__ = [
    "summarize",
    "paired_difference",
    "markdown_table",
    "plot_sweep",
    "write_report",
]


def _pooled(by_seed: dict[int, list[float]], unit: str) -> tuple[float, float, int, str]:
    """Mean, half-width and n over the seeds' means (``seed``) or over every episode."""
    values, unit = seed_observations(by_seed, unit)
    mean, half, n = confidence_interval(values)
    return mean, half, n, unit


def summarize(
    records: Iterable[Any], metric: str = "time_avg_reward", unit: str = "auto"
) -> list[dict]:
    """Mean, 95% interval and n of ``metric`` per (model, Δt).

    With ``unit="seed"`` each training seed's mean over its episodes is one observation
    and n counts seeds; with ``unit="episode"`` every episode is one and n counts
    episodes; ``"auto"`` (the default) takes seeds for a model with two or more, else
    episodes (:func:`~torchrl_tawm.stats.seed_observations`). Each entry says its ``unit``;
    the interval is :func:`confidence_interval`'s.

    Examples:
        >>> from torchrl_tawm.report import summarize
        >>> rows = [{"model": "a", "dt": 0.1, "time_avg_reward": r} for r in (-1.0, -0.5)]
        >>> [(s["model"], s["dt"], s["mean"], s["n"], s["unit"]) for s in summarize(rows)]
        [('a', 0.1, -0.75, 2, 'episode')]
        >>> rows = [{"model": "a", "seed": s, "dt": 0.1, "episode": e, "time_avg_reward": s + e}
        ...         for s in range(3) for e in range(2)]
        >>> [(s["mean"], s["n"], s["unit"]) for s in summarize(rows)]
        [(1.5, 3, 'seed')]
    """
    groups: dict[tuple[str, float], dict[int, list[float]]] = {}
    for row in _rows(records):
        value = row.get(metric)
        if value is None or value == "":
            continue
        key = (row["model"], float(row["dt"]))
        groups.setdefault(key, {}).setdefault(int(row.get("seed", 0)), []).append(float(value))
    out = []
    for (model, dt), by_seed in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1])):
        mean, half, n, used = _pooled(by_seed, unit)
        out.append({"model": model, "dt": dt, "mean": mean, "ci95": half, "n": n, "unit": used})
    return out


def paired_difference(
    records: Iterable[Any],
    model: str,
    reference: str,
    dt: float,
    metric: str = "time_avg_reward",
    unit: str = "auto",
) -> dict | None:
    """``model`` minus ``reference`` at ``dt``, episode by episode: mean, 95% interval, n.

    The sweep seeds episode ``i`` of a Δt identically for every model and training
    seed (same initial state), so the per-episode difference removes the spread of
    initial states. Episodes are matched on (training seed, episode); a ``reference``
    with a single training seed (zero action, or one trained model) is matched on the
    episode alone, with every seed of ``model``. ``unit`` pools as in
    :func:`summarize`: with ``"seed"`` each seed's mean difference is one observation.
    ``None`` when no episode is in both.

    Examples:
        >>> from torchrl_tawm.report import paired_difference
        >>> rows = [
        ...     {"model": m, "seed": 0, "dt": 0.1, "episode": i, "time_avg_reward": r + i}
        ...     for m, r in (("a", -0.5), ("b", -0.6)) for i in range(3)
        ... ]
        >>> d = paired_difference(rows, "a", "b", 0.1)
        >>> round(d["mean"], 6), d["n"], d["unit"]
        (0.1, 3, 'episode')
    """
    values: dict[str, dict[tuple[int, int], float]] = {model: {}, reference: {}}
    for row in _rows(records):
        if row["model"] in values and float(row["dt"]) == float(dt):
            value = row.get(metric)
            if value is not None and value != "":
                key = (int(row.get("seed", 0)), int(row["episode"]))
                values[row["model"]][key] = float(value)
    ref_seeds = {seed for seed, _ in values[reference]}
    by_seed: dict[int, list[float]] = {}
    for (seed, episode), value in sorted(values[model].items()):
        ref_key = (next(iter(ref_seeds)), episode) if len(ref_seeds) == 1 else (seed, episode)
        if ref_key in values[reference]:
            by_seed.setdefault(seed, []).append(value - values[reference][ref_key])
    if not by_seed:
        return None
    mean, half, n, used = _pooled(by_seed, unit)
    return {
        "model": model,
        "reference": reference,
        "dt": float(dt),
        "mean": mean,
        "ci95": half,
        "n": n,
        "unit": used,
    }


def markdown_table(
    records: Iterable[Any],
    metric: str = "time_avg_reward",
    reference: str | None = None,
    unit: str = "auto",
) -> str:
    """A markdown table: one row per Δt, one column per model, ``mean ± ci95 (n)``.

    ``n`` counts training seeds (``n=10 seeds``) or episodes (``n=30``), as
    :func:`summarize` pools them (``unit``). With ``reference``, a cell is instead that
    model's :func:`paired_difference` from ``reference``, and ``reference`` has no
    column of its own.

    Examples:
        >>> from torchrl_tawm.report import markdown_table
        >>> rows = [
        ...     {"model": m, "seed": 0, "dt": 0.1, "episode": i, "time_avg_reward": r + i}
        ...     for m, r in (("a", -0.5), ("b", -0.6)) for i in range(3)
        ... ]
        >>> print(markdown_table(rows, reference="b"))
        | Δt [s] | a |
        |---|---|
        | 0.1 | +0.100 ± 0.000 (n=3) |
        <BLANKLINE>
    """
    records = _rows(records)
    summary = summarize(records, metric, unit)
    models = sorted({s["model"] for s in summary})
    if reference is not None:
        if reference not in models:
            raise ValueError(f"reference={reference!r} is not among the models {models}.")
        models.remove(reference)
    dts = sorted({s["dt"] for s in summary})
    cell = {(s["model"], s["dt"]): s for s in summary}
    lines = [
        f"| Δt [s] | {' | '.join(models)} |",
        "|---|" + "---|" * len(models),
    ]
    for dt in dts:
        cells = []
        for model in models:
            if reference is None:
                s, sign = cell.get((model, dt)), ""
            else:
                s, sign = paired_difference(records, model, reference, dt, metric, unit), "+"
            if s is None:
                cells.append("")
                continue
            n = f"n={s['n']}{' seeds' if s['unit'] == 'seed' else ''}"
            if math.isnan(s["ci95"]):
                cells.append(f"{s['mean']:{sign}.3f} ({n})")
            else:
                cells.append(f"{s['mean']:{sign}.3f} ± {s['ci95']:.3f} ({n})")
        lines.append(f"| {dt:g} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


def plot_sweep(
    records: Iterable[Any],
    path: str | Path,
    *,
    metric: str = "time_avg_reward",
    title: str | None = None,
    train_dt: float | Sequence[float] | None = None,
    train_label: str = "training Δt",
    train_range: Sequence[float] | None = None,
    train_range_label: str = "time-aware training Δt range",
) -> Path:
    """Plot ``metric`` against evaluation Δt: one line per model, mean and 95% interval.

    The interval is :func:`summarize`'s: over training seeds for a model with two or more.

    Args:
        records: the sweep's records.
        path: the PNG to write.

    Keyword Args:
        metric (str, optional): the column to plot. Defaults to ``"time_avg_reward"``.
        title (str, optional): the figure's title.
        train_dt (float or pair of floats, optional): marks the training Δt (a
            dashed line), or a range (a band) when given a pair.
        train_label (str, optional): the legend entry of that mark.
        train_range (pair of floats, optional): a band for the time-aware models'
            training range, drawn besides ``train_dt``.
        train_range_label (str, optional): the legend entry of that band.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from torchrl_tawm.report import plot_sweep
        >>> rows = [
        ...     {"model": "a", "dt": dt, "time_avg_reward": -dt - 0.01 * i}
        ...     for dt in (0.05, 0.1) for i in range(3)
        ... ]
        >>> path = plot_sweep(rows, Path(tempfile.mkdtemp()) / "sweep.png", train_dt=0.05)
        >>> path.stat().st_size > 0
        True
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = summarize(records, metric)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    if train_range is not None:
        ax.axvspan(train_range[0], train_range[1], color="0.9", label=train_range_label)
    if train_dt is not None:
        if isinstance(train_dt, (int, float)):
            ax.axvline(train_dt, color="0.6", ls="--", lw=1, label=train_label)
        else:
            ax.axvspan(train_dt[0], train_dt[1], color="0.9", label=train_label)
    for model in sorted({s["model"] for s in summary}):
        rows = [s for s in summary if s["model"] == model]
        x = [s["dt"] for s in rows]
        y = [s["mean"] for s in rows]
        half = [0.0 if math.isnan(s["ci95"]) else s["ci95"] for s in rows]
        n = sorted({s["n"] for s in rows})
        what = " seeds" if rows[0]["unit"] == "seed" else ""
        label = f"{model} (n={n[0]}{what})" if len(n) == 1 else f"{model} (n={n[0]}–{n[-1]}{what})"
        (line,) = ax.plot(x, y, marker="o", label=label)
        ax.fill_between(
            x,
            [a - b for a, b in zip(y, half, strict=True)],
            [a + b for a, b in zip(y, half, strict=True)],
            color=line.get_color(),
            alpha=0.2,
        )
    ax.set_xscale("log")
    ax.set_xlabel("evaluation Δt [s]")
    ax.set_ylabel(metric.replace("_", " ") + " (mean, 95% CI)")
    if title:  # wrapped: a study's long title would run off the figure
        ax.set_title("\n".join(textwrap.wrap(title, 64)))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def best_fixed_dt(rows: Iterable[Any], specialists: Mapping[str, float], metric: str) -> str:
    """The sentence naming the best single fixed-Δt model over the sweep's Δt.

    Among the fixed-Δt models and the ``specialists``, the one whose mean ``metric`` over
    every evaluation Δt (each Δt weighted alike) is highest: what one fixed-rate model
    reaches across the sweep, beside one time-aware model.
    """
    means: dict[str, dict[float, list[float]]] = {}
    for row in _rows(rows):
        if row["role"] == "fixed-dt" or row["model"] in specialists:
            means.setdefault(row["model"], {}).setdefault(float(row["dt"]), []).append(
                float(row[metric])
            )
    dts = sorted({dt for by_dt in means.values() for dt in by_dt})
    whole = {m: by_dt for m, by_dt in means.items() if sorted(by_dt) == dts}
    if not whole:
        return "Best single fixed-Δt model over the sweep: none evaluated at every Δt."
    score = {
        m: sum(sum(v) / len(v) for v in by_dt.values()) / len(dts) for m, by_dt in whole.items()
    }
    best = max(sorted(score), key=score.get)
    return (
        f"Best single fixed-Δt model over the sweep: {best} (mean {metric} {score[best]:.3f} "
        f"over the {len(dts)} Δt; the others: "
        + ", ".join(f"{m} {score[m]:.3f}" for m in sorted(score) if m != best)
        + ")."
    )


def write_report(
    records: Iterable[Any],
    out: str | Path,
    *,
    title: str,
    train_dt: float,
    train_range: Sequence[float] | None = None,
    name: str = "sweep",
    command: str | None = None,
    notes: str = "",
    reference: str | None = None,
    margin: float = 0.0,
    correction: str = "holm",
    metric: str = "time_avg_reward",
    rate_margins: Mapping[str, float] | None = None,
    family: Sequence[tuple[str, str, float] | tuple[str, str, float, str]] | None = None,
    specialists: Mapping[str, float] | None = None,
    echo: bool = True,
) -> Verdict:
    """Write a sweep's report under ``out``: ``<name>.csv``, ``<name>.png`` and ``<name>.md``.

    The markdown holds ``title`` as its heading, the command and notes when given,
    the :func:`markdown_table`, optionally the table of paired differences from
    ``reference``, the table of ``action_rms`` where the rows have it, and the
    :func:`~torchrl_tawm.claims.verdict` as a table of claims; then, for each metric of
    ``rate_margins`` (a 0/1 outcome such as ``"success"``), its table, its plot
    ``<name>-<metric>.png`` and its own verdict with the rate interval.

    Args:
        records: the sweep's rows (or records), each with a ``role``.
        out: the output folder; made if missing.

    Keyword Args:
        title (str): the markdown heading and the plot's title; name the task.
        train_dt (float): the fixed-Δt models' training Δt (the verdict's and the
            plot's dashed line).
        train_range (pair of floats, optional): the time-aware models' training
            range (a band on the plot).
        name (str, optional): the files' stem. Defaults to ``"sweep"``.
        command (str, optional): the command that made the sweep.
        notes (str, optional): a paragraph on the settings.
        reference (str, optional): a model to tabulate every other one's
            paired difference from.
        margin (float, optional): the verdict's margin δ. Defaults to ``0``.
        correction (str, optional): the verdict's correction. Defaults to ``"holm"``.
        metric (str, optional): the column reported. Defaults to ``"time_avg_reward"``.
        rate_margins (mapping of str to float, optional): 0/1 metrics judged beside
            ``metric``, each with its margin δ, in a family of its own
            (``interval="rate"``). Defaults to none.
        family (sequence of (candidate, baseline, Δt), optional): the claims the study's
            design stated, judged alone (:func:`~torchrl_tawm.claims.verdict`'s ``family``),
            on ``metric`` and on each rate (its fewer-decisions claims on ``metric``'s
            family alone). Defaults to every comparison the rows allow.
        specialists (mapping of str to float, optional): reference models each trained at
            one Δt (:func:`~torchrl_tawm.claims.verdict`'s ``specialists``): their claims join
            the family, and the report names the best single fixed-Δt model over the sweep.
        echo (bool, optional): print the table and the verdict. Defaults to ``True``.

    Returns:
        The :class:`~torchrl_tawm.claims.Verdict` on ``metric``.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from torchrl_tawm.report import write_report
        >>> rows = [
        ...     {"model": m, "role": r, "seed": 0, "dt": dt, "episode": e,
        ...      "time_avg_reward": -1.0 + bonus * dt + 0.01 * e * (1 + bonus)}
        ...     for m, r, bonus in (("tawm", "time-aware", 2.0), ("base", "fixed-dt", 0.0))
        ...     for dt in (0.1, 0.2) for e in range(3)
        ... ]
        >>> out = Path(tempfile.mkdtemp())
        >>> write_report(rows, out, title="Toy Δt sweep", train_dt=0.1, echo=False).shown
        True
        >>> sorted(p.name for p in out.iterdir())
        ['sweep.csv', 'sweep.md', 'sweep.png']
    """
    from torchrl_tawm.records import write_csv

    rows = _rows(records)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / f"{name}.csv")

    def plot(column: str, path: Path, heading: str) -> None:
        plot_sweep(
            rows,
            path,
            metric=column,
            title=heading,
            train_dt=float(train_dt),
            train_label=f"fixed-Δt training Δt ({float(train_dt):g} s)",
            train_range=train_range,
        )

    plot(metric, out / f"{name}.png", title)
    result = _claims.verdict(
        rows,
        train_dt=float(train_dt),
        margin=margin,
        correction=correction,
        metric=metric,
        family=family,
        specialists=specialists,
    )
    table = markdown_table(rows, metric)
    if reference is not None:
        table += (
            f"\nPaired difference from {reference} (same episode; same training seed where "
            f"{reference} has several):\n\n{markdown_table(rows, metric, reference=reference)}"
        )
    if any(row.get("action_rms") not in (None, "") for row in rows):
        table += (
            "\nHow hard each model acts (`action_rms`: the root mean square of its action over "
            f"an episode, in the policy's units):\n\n{markdown_table(rows, 'action_rms')}"
        )
    head = f"# {title}\n\n"
    if command is not None:
        head += f"Command: `{command}`\n\n"
    if notes:
        head += notes.strip() + "\n\n"
    if result.references:
        head += (
            f"References (beside the comparison, not in it): {', '.join(result.references)}.\n\n"
        )
    if specialists:
        head += (
            "Specialists (each trained at one Δt, judged there): "
            + ", ".join(f"{name} at {dt:g} s" for name, dt in specialists.items())
            + ". "
            + best_fixed_dt(rows, specialists, metric)
            + "\n\n"
        )
    text = head + table + "\n## Claims\n\n" + result.table()
    said = [*result.lines()]
    for rate, rate_margin in (rate_margins or {}).items():
        plot(rate, out / f"{name}-{rate}.png", f"{title}: {rate}")
        judged = _claims.verdict(
            rows,
            train_dt=float(train_dt),
            margin=rate_margin,
            correction=correction,
            metric=rate,
            interval="rate",
            # fewer decisions is a claim of the main family, not of each rate's
            family=None if family is None else [c for c in family if len(c) == 3],
            specialists=specialists,
        )
        text += (
            f"\n## {rate.capitalize()}\n\n{markdown_table(rows, rate)}\n"
            f"Claims on {rate} (a family of their own; the rate interval of "
            f"`torchrl_tawm.claims`):\n\n{judged.table()}"
        )
        said += [f"{rate}: {line}" for line in judged.lines()]
    (out / f"{name}.md").write_text(text)
    if echo:
        print(table)
        print("\n".join(said))
    return result
