"""The Δt sweep of trained runs: load each, run the paper's protocol, write the report.

``examples/evaluate.py`` is its command line; ``examples/main_job.py`` runs that
once per run of a study.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.envs import EnvBase, Transform
from torchrl.envs.utils import ExplorationType

from torchrl_tawm import FixedDt, read_csv, write_csv
from torchrl_tawm.episodes import closing
from torchrl_tawm.evaluation import (
    BASELINE_VARIANTS,
    EpisodeRecord,
    SweepAgent,
    dt_sweep,
    fixed_dt_agents,
    time_aware_agent,
)
from torchrl_tawm.report import write_report

from .config import STATES, env_margin, env_rate_margins, episode_seed, task_name
from .envs import episode_steps, make_env, train_dt, train_range
from .models import load_run

#: how a sweep's agents act: ``sweep(exploration=...)``, ``evaluate.py --exploration``
EXPLORATION = {"deterministic": ExplorationType.DETERMINISTIC, "random": ExplorationType.RANDOM}


@contextmanager
def recording(path: str | Path) -> Iterator[Callable[[Any], None]]:
    """A ``save(record)`` that writes the records so far to ``<path>.partial``, renamed ``path``
    when the block ends without an error.

    So a CSV at ``path`` is always a whole sweep (a study script skips a run whose CSV is
    there), and an interrupted one keeps its episodes in ``<path>.partial``, which the
    merges' ``*.csv`` patterns do not take.

    Examples:
        >>> import tempfile
        >>> from torchrl_tawm import read_csv
        >>> path = Path(tempfile.mkdtemp()) / "sweep.csv"
        >>> with recording(path) as save:
        ...     save({"model": "a", "seed": 0, "dt": 0.1, "episode": 0, "time_avg_reward": -1.0})
        ...     print(path.exists(), path.with_name("sweep.csv.partial").exists())
        False True
        >>> len(read_csv(path))
        1
    """
    path = Path(path)
    partial = path.with_name(f"{path.name}.partial")
    records: list = []
    write_csv(records, partial)

    def save(record: Any) -> None:
        records.append(record)
        write_csv(records, partial)

    yield save
    partial.replace(path)


def agents_for(
    cfg: DictConfig, parts, variants: Sequence[str] = BASELINE_VARIANTS, plan_steps: int = 1
) -> list[SweepAgent]:
    """The sweep's agents for one run: itself if time-aware, else its baseline variants.

    ``plan_steps`` goes to :func:`~torchrl_tawm.evaluation.fixed_dt_agents`.

    A time-aware planner whose ``plan_dt`` is not the run's own (``model.plan_dt``) is
    named ``<model>-plan_dt<value>``, or ``<model>-plan_dt-off`` without one. A fixed-Δt
    model whose config says ``reference: true`` (an oracle trained at another Δt) has the
    role ``reference``, any other the role ``fixed-dt``.
    """
    name, seed = str(cfg.model.name), int(cfg.seed)
    if cfg.model.time_aware:
        plan_dt = parts.planner.plan_dt
        if plan_dt != cfg.model.get("plan_dt"):
            name = f"{name}-plan_dt{'-off' if plan_dt is None else f'{plan_dt:g}'}"
        return [
            time_aware_agent(name, parts.planner, integrator=str(cfg.model.integrator), seed=seed)
        ]
    return fixed_dt_agents(
        name,
        parts.planner,
        train_dt(cfg),
        seed=seed,
        variants=variants,
        plan_steps=plan_steps,
        role="reference" if cfg.model.get("reference", False) else "fixed-dt",
    )


def deploy_timing(cfg: DictConfig, parts, timing_cfg: dict, planner_latency: str = "auto") -> None:
    """Evaluate a loaded run under ``timing_cfg`` (the recipe's ``timing`` entries) in place of its own.

    ``cfg.timing`` is replaced, so the evaluation environments built from ``cfg`` jitter
    and delay as it says. A time-aware planner plans with the nominal Δt under jitter and
    models the latency if the run was trained with one (``planner_latency="auto"``) or
    if ``"on"``; a planner that does otherwise than its training is renamed
    ``<model>-planner-latency-on`` / ``-off``.
    """
    trained = bool(parts.planner.latency)
    OmegaConf.update(cfg, "timing", timing_cfg, force_add=True, merge=False)
    if not cfg.model.time_aware:
        return
    planner = parts.planner
    planner.control_dt_key = (
        "dt_nominal" if timing_cfg.get("jitter") is not None else planner.dt_key
    )
    wanted = trained if planner_latency == "auto" else planner_latency == "on"
    planner.latency = wanted and timing_cfg.get("latency") is not None
    if wanted != trained:
        cfg.model.name = f"{cfg.model.name}-planner-latency-{'on' if wanted else 'off'}"


def run_agents(
    cfg: DictConfig,
    agents: Sequence[SweepAgent],
    eval_dts: Sequence[float],
    *,
    episodes: int,
    num_envs: int,
    episode_set: str,
    progress: bool = True,
    on_record: Callable[[EpisodeRecord], None] | None = None,
    make_transform: Callable[[], Transform] | None = None,
    exploration_type: ExplorationType = ExplorationType.DETERMINISTIC,
    states: str = "shared",
) -> list[EpisodeRecord]:
    """:func:`~torchrl_tawm.dt_sweep` of ``agents`` on ``cfg``'s task and episode lengths.

    The episodes start from the initial states ``episode_set`` (``"dev"``, ``"test"`` or
    ``"final"``, :func:`~recipe.config.episode_seed`), recorded in each row; with
    ``states="per-seed"`` from the run's training seed's own (``cfg.seed``). ``min(num_envs,
    episodes)`` episodes run side by side; ``make_transform()``, if given, is appended
    to each evaluation environment (a planner's primer). The agents act in
    ``exploration_type`` (:func:`~torchrl_tawm.dt_sweep`).
    """
    if states not in STATES:
        raise ValueError(f"states must be one of {list(STATES)}, got {states!r}.")
    env_seed = episode_seed(episode_set, int(cfg.seed) if states == "per-seed" else None)

    def make_eval_env(dt: float, seed: int) -> EnvBase:
        env = make_env(cfg, FixedDt(dt), seed, num_envs=min(num_envs, episodes))
        if make_transform is not None:
            env.append_transform(make_transform())
        return env

    return dt_sweep(
        make_eval_env,
        agents,
        eval_dts,
        episodes=episodes,
        max_steps=lambda dt: episode_steps(cfg, dt),
        env_seed=env_seed,
        progress=progress,
        on_record=on_record,
        episode_set=episode_set,
        exploration_type=exploration_type,
    )


def sweep(
    runs: Sequence[str | Path],
    out: str | Path,
    *,
    eval_dts: Sequence[float] | None = None,
    episodes: int = 10,
    num_envs: int = 5,
    episode_set: str = "dev",
    progress: bool = True,
    name: str = "sweep",
    baseline_variants: Sequence[str] = BASELINE_VARIANTS,
    command: str | None = None,
    echo: bool = True,
    plan_dt: float | str | None = None,
    baseline_plan_steps: int = 1,
    jitter: float | None = None,
    jitter_bound: float = 2.0,
    latency: float | None = None,
    planner_latency: str = "auto",
    exploration: str = "deterministic",
    states: str = "shared",
) -> list[dict]:
    """Evaluate ``runs`` over ``eval_dts`` (default: the first run's ``env.eval_dts``).

    The episodes start from the initial states ``episode_set`` (``"dev"``: settings are
    chosen on them; ``"test"``: held out for headline studies). Writes
    ``<out>/<name>.csv`` (through ``<name>.csv.partial`` as episodes finish:
    :func:`recording`), then the report (``.csv``, ``.png``, ``.md`` with the verdict) by
    :func:`torchrl_tawm.report.write_report`. ``plan_dt`` sets the time-aware
    planners' :attr:`~torchrl_tawm.TAWMPlanner.plan_dt` (``"off"``: none), in place
    of the run's own; ``None`` keeps it (the fixed-Δt baselines have their own
    variants); ``baseline_plan_steps`` is theirs
    (:func:`~torchrl_tawm.evaluation.fixed_dt_agents`'s ``plan_steps``).

    ``jitter`` (σ, truncated at ``jitter_bound``) and ``latency`` (ℓ / Δt) evaluate under that deployment timing in place
    of the runs' own (their ``timing`` config; both ``None``: none). A time-aware planner
    then plans with the nominal Δt under jitter, and models the latency as its run was
    trained (``planner_latency="auto"``: with ``timing.latency``) or as ``"on"`` /
    ``"off"`` say, recorded as ``<model>-planner-latency-on`` / ``-off``. ``exploration``
    is how the agents act: ``"deterministic"`` (a planner adds no exploration noise, as
    every headline sweep) or ``"random"`` (with the noise training collects with, recorded
    as ``<model>-exploring``). ``states="per-seed"`` starts each run's episodes from its
    training seed's own initial states (:func:`~recipe.config.episode_seed`) instead of the
    states every seed shares. Returns the rows.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if planner_latency not in ("auto", "on", "off"):
        raise ValueError(f"planner_latency must be 'auto', 'on' or 'off', got {planner_latency!r}.")
    if exploration not in EXPLORATION:
        raise ValueError(f"exploration must be one of {sorted(EXPLORATION)}, got {exploration!r}.")
    if states not in STATES:
        raise ValueError(f"states must be one of {list(STATES)}, got {states!r}.")
    loaded = [load_run(run) for run in runs]
    timing_cfg = {
        "jitter": jitter, "jitter_bound": jitter_bound, "latency": latency,
        "latency_per_step": False,
    }  # fmt: skip
    for cfg, parts, _ in loaded:
        deploy_timing(cfg, parts, timing_cfg, planner_latency)
    cfg0 = loaded[0][0]
    if eval_dts is None:
        eval_dts = [float(dt) for dt in cfg0.env.eval_dts]
    env_seed = episode_seed(episode_set)  # refuses an unknown set before anything runs
    # Refuse an evaluation Δt the environment cannot honour before anything runs.
    for dt in eval_dts:
        with closing(make_env(cfg0, FixedDt(dt), env_seed, num_envs=1)) as probe:
            probe.reset()
    csv_path = out / f"{name}.csv"
    with recording(csv_path) as save:
        for cfg, parts, _ in loaded:
            if plan_dt is not None and cfg.model.time_aware:
                parts.planner.plan_dt = None if plan_dt == "off" else plan_dt
            agents = agents_for(cfg, parts, tuple(baseline_variants), baseline_plan_steps)
            if exploration == "random":
                agents = [replace(a, name=f"{a.name}-exploring") for a in agents]
            with torch.no_grad():
                run_agents(
                    cfg,
                    agents,
                    eval_dts,
                    episodes=episodes,
                    num_envs=num_envs,
                    episode_set=episode_set,
                    progress=progress,
                    on_record=save,
                    make_transform=parts.planner.make_tensordict_primer,
                    exploration_type=EXPLORATION[exploration],
                    states=states,
                )
    rows = read_csv(csv_path)
    write_report(
        rows,
        out,
        name=name,
        title=f"{task_name(cfg0.env)} Δt sweep",
        train_dt=float(cfg0.env.default_dt),
        train_range=train_range(cfg0),
        command=command,
        notes=f"Runs: {', '.join(str(run) for run in runs)}; {episodes} episodes per model and Δt; "
        f"{episode_set} initial states"
        + (", each training seed's own" if states == "per-seed" else "")
        + "; time-averaged reward, mean ± 95% CI (n episodes).",
        echo=echo,
        margin=env_margin(cfg0.env),
        rate_margins=env_rate_margins(cfg0.env),
    )
    return rows
