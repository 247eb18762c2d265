"""Reporting a Δt sweep: CSV, summary, table, plot and the paired verdict, for any task.

The sweep's records are tidy rows (one per episode, columns
:data:`~torchrl_tawm.records.FIELDS`): :func:`~torchrl_tawm.records.write_csv` and
:func:`~torchrl_tawm.records.read_csv` (:mod:`torchrl_tawm.records`, re-exported
here) store them, :func:`summarize`,
:func:`paired_difference` and :func:`markdown_table` condense them,
:func:`plot_sweep` draws them, :func:`verdict` checks the paper's claims on them
and :func:`write_report` does all of it for one output folder.

This module knows rows, not how they were made: it imports nothing of the
evaluation's runners. A row is a mapping, or any object with a ``row()`` method
returning one (an :class:`~torchrl_tawm.evaluation.EpisodeRecord`). matplotlib and
scipy are imported by the functions that need them.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from torchrl_tawm.dt import DT_RTOL

# FIELDS and the CSV I/O lived here before torchrl_tawm.records: importable from here still.
from torchrl_tawm.records import FIELDS, read_csv, write_csv  # noqa: F401
from torchrl_tawm.records import rows_of as _rows

__all__ = [
    "NOT_SHOWN",
    "write_csv",
    "read_csv",
    "confidence_interval",
    "summarize",
    "paired_difference",
    "markdown_table",
    "plot_sweep",
    "Verdict",
    "verdict",
    "write_report",
]

#: The words a verdict line ends with when its claim is not shown: not clearly above a
#: baseline above the training Δt, or below it at the training Δt.
NOT_SHOWN = ("NOT clearly above", "BELOW")


def confidence_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float, int]:
    """The mean, the half-width of its Student-t confidence interval, and n.

    The half-width is ``t_{(1+level)/2, n-1} · s / sqrt(n)`` with ``s`` the sample
    standard deviation; it is ``nan`` for ``n < 2``.

    Examples:
        >>> from torchrl_tawm.report import confidence_interval
        >>> mean, half, n = confidence_interval([1.0, 2.0, 3.0])
        >>> mean, round(half, 3), n
        (2.0, 2.484, 3)
    """
    from scipy import stats

    n = len(values)
    if n == 0:
        raise ValueError("confidence_interval needs at least one value.")
    mean = sum(values) / n
    if n < 2:
        return mean, math.nan, n
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    half = float(stats.t.ppf((1 + level) / 2, n - 1)) * math.sqrt(var / n)
    return mean, half, n


def summarize(records: Iterable[Any], metric: str = "time_avg_reward") -> list[dict]:
    """Mean, 95% interval and n of ``metric`` per (model, Δt), n being the episodes run.

    Examples:
        >>> from torchrl_tawm.report import summarize
        >>> rows = [{"model": "a", "dt": 0.1, "time_avg_reward": r} for r in (-1.0, -0.5)]
        >>> [(s["model"], s["dt"], s["mean"], s["n"]) for s in summarize(rows)]
        [('a', 0.1, -0.75, 2)]
    """
    groups: dict[tuple[str, float], list[float]] = {}
    for row in _rows(records):
        value = row.get(metric)
        if value is None or value == "":
            continue
        groups.setdefault((row["model"], float(row["dt"])), []).append(float(value))
    out = []
    for (model, dt), values in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1])):
        mean, half, n = confidence_interval(values)
        out.append({"model": model, "dt": dt, "mean": mean, "ci95": half, "n": n})
    return out


def paired_difference(
    records: Iterable[Any],
    model: str,
    reference: str,
    dt: float,
    metric: str = "time_avg_reward",
) -> dict | None:
    """``model`` minus ``reference`` at ``dt``, episode by episode: mean, 95% interval, n.

    The sweep seeds episode ``i`` of a Δt identically for every model (same
    initial state), so the per-episode difference removes the spread of initial
    states that dominates each model's own interval. Episodes are matched on
    (training seed, episode); ``None`` when no episode is in both.

    Examples:
        >>> from torchrl_tawm.report import paired_difference
        >>> rows = [
        ...     {"model": m, "seed": 0, "dt": 0.1, "episode": i, "time_avg_reward": r + i}
        ...     for m, r in (("a", -0.5), ("b", -0.6)) for i in range(3)
        ... ]
        >>> d = paired_difference(rows, "a", "b", 0.1)
        >>> round(d["mean"], 6), d["n"]
        (0.1, 3)
    """
    values: dict[str, dict[tuple[int, int], float]] = {model: {}, reference: {}}
    for row in _rows(records):
        if row["model"] in values and float(row["dt"]) == float(dt):
            value = row.get(metric)
            if value is not None and value != "":
                key = (int(row.get("seed", 0)), int(row["episode"]))
                values[row["model"]][key] = float(value)
    common = sorted(values[model].keys() & values[reference].keys())
    if not common:
        return None
    mean, half, n = confidence_interval([values[model][k] - values[reference][k] for k in common])
    return {
        "model": model,
        "reference": reference,
        "dt": float(dt),
        "mean": mean,
        "ci95": half,
        "n": n,
    }


def markdown_table(
    records: Iterable[Any],
    metric: str = "time_avg_reward",
    reference: str | None = None,
) -> str:
    """A markdown table: one row per Δt, one column per model, ``mean ± ci95 (n)``.

    With ``reference``, a cell is instead that model's :func:`paired_difference`
    from ``reference`` (per-episode, at the same training seed and episode), and
    ``reference`` has no column of its own.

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
    summary = summarize(records, metric)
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
                s, sign = paired_difference(records, model, reference, dt, metric), "+"
            if s is None:
                cells.append("")
            elif math.isnan(s["ci95"]):
                cells.append(f"{s['mean']:{sign}.3f} (n={s['n']})")
            else:
                cells.append(f"{s['mean']:{sign}.3f} ± {s['ci95']:.3f} (n={s['n']})")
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
        label = f"{model} (n={n[0]})" if len(n) == 1 else f"{model} (n={n[0]}–{n[-1]})"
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


@dataclass
class Verdict:
    """What :func:`verdict` found.

    Attributes:
        claims (list of str): one line per comparison, above the training Δt,
            at it, then below it; a claim not shown ends with one of :data:`NOT_SHOWN`.
        summary (str): ``"every claim shown (N comparisons)"``, ``"K of N claims
            not shown"``, or ``"no comparison made: <why>"`` when there is no claim.

    Examples:
        >>> from torchrl_tawm import verdict
        >>> rows = [
        ...     {"model": m, "integrator": i, "seed": 0, "dt": 0.2, "episode": e,
        ...      "time_avg_reward": r + 0.01 * e}
        ...     for m, i, r in (("tawm", "euler", -0.8), ("base", "none", -1.6)) for e in range(3)
        ... ]
        >>> result = verdict(rows, train_dt=0.1)
        >>> result.shown, result.failed, result.summary
        (True, [], 'every claim shown (1 comparison)')
    """

    claims: list[str]
    summary: str

    @property
    def failed(self) -> list[str]:
        """The claims not shown."""
        return [line for line in self.claims if line.endswith(NOT_SHOWN)]

    @property
    def shown(self) -> bool:
        """Whether there was at least one claim and every one was shown."""
        return bool(self.claims) and not self.failed

    def lines(self) -> list[str]:
        """The claims, then the summary."""
        return [*self.claims, self.summary]

    def markdown(self) -> str:
        """The claims and summary as a bullet list."""
        return "".join(f"- {line}\n" for line in self.lines())


def _model_integrators(rows: list[dict]) -> dict[str, set[str]]:
    found: dict[str, set[str]] = {}
    for row in rows:
        found.setdefault(str(row["model"]), set()).add(str(row.get("integrator") or ""))
    return found


def _check_names(argument: str, names: Iterable[str], models: list[str]) -> list[str]:
    names = list(names)
    unknown = [name for name in names if name not in models]
    if unknown:
        raise ValueError(
            f"{argument} names {unknown}, which are not among the sweep's models {models}."
        )
    return names


def verdict(
    records: Iterable[Any],
    *,
    train_dt: float,
    candidates: Sequence[str] | None = None,
    baselines: Sequence[str] | None = None,
    exclude: Sequence[str] = (),
    metric: str = "time_avg_reward",
) -> Verdict:
    """The paper's claims, checked episode by episode on a sweep's rows.

    Every model meets the same initial states (episode ``i`` of a Δt is seeded
    alike), so the test is the paired one. A time-aware model (a *candidate*) is
    compared with each fixed-Δt model (a *baseline*) at every Δt where both ran:

    - above the training Δt, the claim is that the candidate is *clearly above*:
      the 95% interval of the per-episode difference lies above zero (else the
      line ends with ``NOT clearly above``);
    - at and below the training Δt, that it is *not below*: *within noise* (the
      interval contains zero) or above (else the line ends with ``BELOW``).

    Each line also gives both models' own intervals.

    Args:
        records: the sweep's rows (or records).

    Keyword Args:
        train_dt (float): the baselines' training Δt, in seconds.
        candidates (sequence of str, optional): the time-aware models. Defaults to
            the models whose rows record an integrator other than ``"none"``.
        baselines (sequence of str, optional): the models they are compared with.
            Defaults to the models whose rows record the integrator ``"none"``.
        exclude (sequence of str, optional): models left out of both, e.g. a
            reference trained at another Δt. Defaults to ``()``.
        metric (str, optional): the column compared. Defaults to ``"time_avg_reward"``.

    Returns:
        A :class:`Verdict`.

    Raises:
        ValueError: if ``train_dt`` is not a positive number of seconds, or
            ``candidates``, ``baselines`` or ``exclude`` name a model the rows do
            not hold.

    Examples:
        >>> from torchrl_tawm.report import verdict
        >>> rows = [
        ...     {"model": m, "integrator": i, "seed": 0, "dt": dt, "episode": e,
        ...      "time_avg_reward": -1.0 + bonus * dt + 0.01 * e}
        ...     for m, i, bonus in (("tawm", "euler", 2.0), ("base", "none", 0.0))
        ...     for dt in (0.1, 0.2) for e in range(3)
        ... ]
        >>> result = verdict(rows, train_dt=0.1)
        >>> result.summary
        'every claim shown (2 comparisons)'
        >>> result.claims[1]
        'Δt=0.1 (training): tawm -0.790±0.025 vs base -0.990±0.025; paired difference +0.200±0.000 (n=3): above'
        >>> verdict([r for r in rows if r["model"] == "tawm"], train_dt=0.1).summary
        "no comparison made: no baseline (a model whose integrator is 'none') among ['tawm']"
    """
    if isinstance(train_dt, bool) or not isinstance(train_dt, (int, float)) or not train_dt > 0:
        raise ValueError(f"train_dt must be a positive number of seconds, got {train_dt!r}.")
    rows = _rows(records)
    integrators = _model_integrators(rows)
    models = sorted(integrators)
    left_out = set(_check_names("exclude", exclude, models))
    if candidates is None:
        candidates = [m for m in models if integrators[m] - {"none", ""}]
    if baselines is None:
        baselines = [m for m in models if integrators[m] == {"none"}]
    candidates = [m for m in _check_names("candidates", candidates, models) if m not in left_out]
    baselines = [m for m in _check_names("baselines", baselines, models) if m not in left_out]
    kept = sorted(m for m in models if m not in left_out)

    by = {(s["model"], s["dt"]): s for s in summarize(rows, metric)}
    dts = sorted({dt for _, dt in by})

    def line(t: str, b: str, dt: float, label: str) -> str | None:
        a, s = by.get((t, dt)), by.get((b, dt))
        d = paired_difference(rows, t, b, dt, metric)
        if a is None or s is None or d is None:
            return None
        low, high = d["mean"] - d["ci95"], d["mean"] + d["ci95"]
        if label == "above":
            word = "clearly above" if low > 0 else NOT_SHOWN[0]
        else:
            within = low <= 0 <= high
            word = "within noise" if within else ("above" if low > 0 else NOT_SHOWN[1])
        return (
            f"Δt={dt:g}{' (training)' if label == 'train' else ''}: {t} "
            f"{a['mean']:.3f}±{a['ci95']:.3f} vs {b} {s['mean']:.3f}±{s['ci95']:.3f}; "
            f"paired difference {d['mean']:+.3f}±{d['ci95']:.3f} (n={d['n']}): {word}"
        )

    def is_train(dt: float) -> bool:
        return abs(dt - train_dt) <= DT_RTOL * train_dt

    claims: list[str | None] = []
    for t in candidates:
        for dt in dts:
            if dt > train_dt and not is_train(dt):
                claims += [line(t, b, dt, "above") for b in baselines]
        for dt in dts:
            if is_train(dt):
                claims += [line(t, b, dt, "train") for b in baselines]
        for dt in dts:
            if dt < train_dt and not is_train(dt):
                claims += [line(t, b, dt, "below") for b in baselines]
    shown = [x for x in claims if x is not None]
    if not candidates:
        summary = (
            f"no comparison made: no time-aware model (an integrator other than 'none') "
            f"among {kept}"
        )
    elif not baselines:
        summary = (
            f"no comparison made: no baseline (a model whose integrator is 'none') among {kept}"
        )
    elif not shown:
        summary = f"no comparison made: no Δt holds episodes of both {candidates} and {baselines}"
    else:
        failed = [x for x in shown if x.endswith(NOT_SHOWN)]
        summary = (
            f"{len(failed)} of {len(shown)} claims not shown"
            if failed
            else f"every claim shown ({len(shown)} comparison{'s' if len(shown) > 1 else ''})"
        )
    return Verdict(claims=shown, summary=summary)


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
    exclude: Sequence[str] = (),
    metric: str = "time_avg_reward",
    echo: bool = True,
) -> Verdict:
    """Write a sweep's report under ``out``: ``<name>.csv``, ``<name>.png`` and ``<name>.md``.

    The markdown holds ``title`` as its heading, the command and notes when given,
    the :func:`markdown_table`, optionally the table of per-episode differences from
    ``reference``, and the :func:`verdict`.

    Args:
        records: the sweep's rows (or records).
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
            per-episode difference from.
        exclude (sequence of str, optional): models the verdict leaves out.
        metric (str, optional): the column reported. Defaults to ``"time_avg_reward"``.
        echo (bool, optional): print the table and the verdict. Defaults to ``True``.

    Returns:
        The :class:`Verdict`.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from torchrl_tawm.report import write_report
        >>> rows = [
        ...     {"model": m, "integrator": i, "seed": 0, "dt": dt, "episode": e,
        ...      "time_avg_reward": -1.0 + bonus * dt + 0.01 * e}
        ...     for m, i, bonus in (("tawm", "euler", 2.0), ("base", "none", 0.0))
        ...     for dt in (0.1, 0.2) for e in range(3)
        ... ]
        >>> out = Path(tempfile.mkdtemp())
        >>> write_report(rows, out, title="Toy Δt sweep", train_dt=0.1, echo=False).summary
        'every claim shown (2 comparisons)'
        >>> sorted(p.name for p in out.iterdir())
        ['sweep.csv', 'sweep.md', 'sweep.png']
    """
    rows = _rows(records)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / f"{name}.csv")
    plot_sweep(
        rows,
        out / f"{name}.png",
        metric=metric,
        title=title,
        train_dt=float(train_dt),
        train_label=f"fixed-Δt training Δt ({float(train_dt):g} s)",
        train_range=train_range,
    )
    result = verdict(rows, train_dt=float(train_dt), exclude=exclude, metric=metric)
    table = markdown_table(rows, metric)
    if reference is not None:
        table += (
            f"\nPer-episode difference from {reference} (same training seed and episode):"
            f"\n\n{markdown_table(rows, metric, reference=reference)}"
        )
    head = f"# {title}\n\n"
    if command is not None:
        head += f"Command: `{command}`\n\n"
    if notes:
        head += notes.strip() + "\n\n"
    (out / f"{name}.md").write_text(head + table + "\n" + result.markdown())
    if echo:
        print(table)
        print("\n".join(result.lines()))
    return result
