"""What a training run's data held: its budgets and its transitions by Δt.

A run is judged by two budgets (docs/results.md, "Both budgets"): the environment steps
(decisions) and updates that every study equalizes, and the simulated time those steps
span, which is what a robot pays for. :func:`run_coverage` reads both, and the histogram
of the run's transitions and episodes over octaves of the training range, from the
replay buffer and run state of its last checkpoint (the buffer holds every transition of
a run whose ``buffer_size`` is its ``total_steps``, the recipe's default).
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from collections.abc import Collection
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDict
from torchrl.checkpoint import Checkpoint

from torchrl_tawm import read_csv
from torchrl_tawm.dt import DT_RTOL

from .checkpoints import intact_checkpoint
from .envs import (
    decision_span,
    describe_draw,
    episode_steps,
    make_env,
    make_sampler,
    redraws,
    train_range,
)

#: the columns of a run's budget row (``budgets.csv``)
BUDGET_FIELDS = (
    "run",
    "model",
    "seed",
    "steps",
    "updates",
    "episodes",
    "simulated_time",
    "mean_dt",
    "buffer_transitions",
)
#: the columns of a run's histogram rows (``<run>.csv``)
BIN_FIELDS = ("run", "model", "seed", "dt_low", "dt_high", "transitions", "episodes", "time")
#: the columns of a run's training episodes (``episodes/<run>.csv``)
EPISODE_FIELDS = (
    "run", "model", "seed", "episode", "last_step", "steps", "dt", "dt_low", "dt_high",
    "return", "success",
)  # fmt: skip
#: the budgets' file in a coverage folder
BUDGETS = "budgets.csv"
#: the folder of a coverage folder that holds each run's training episodes
EPISODES = "episodes"


def octave_edges(dt_min: float, dt_max: float) -> list[float]:
    """Bin edges ``dt_min · 2^k`` up to ``dt_max`` (the last bin may be a partial octave).

    Examples:
        >>> octave_edges(0.01, 0.2)
        [0.01, 0.02, 0.04, 0.08, 0.16, 0.2]
        >>> octave_edges(0.01, 0.16)
        [0.01, 0.02, 0.04, 0.08, 0.16]
    """
    if not 0 < dt_min < dt_max:
        raise ValueError(f"octave_edges needs 0 < dt_min < dt_max, got {dt_min}, {dt_max}.")
    count = math.log2(dt_max / dt_min)
    whole = math.floor(count + 1e-9)
    edges = [dt_min * 2.0**k for k in range(whole + 1)]
    if count - whole > 1e-9:
        edges.append(dt_max)
    return edges


def histogram(
    dt: torch.Tensor, episode: torch.Tensor, edges: list[float]
) -> list[tuple[float, float, int, int, float]]:
    """``(low, high, transitions, episodes, seconds)`` per bin ``[low, high)`` (the last closed).

    An episode counts in every bin that holds one of its transitions. A Δt outside the
    edges (a fixed-Δt run outside the training range) is put in a bin of its own.

    Examples:
        >>> dt = torch.tensor([0.01, 0.01, 0.05, 0.05, 0.2])
        >>> episode = torch.tensor([0, 0, 1, 1, 2])
        >>> [row[2:4] for row in histogram(dt, episode, [0.01, 0.02, 0.04, 0.08, 0.16, 0.2])]
        [(2, 1), (0, 0), (2, 1), (0, 0), (1, 1)]
    """
    dt, episode = dt.reshape(-1).double(), episode.reshape(-1)
    tol = DT_RTOL  # Δt is float32
    inside = (dt >= edges[0] * (1 - tol)) & (dt <= edges[-1] * (1 + tol))
    rows = []
    for i, (low, high) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        rows.append(_bin(low, high, dt, episode, _in_bin(dt, low, high, i == len(edges) - 2)))
    for value in sorted(set(dt[~inside].tolist())):
        rows.append(_bin(value, value, dt, episode, dt == value))
    return rows


def _in_bin(dt: torch.Tensor, low: float, high: float, last: bool) -> torch.Tensor:
    """Where ``dt`` lies in ``[low, high)`` (``[low, high]`` for the last bin), to float32's tolerance."""
    tol = DT_RTOL
    upper = dt <= high * (1 + tol) if last else dt < high * (1 - tol)
    return (dt >= low * (1 - tol)) & upper


def _bin(low, high, dt, episode, mask) -> tuple[float, float, int, int, float]:
    return (
        float(low),
        float(high),
        int(mask.sum()),
        int(episode[mask].unique().numel()),
        float(dt[mask].sum()),
    )


def training_data(run_dir: str | Path) -> tuple[DictConfig, dict, TensorDict]:
    """The config, run state and replay-buffer transitions of the run in ``run_dir`` (its last checkpoint).

    Raises:
        ValueError: if the checkpoint holds no replay buffer
            (``checkpoint.include_replay_buffer=false``).
    """
    run_dir = Path(run_dir)
    checkpoint = intact_checkpoint(run_dir / "checkpoints")
    cfg = OmegaConf.create(Checkpoint.read_component(checkpoint, "config"))
    state = Checkpoint.read_component(checkpoint, "run_state")
    manifest = json.loads((checkpoint / "manifest.json").read_text())
    entry = manifest["components"].get("replay_buffer")
    if entry is None:
        raise ValueError(
            f"The checkpoint {checkpoint} holds no replay buffer (the run was trained with "
            "checkpoint.include_replay_buffer=false): its training data cannot be read."
        )
    storage = checkpoint / entry["path"] / "storage"
    length = int(json.loads((storage / "storage_metadata.json").read_text())["len"])
    return cfg, state, TensorDict.load_memmap(storage)[:length]


def run_coverage(run_dir: str | Path) -> tuple[dict, list[dict]]:
    """The budget row and the histogram rows of the run in ``run_dir`` (its last checkpoint).

    Raises:
        ValueError: if the checkpoint holds no replay buffer
            (``checkpoint.include_replay_buffer=false``).
    """
    run_dir = Path(run_dir)
    return _coverage_rows(run_dir.name, *training_data(run_dir))


def _coverage_rows(
    name: str, cfg: DictConfig, state: dict, data: TensorDict
) -> tuple[dict, list[dict]]:
    length = data.shape[0]
    dt = data["dt"].reshape(-1)
    episode = data["collector", "traj_ids"].reshape(-1)
    model, seed = str(cfg.model.name), int(cfg.seed)
    span = decision_span(cfg.env)  # simulated seconds per second of Δt
    seconds = float(dt.double().sum()) * span
    budget = {
        "run": name,
        "model": model,
        "seed": seed,
        "steps": int(state["collected_frames"]),
        "updates": int(state["updates"]),
        "episodes": int(episode.unique().numel()),
        "simulated_time": round(seconds, 4),
        "mean_dt": round(seconds / span / max(1, length), 6),
        "buffer_transitions": length,
    }
    bins = [
        dict(zip(BIN_FIELDS, (name, model, seed, low, high, n, k, round(t * span, 4)), strict=True))
        for low, high, n, k, t in histogram(dt, episode, octave_edges(*train_range(cfg)))
    ]
    return budget, bins


def episode_table(
    data: TensorDict, edges: list[float]
) -> list[tuple[int, int, int, float, float, float, float, bool | None]]:
    """Each episode of the transitions ``data``, in the order they were collected.

    ``(episode, last_step, steps, dt, low, high, return, success)``: its trajectory id,
    the index of its last transition (the environment steps collected when it ended, less
    one), its decisions, its mean Δt and the bin ``[low, high)`` of ``edges`` that holds it
    (as :func:`histogram` bins a transition), the sum of its rewards, and whether its last
    transition succeeded (``None`` where the data has no ``("next", "success")``).

    Examples:
        >>> data = TensorDict({
        ...     "dt": torch.tensor([[0.01], [0.01], [0.05], [0.05], [0.05]]),
        ...     ("collector", "traj_ids"): torch.tensor([0, 0, 1, 1, 1]),
        ...     ("next", "reward"): torch.tensor([[1.0], [2.0], [0.5], [0.5], [0.5]]),
        ...     ("next", "success"): torch.tensor([[False], [True], [False], [False], [False]]),
        ... }, batch_size=[5])
        >>> for row in episode_table(data, [0.01, 0.02, 0.04, 0.08]):
        ...     print(row[:3], round(row[3], 3), row[4:])
        (0, 1, 2) 0.01 (0.01, 0.02, 3.0, True)
        (1, 4, 3) 0.05 (0.04, 0.08, 1.5, False)
    """
    traj = data["collector", "traj_ids"].reshape(-1)
    ids, inverse = torch.unique(traj, return_inverse=True)
    count = len(ids)
    position = torch.arange(traj.numel())
    last = torch.zeros(count, dtype=torch.long).scatter_reduce(0, inverse, position, "amax")
    steps = torch.zeros(count, dtype=torch.long).index_add_(0, inverse, torch.ones_like(traj))
    dt = data["dt"].reshape(-1).double()
    mean_dt = torch.zeros(count, dtype=torch.double).index_add_(0, inverse, dt) / steps
    reward = data["next", "reward"].reshape(-1).double()
    returns = torch.zeros(count, dtype=torch.double).index_add_(0, inverse, reward)
    success = data.get(("next", "success"), None)
    if success is not None:
        success = success.reshape(-1)[last]
    low, high = mean_dt.clone(), mean_dt.clone()  # outside the edges: a bin of its own
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        mask = _in_bin(mean_dt, lo, hi, i == len(edges) - 2)  # the bins are disjoint
        low[mask], high[mask] = lo, hi
    rows = []
    for k in torch.argsort(last).tolist():  # collection order
        rows.append(
            (
                int(ids[k]),
                int(last[k]),
                int(steps[k]),
                float(mean_dt[k]),
                float(low[k]),
                float(high[k]),
                float(returns[k]),
                None if success is None else bool(success[k]),
            )
        )
    return rows


def run_episodes(run_dir: str | Path) -> list[dict]:
    """The rows of ``episodes/<run>.csv``: each training episode of the run in ``run_dir``.

    Read from the replay buffer of its last checkpoint, as :func:`run_coverage` reads it;
    :func:`episode_table` says what each column holds.

    Raises:
        ValueError: if the checkpoint holds no replay buffer.
    """
    run_dir = Path(run_dir)
    cfg, _, data = training_data(run_dir)
    return _episode_rows(run_dir.name, cfg, data)


def _episode_rows(name: str, cfg: DictConfig, data: TensorDict) -> list[dict]:
    model, seed = str(cfg.model.name), int(cfg.seed)
    rows = []
    for episode, last, steps, dt, low, high, ret, success in episode_table(
        data, octave_edges(*train_range(cfg))
    ):
        flag = "" if success is None else int(success)
        values = (
            name,
            model,
            seed,
            episode,
            last,
            steps,
            round(dt, 9),
            low,
            high,
            round(ret, 6),
            flag,
        )
        rows.append(dict(zip(EPISODE_FIELDS, values, strict=True)))
    return rows


def plot_learning(out: Path, windows: int = 10) -> Path:
    """``<out>/learning.png``: each model's training episodes by octave of Δt, against steps.

    One panel per octave (a fixed Δt outside the training range has its own); in each, the
    mean over a model's runs of its episodes' success rate (or return, where the records
    hold no success) in each of ``windows`` equal spans of environment steps, a window a
    run has no episode in left out. Each run is drawn faintly beside the mean.

    Raises:
        FileNotFoundError: if ``out/episodes`` holds no run's records.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = sorted((out / EPISODES).glob("*.csv"))
    if not paths:
        raise FileNotFoundError(f"{out / EPISODES} holds no training episodes (<run>.csv).")
    runs = {path.stem: read_csv(path) for path in paths}
    rows = [r for run in runs.values() for r in run]
    metric = "success" if all(r["success"] != "" for r in rows) else "return"
    total = 1 + max(int(r["last_step"]) for r in rows)
    width = total / windows
    bins = sorted({(float(r["dt_low"]), float(r["dt_high"])) for r in rows})
    models = sorted({r["model"] for r in rows})
    centres = [(w + 0.5) * width for w in range(windows)]
    fig, axes = plt.subplots(
        1, len(bins), figsize=(2.6 * len(bins) + 0.6, 3.6), dpi=120, sharey=True, squeeze=False
    )
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, key in zip(axes[0], bins, strict=True):
        for m, model in enumerate(models):
            curves = []
            for run_rows in runs.values():
                mine = [r for r in run_rows if r["model"] == model
                        and (float(r["dt_low"]), float(r["dt_high"])) == key]  # fmt: skip
                if not mine:
                    continue
                sums, counts = [0.0] * windows, [0] * windows
                for r in mine:
                    w = min(windows - 1, int(int(r["last_step"]) / width))
                    sums[w] += float(r[metric])
                    counts[w] += 1
                curve = [s / c if c else math.nan for s, c in zip(sums, counts, strict=True)]
                ax.plot(centres, curve, color=colours[m % len(colours)], alpha=0.25, lw=0.8)
                curves.append(curve)
            if curves:
                mean = [
                    sum(v) / len(v) if (v := [c[w] for c in curves if not math.isnan(c[w])])
                    else math.nan
                    for w in range(windows)
                ]  # fmt: skip
                ax.plot(centres, mean, "o-", color=colours[m % len(colours)], ms=3,
                        label=f"{model} ({len(curves)} run{'s' if len(curves) > 1 else ''})")  # fmt: skip
        low, high = key
        ax.set_title(f"Δt {low:g} s" if low == high else f"Δt in [{low:g}, {high:g}) s", fontsize=9)
        ax.set_xlabel("environment steps")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel(f"training episodes' {metric}")
    labels = {}  # each model once, from whichever panel drew it
    for ax in axes[0]:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            labels.setdefault(label, handle)
    fig.legend(labels.values(), labels.keys(), loc="lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(
        f"Training episodes by Δt: {metric} per {width:,.0f}-step window "
        "(thick: mean over runs; faint: each run)",
        fontsize=9,
    )
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    path = out / "learning.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def steps_for_simulated_time(cfg, seconds: float) -> int:
    """The fewest environment steps whose transitions span ``seconds`` of simulated time.

    A training run of ``cfg`` (its model, seed and Δt sampler) meets its episodes in a
    fixed order: the training environment draws episode ``k``'s Δt at its ``k``-th reset,
    from the run's seed, and an episode at Δt lasts :func:`~recipe.envs.episode_steps`
    decisions. So the simulated time of the first ``n`` steps is known before training:
    this replays the resets of the run's own environment (the sampler, its seed and the
    transform as :class:`~recipe.training.TrainingRun` builds them) and counts. A run
    given these steps (``main_job.py --simulated-time``) holds ``seconds`` of simulated
    time to within its last decision's Δt, whatever its sampler draws.

    Raises:
        ValueError: if ``seconds`` is not positive, or the run collects from more than one
            environment (their episodes interleave in the collector's order, not the
            resets').
    """
    if not seconds > 0:
        raise ValueError(f"seconds must be positive, got {seconds!r}.")
    draws = redraws(cfg.dt)
    if draws["per_step"] or draws["segment_steps"] is not None or draws["segment_time"] is not None:
        raise ValueError(
            "A simulated-time budget is counted from each episode's Δt, drawn at its reset; "
            f"this run redraws Δt within episodes ({describe_draw(cfg.dt)})."
        )
    workers = int(cfg.collector.workers)
    if int(cfg.num_envs) != 1 or workers != 1:
        raise ValueError(
            "A simulated-time budget is counted for one environment in one process "
            f"(num_envs=1, collector=single); this run has num_envs={cfg.num_envs} and "
            f"{workers} worker(s)."
        )
    seed = int(cfg.seed)
    span = decision_span(cfg.env)
    env = make_env(cfg, make_sampler(cfg, seed), seed)
    spanned, steps = 0.0, 0
    try:
        while spanned < seconds * (1 - 1e-9):
            dt = env.reset()["dt"].reshape(-1)[:1].double()  # float32, as the buffer holds it
            length = episode_steps(cfg, float(dt))
            needed = math.ceil((seconds - spanned) / (float(dt) * span) * (1 - 1e-9))
            take = min(length, needed)
            spanned += float(dt.expand(take).sum()) * span
            steps += take
    finally:
        env.close()
    return steps


def _write(path: Path, fields: tuple[str, ...], rows: list[dict]) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)


def plot_coverage(out: Path) -> Path:
    """``<out>/coverage.png`` from the run CSVs in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shares: dict[str, dict[tuple[float, float], list[float]]] = defaultdict(dict)
    for path in sorted(out.glob("*.csv")):
        if path.name == BUDGETS:
            continue
        with path.open() as file:
            rows = list(csv.DictReader(file))
        total = sum(int(r["transitions"]) for r in rows)
        for r in rows:
            key = (float(r["dt_low"]), float(r["dt_high"]))
            shares[r["model"]].setdefault(key, []).append(int(r["transitions"]) / max(1, total))
    bins = sorted({key for model in shares.values() for key in model})
    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=120)
    width = 0.8 / max(1, len(shares))
    for m, (model, by_bin) in enumerate(sorted(shares.items())):
        xs = [i + (m - (len(shares) - 1) / 2) * width for i in range(len(bins))]
        means = [sum(by_bin.get(b, [0])) / max(1, len(by_bin.get(b, [0]))) for b in bins]
        seeds = max(len(v) for v in by_bin.values())
        ax.bar(xs, means, width, label=f"{model} ({seeds} run{'s' if seeds > 1 else ''})")
        for x, b in zip(xs, bins, strict=True):
            values = by_bin.get(b, [])
            ax.plot([x] * len(values), values, ".", color="k", ms=3)
    ax.set_xticks(range(len(bins)))
    ax.set_xticklabels([f"{lo:g}" if lo == hi else f"[{lo:g}, {hi:g})" for lo, hi in bins])
    ax.set_xlabel("training Δt [s]")
    ax.set_ylabel("share of the run's transitions")
    ax.set_title("Training data by Δt (bars: mean over runs; dots: each run)")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "coverage.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def write_coverage(runs: list[str | Path], out: str | Path) -> Path:
    """Write each run's histogram ``<out>/<run>.csv``, its row of ``<out>/budgets.csv``, the plots.

    Rows of other runs already in ``budgets.csv`` are kept, a run's own replaced; the
    plot ``<out>/coverage.png`` is drawn from every run CSV in ``out``. Each run's
    training episodes go to ``<out>/episodes/<run>.csv`` (:func:`run_episodes`), drawn in
    ``<out>/learning.png`` (:func:`plot_learning`). Returns the coverage plot's path.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    budgets_path = out / BUDGETS
    budgets = {}
    if budgets_path.exists():
        with budgets_path.open() as file:
            budgets = {row["run"]: row for row in csv.DictReader(file)}
    (out / EPISODES).mkdir(exist_ok=True)
    for run in runs:
        cfg, state, data = training_data(run)  # the replay buffer, read once for both records
        budget, bins = _coverage_rows(Path(run).name, cfg, state, data)
        budgets[budget["run"]] = budget
        _write(out / f"{budget['run']}.csv", BIN_FIELDS, bins)
        episodes = _episode_rows(budget["run"], cfg, data)
        _write(out / EPISODES / f"{budget['run']}.csv", EPISODE_FIELDS, episodes)
        print(
            f"{budget['run']}: {budget['steps']} steps, {budget['updates']} updates, "
            f"{budget['episodes']} episodes, {budget['simulated_time']:.1f} s simulated"
        )
    _write(budgets_path, BUDGET_FIELDS, [budgets[k] for k in sorted(budgets)])
    if runs:
        plot_learning(out)
    return plot_coverage(out)


def budget_table(path: str | Path, runs: Collection[str] | None = None) -> str:
    """Each model's runs, steps, updates, episodes and simulated time (mean, min–max over runs).

    ``runs`` (run names) keeps only those rows of ``path``; by default every row.

    Examples:
        >>> import tempfile
        >>> path = Path(tempfile.mkdtemp()) / "budgets.csv"
        >>> _ = path.write_text(
        ...     "run,model,seed,steps,updates,episodes,simulated_time,mean_dt,buffer_transitions\\n"
        ...     "a-seed0,a,0,100,90,3,5.0,0.05,100\\na-seed1,a,1,100,90,4,7.0,0.07,100\\n"
        ... )
        >>> print(budget_table(path))
        | model | runs | steps | updates | episodes | simulated time [s] |
        |---|---|---|---|---|---|
        | a | 2 | 100 | 90 | 3.5 (3.0–4.0) | 6.0 (5.0–7.0) |
        <BLANKLINE>
    """
    by_model: dict[str, list[dict]] = {}
    with Path(path).open() as file:
        for row in csv.DictReader(file):
            if runs is None or row["run"] in runs:
                by_model.setdefault(row["model"], []).append(row)

    def spread(rows: list[dict], key: str, fmt: str) -> str:
        values = [float(r[key]) for r in rows]
        mean = sum(values) / len(values)
        if min(values) == max(values):
            return f"{mean:{fmt}}"
        return f"{mean:{fmt}} ({min(values):{fmt}}–{max(values):{fmt}})"

    lines = [
        "| model | runs | steps | updates | episodes | simulated time [s] |",
        "|---|---|---|---|---|---|",
    ]
    for model, rows in sorted(by_model.items()):
        lines.append(
            f"| {model} | {len(rows)} | {spread(rows, 'steps', '.0f')} | "
            f"{spread(rows, 'updates', '.0f')} | {spread(rows, 'episodes', '.1f')} | "
            f"{spread(rows, 'simulated_time', '.1f')} |"
        )
    return "\n".join(lines) + "\n"


def budgets_note(path: str | Path, runs: Collection[str] | None = None) -> str:
    """The report's paragraph on the training runs' budgets: :func:`budget_table` under a heading line."""
    return f"\n\nThe training runs' budgets ({path}):\n\n{budget_table(path, runs)}"
