"""The Δt sweep: run agents at each evaluation Δt, keep tidy records, summarise and plot.

An agent is anything that, given an evaluation Δt, returns a TorchRL policy to
run at that Δt: the time-aware model is simply told the Δt (it reads ``"dt"``),
a fixed-Δt baseline is given a planner that repeats its action or applies its
dynamics ``ceil(Δt/Δt_train)`` times. The records are tidy rows (one per
episode) that :func:`write_csv`, :func:`summarize`, :func:`markdown_table` and
:func:`plot_sweep` consume.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = [
    "SweepAgent",
    "EpisodeRecord",
    "run_episodes",
    "dt_sweep",
    "summarize",
    "write_csv",
    "read_csv",
    "markdown_table",
    "plot_sweep",
    "confidence_interval",
]

#: The columns of a sweep's CSV, in order.
FIELDS = (
    "model",
    "integrator",
    "seed",
    "dt",
    "episode",
    "return",
    "time_avg_reward",
    "success",
    "steps",
)


@dataclass
class SweepAgent:
    """A trained model as the sweep sees it.

    Args:
        name (str): the label in records and plots, e.g. ``"TAWM-euler"`` or
            ``"baseline-repeat"``.
        policy_for (callable): ``policy_for(dt)`` returns the policy to run at the
            evaluation time step ``dt``.
        integrator (str, optional): recorded as is. Defaults to ``""``.
        seed (int, optional): the training seed, recorded as is. Defaults to ``0``.
        policy_key (callable, optional): ``policy_key(dt)`` names the policy that
            ``policy_for(dt)`` runs. Agents of one sweep whose keys at a Δt are equal
            (and not ``None``) run the same policy there, so :func:`dt_sweep` runs
            those episodes once and records them under each agent, e.g. a fixed-Δt
            baseline's ``repeat`` and ``adjusted`` variants at or below its training
            Δt, where both take one model step per decision. Defaults to ``None``
            (always run).
    """

    name: str
    policy_for: Callable[[float], Callable[[TensorDictBase], TensorDictBase]]
    integrator: str = ""
    seed: int = 0
    policy_key: Callable[[float], Hashable | None] | None = None


@dataclass
class EpisodeRecord:
    """One episode of the sweep: a tidy row."""

    model: str
    integrator: str
    seed: int
    dt: float
    episode: int
    return_: float
    time_avg_reward: float
    success: float | None = None
    steps: int = 0
    extra: dict = field(default_factory=dict)

    def row(self) -> dict:
        row = asdict(self)
        row["return"] = row.pop("return_")
        row.pop("extra")
        row.update(self.extra)
        return row


def run_episodes(
    env: EnvBase,
    policy: Callable[[TensorDictBase], TensorDictBase],
    *,
    max_steps: int,
    exploration_type: ExplorationType = ExplorationType.DETERMINISTIC,
) -> list[dict]:
    """Run one episode in each element of ``env``'s batch and measure it.

    The episode of a batch element ends at its first ``done``; its return is the
    sum of the rewards up to there, its time-averaged reward that sum divided by
    the number of steps (Δt is constant within an episode, so this is the mean of
    the reward over physical time), and its success the ``"success"`` entry at the
    last step, where the environment has one.

    Returns:
        A list with one dict (``return``, ``time_avg_reward``, ``success``,
        ``steps``) per batch element.
    """
    with set_exploration_type(exploration_type), torch.no_grad():
        td = env.rollout(max_steps, policy, break_when_any_done=False, break_when_all_done=True)
    # td has shape [*batch, time]; flatten the batch.
    td = td.reshape(-1, td.shape[-1]) if td.ndim > 1 else td.unsqueeze(0)
    done = td.get(("next", "done")).reshape(td.shape[0], td.shape[1])
    reward = td.get(("next", "reward")).reshape(td.shape[0], td.shape[1])
    success = td.get(("next", "success"), None)
    results = []
    for i in range(td.shape[0]):
        ends = torch.nonzero(done[i]).flatten()
        length = int(ends[0]) + 1 if len(ends) else td.shape[1]
        total = float(reward[i, :length].sum())
        result = {"return": total, "time_avg_reward": total / length, "steps": length}
        if success is not None:
            result["success"] = float(success.reshape(td.shape[0], td.shape[1])[i, length - 1])
        results.append(result)
    return results


@contextmanager
def closing(env: EnvBase) -> Iterator[EnvBase]:
    """Close ``env`` on exit and keep this process's torch thread count.

    TorchRL's batched environments raise the thread count by their number of
    workers when they close (undoing what a ParallelEnv takes at start, even for a
    SerialEnv, which took nothing): a sweep that opens and closes an environment per
    Δt would otherwise run on more threads than asked from its second Δt on.

    Examples:
        >>> import torch
        >>> from torchrl.envs import GymEnv, SerialEnv
        >>> from torchrl_tawm.evaluation import closing
        >>> threads = torch.get_num_threads()
        >>> with closing(SerialEnv(2, lambda: GymEnv("Pendulum-v1"))) as env:
        ...     _ = env.reset()
        >>> torch.get_num_threads() == threads
        True
    """
    threads = torch.get_num_threads()
    try:
        yield env
    finally:
        env.close()
        torch.set_num_threads(threads)


def dt_sweep(
    make_env: Callable[[float, int], EnvBase],
    agents: Sequence[SweepAgent],
    eval_dts: Sequence[float],
    *,
    episodes: int,
    max_steps: Callable[[float], int] | int,
    env_seed: int = 0,
    progress: bool = True,
    on_record: Callable[[EpisodeRecord], None] | None = None,
) -> list[EpisodeRecord]:
    """Run every agent at every evaluation Δt.

    Args:
        make_env (callable): ``make_env(dt, seed)`` returns an environment, possibly
            batched (``batch_size=[E]``), that runs at the fixed time step ``dt``
            and is seeded with ``seed``. ``episodes`` episodes are run, ``E`` at a time.
        agents (sequence of SweepAgent): the models to evaluate.
        eval_dts (sequence of float): the evaluation time steps, in seconds.

    Keyword Args:
        episodes (int): episodes per agent and Δt.
        max_steps (int or callable): the longest episode, in decisions, or a
            function of Δt giving it.
        env_seed (int, optional): the base seed of the evaluation; each Δt and batch
            of episodes gets its own seed from it, the same for every agent, which seeds
            the environment and torch's random number generator while the batch runs
            (restored after it): agents meet the same initial states and the same
            random draws (e.g. a planner's action noise), and a sweep run again gives
            the same records. Defaults to ``0``.
        progress (bool, optional): show a progress bar. Defaults to ``True``.
        on_record (callable, optional): called with each record as it is made (for
            writing results incrementally, so an interrupted sweep loses nothing).

    Returns:
        The records, one per agent and episode; the episodes of agents that share a
        policy at a Δt (see :attr:`SweepAgent.policy_key`) are run once.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}.")
    if not eval_dts:
        raise ValueError("eval_dts must hold at least one time step.")
    records: list[EpisodeRecord] = []
    jobs = [(agent, dt) for agent in agents for dt in eval_dts]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs) * episodes, desc="Δt sweep", unit="episode")
    ran: dict[tuple[Hashable, float], list[dict]] = {}
    for agent, dt in jobs:
        dt = float(dt)
        key = agent.policy_key(dt) if agent.policy_key is not None else None
        if key is not None and (key, dt) in ran:
            results: Iterable[dict] = ran[(key, dt)]
        else:
            results = _episodes(
                make_env,
                agent.policy_for(dt),
                dt,
                episodes,
                max_steps,
                env_seed,
                eval_dts.index(dt),
            )
        kept = []
        for episode, result in enumerate(results):
            kept.append(result)
            record = EpisodeRecord(
                model=agent.name,
                integrator=agent.integrator,
                seed=agent.seed,
                dt=dt,
                episode=episode,
                return_=result["return"],
                time_avg_reward=result["time_avg_reward"],
                success=result.get("success"),
                steps=result["steps"],
            )
            records.append(record)
            if on_record is not None:
                on_record(record)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(model=agent.name, dt=f"{dt:g}", ret=f"{record.return_:.1f}")
        if key is not None:
            ran[(key, dt)] = kept
    if bar is not None:
        bar.close()
    return records


def _episodes(
    make_env: Callable[[float, int], EnvBase],
    policy: Callable[[TensorDictBase], TensorDictBase],
    dt: float,
    episodes: int,
    max_steps: Callable[[float], int] | int,
    env_seed: int,
    dt_index: int,
) -> Iterator[dict]:
    """``episodes`` episodes of ``policy`` at ``dt``, yielded as each batch of ``make_env`` ends.

    Batch ``b`` (its environment and torch's generator) is seeded
    ``env_seed + 1000 * dt_index + b``, the same for every agent.
    """
    steps = max_steps(dt) if callable(max_steps) else int(max_steps)
    done, batch_index = 0, 0
    while done < episodes:
        seed = env_seed + 1000 * dt_index + batch_index
        with torch.random.fork_rng(), closing(make_env(dt, seed)) as env:
            torch.manual_seed(seed)
            results = run_episodes(env, policy, max_steps=steps)
        batch_index += 1
        for result in results[: episodes - done]:
            done += 1
            yield result


def confidence_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float, int]:
    """The mean, the half-width of its Student-t confidence interval, and n.

    The half-width is ``t_{(1+level)/2, n-1} · s / sqrt(n)`` with ``s`` the sample
    standard deviation; it is ``nan`` for ``n < 2``.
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


def _rows(records: Iterable[EpisodeRecord | Mapping]) -> list[dict]:
    return [r.row() if isinstance(r, EpisodeRecord) else dict(r) for r in records]


def summarize(
    records: Iterable[EpisodeRecord | Mapping], metric: str = "time_avg_reward"
) -> list[dict]:
    """Mean, 95% interval and n of ``metric`` per (model, Δt), n being the episodes run."""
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
    records: Iterable[EpisodeRecord | Mapping],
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


def write_csv(records: Iterable[EpisodeRecord | Mapping], path: str | Path) -> Path:
    """Write the records as CSV (columns :data:`FIELDS`) atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=FIELDS, extrasaction="ignore")
        writer.writeheader()
        for row in _rows(records):
            writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in FIELDS})
    tmp.replace(path)
    return path


def read_csv(path: str | Path) -> list[dict]:
    """Read a sweep CSV back as rows."""
    with Path(path).open(newline="") as file:
        return list(csv.DictReader(file))


def markdown_table(
    records: Iterable[EpisodeRecord | Mapping],
    metric: str = "time_avg_reward",
    reference: str | None = None,
) -> str:
    """A markdown table: one row per Δt, one column per model, ``mean ± ci95 (n)``.

    With ``reference``, a cell is instead that model's :func:`paired_difference`
    from ``reference`` (per-episode, at the same training seed and episode), and
    ``reference`` has no column of its own.

    Examples:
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
    records = list(_rows(records))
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
    records: Iterable[EpisodeRecord | Mapping],
    path: str | Path,
    *,
    metric: str = "time_avg_reward",
    title: str | None = None,
    train_dt: float | Sequence[float] | None = None,
    train_label: str = "training Δt",
) -> Path:
    """Plot ``metric`` against evaluation Δt: one line per model, mean and 95% interval.

    Args:
        records: the sweep's records.
        path: the PNG to write.
        metric (str, optional): the column to plot. Defaults to ``"time_avg_reward"``.
        title (str, optional): the figure's title.
        train_dt (float or pair of floats, optional): marks the training Δt (a
            line) or range (a band).
        train_label (str, optional): the legend entry of that mark.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = summarize(records, metric)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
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
    if title:
        ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
