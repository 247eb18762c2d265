"""What a training run's data held: its budgets and its transitions by Δt.

A run is judged by two budgets (docs/results.md, "Both budgets"): the environment steps
(decisions) and updates that every study equalizes, and the simulated time those steps
span, which is what a robot pays for. :func:`run_coverage` reads both, and the histogram
of the run's transitions and episodes over octaves of the training range, from the
replay buffer and run state of its last checkpoint (the buffer holds every transition of
a run whose ``buffer_size`` is its ``total_steps``, the recipe's default).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.checkpoint import Checkpoint

from torchrl_tawm.dt import DT_RTOL

from .checkpoints import intact_checkpoint
from .envs import describe_draw, episode_steps, make_env, make_sampler, redraws, train_range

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
        last = i == len(edges) - 2
        upper = dt <= high * (1 + tol) if last else dt < high * (1 - tol)
        mask = (dt >= low * (1 - tol)) & upper
        rows.append(_bin(low, high, dt, episode, mask))
    for value in sorted(set(dt[~inside].tolist())):
        rows.append(_bin(value, value, dt, episode, dt == value))
    return rows


def _bin(low, high, dt, episode, mask) -> tuple[float, float, int, int, float]:
    return (
        float(low),
        float(high),
        int(mask.sum()),
        int(episode[mask].unique().numel()),
        float(dt[mask].sum()),
    )


def run_coverage(run_dir: str | Path) -> tuple[dict, list[dict]]:
    """The budget row and the histogram rows of the run in ``run_dir`` (its last checkpoint).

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
            "checkpoint.include_replay_buffer=false): its coverage cannot be read."
        )
    storage = checkpoint / entry["path"] / "storage"
    length = int(json.loads((storage / "storage_metadata.json").read_text())["len"])
    data = TensorDict.load_memmap(storage)[:length]
    dt = data["dt"].reshape(-1)
    episode = data["collector", "traj_ids"].reshape(-1)
    name, model, seed = run_dir.name, str(cfg.model.name), int(cfg.seed)
    seconds = float(dt.double().sum())
    budget = {
        "run": name,
        "model": model,
        "seed": seed,
        "steps": int(state["collected_frames"]),
        "updates": int(state["updates"]),
        "episodes": int(episode.unique().numel()),
        "simulated_time": round(seconds, 4),
        "mean_dt": round(seconds / max(1, length), 6),
        "buffer_transitions": length,
    }
    bins = [
        dict(zip(BIN_FIELDS, (name, model, seed, low, high, n, k, round(t, 4)), strict=True))
        for low, high, n, k, t in histogram(dt, episode, octave_edges(*train_range(cfg)))
    ]
    return budget, bins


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
    workers = int(cfg.collector.get("workers", 1) or 1)
    if int(cfg.num_envs) != 1 or workers != 1:
        raise ValueError(
            "A simulated-time budget is counted for one environment in one process "
            f"(num_envs=1, collector=single); this run has num_envs={cfg.num_envs} and "
            f"{workers} worker(s)."
        )
    seed = int(cfg.seed)
    env = make_env(cfg, make_sampler(cfg, seed), seed)
    spanned, steps = 0.0, 0
    try:
        while spanned < seconds * (1 - 1e-9):
            dt = env.reset()["dt"].reshape(-1)[:1].double()  # float32, as the buffer holds it
            per_step = float(dt)
            length = episode_steps(cfg, per_step)
            needed = math.ceil((seconds - spanned) / per_step * (1 - 1e-9))
            take = min(length, needed)
            spanned += float(dt.expand(take).sum())
            steps += take
    finally:
        env.close()
    return steps
