"""The paper's evaluation protocol: agents at each evaluation Δt, and the Δt sweep.

An agent is anything that, given an evaluation Δt, returns a TorchRL policy to
run at that Δt. :func:`time_aware_agent` builds the time-aware one: the model is
simply told the Δt (it reads ``"dt"``). :func:`fixed_dt_agents` builds the
fixed-Δt baseline's two variants: ``repeat`` holds its action for the whole
decision (one model step per decision, as if Δt were its training Δt) and
``adjusted`` applies its dynamics ``ceil(Δt/Δt_train)`` times per planning step.
:func:`dt_sweep` runs agents at every evaluation Δt with paired episodes and
returns tidy records (one per episode); :mod:`torchrl_tawm.records` writes them,
:mod:`torchrl_tawm.report` summarises and plots them, :mod:`torchrl_tawm.claims` judges them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType

if TYPE_CHECKING:
    from torchrl_tawm.planner import TAWMPlanner

from torchrl_tawm.dt import DT_RTOL, check_dt, check_positive_int
from torchrl_tawm.episodes import seeded_episodes
from torchrl_tawm.records import ROLES

__all__ = [
    "SweepAgent",
    "EpisodeRecord",
    "BASELINE_VARIANTS",
    "time_aware_agent",
    "fixed_dt_agents",
    "dt_sweep",
]

#: How a fixed-Δt baseline is run at another Δt: its action held over the decision
#: (``repeat``) or ``ceil(Δt/Δt_train)`` model steps per planning step (``adjusted``).
BASELINE_VARIANTS = ("repeat", "adjusted")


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
            ``policy_for(dt)`` runs; :func:`dt_sweep` asks it once per Δt before
            anything runs, so it depends on ``dt`` alone. Agents of one sweep whose
            keys at a Δt are equal (and not ``None``) run the same policy there, so
            :func:`dt_sweep` runs those episodes once and records them under each
            agent, e.g. a fixed-Δt
            baseline's ``repeat`` and ``adjusted`` variants at or below its training
            Δt, where both take one model step per decision. Defaults to ``None``
            (always run).

    Keyword Args:
        role (str): what the model is to :func:`~torchrl_tawm.report.verdict`, one of
            :data:`~torchrl_tawm.records.ROLES` (``"time-aware"``, ``"fixed-dt"``,
            ``"reference"``), recorded in every row.

    Raises:
        ValueError: if ``role`` is not one of :data:`~torchrl_tawm.records.ROLES`.

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl.envs.utils import RandomPolicy
        >>> from torchrl_tawm import SweepAgent
        >>> policy = RandomPolicy(GymEnv("Pendulum-v1").action_spec)
        >>> agent = SweepAgent("random", lambda dt: policy, integrator="none", role="reference")
        >>> agent.policy_for(0.1) is policy, agent.seed, agent.role
        (True, 0, 'reference')
    """

    name: str
    policy_for: Callable[[float], Callable[[TensorDictBase], TensorDictBase]]
    integrator: str = ""
    seed: int = 0
    policy_key: Callable[[float], Hashable | None] | None = None
    role: str = field(kw_only=True)

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(
                f"role must be one of {list(ROLES)} (what the model is to the verdict), "
                f"got {self.role!r} for the agent {self.name!r}."
            )


@dataclass
class EpisodeRecord:
    """One episode of the sweep: a tidy row.

    Examples:
        >>> from torchrl_tawm.evaluation import EpisodeRecord
        >>> record = EpisodeRecord(
        ...     "tawm-euler", "euler", 0, 0.1, 3, -55.0, -0.55, steps=100, role="time-aware"
        ... )
        >>> record.row()["return"], record.row()["time_avg_reward"], record.row()["role"]
        (-55.0, -0.55, 'time-aware')
    """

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
    role: str = ""
    episode_set: str = ""
    action_rms: float | None = None

    def row(self) -> dict:
        row = asdict(self)
        row["return"] = row.pop("return_")
        row.pop("extra")
        row.update(self.extra)
        return row


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not name:
        raise ValueError(
            f"name must be a non-empty string (the label of the records), got {name!r}."
        )
    return name


def time_aware_agent(
    name: str, planner: TAWMPlanner, *, integrator: str, seed: int = 0
) -> SweepAgent:
    """The time-aware model as the sweep runs it: told the Δt, one model step per decision.

    The planner reads the evaluation Δt from the environment's ``"dt"``; the agent
    only makes sure it takes one model step per decision. The planner is put in
    eval mode.

    Args:
        name (str): the label of the agent's records, e.g. ``"tawm-euler"``.
        planner (TAWMPlanner): the trained model's planner.

    Keyword Args:
        integrator (str): the model's integrator, recorded as is; one of
            :data:`~torchrl_tawm.integrators.INTEGRATORS` other than ``"none"`` (the
            :func:`~torchrl_tawm.report.verdict` tells time-aware models by it).
        seed (int, optional): the training seed, recorded as is. Defaults to ``0``.

    Returns:
        A :class:`SweepAgent`.

    Raises:
        ValueError: if ``name`` is empty or ``integrator`` is not a time-aware one.

    Examples:
        >>> from types import SimpleNamespace
        >>> from torchrl.data import Bounded, Composite, Unbounded
        >>> from torchrl_tawm import make_tawm
        >>> from torchrl_tawm.evaluation import time_aware_agent
        >>> specs = SimpleNamespace(
        ...     observation_spec=Composite(observation=Unbounded(3), dt=Unbounded(1)),
        ...     full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))),
        ... )
        >>> planner = make_tawm(specs, preset="tiny").planner
        >>> agent = time_aware_agent("tawm-euler", planner, integrator="euler", seed=0)
        >>> agent.policy_for(0.2) is planner, planner.model_steps_per_action
        (True, 1)
    """
    from torchrl_tawm.integrators import INTEGRATORS

    _check_name(name)
    valid = [key for key in INTEGRATORS if key != "none"]
    if integrator not in valid:
        raise ValueError(
            f"integrator must be one of {valid} for a time-aware agent, got {integrator!r}; "
            "a model without one is a fixed-Δt baseline: use fixed_dt_agents."
        )
    planner.eval()

    def policy_for(dt: float) -> TAWMPlanner:
        planner.model_steps_per_action = 1
        return planner

    return SweepAgent(name, policy_for, integrator, int(seed), role="time-aware")


def _adjusted_steps(dt: float, dt_train: float) -> int:
    """``ceil(Δt/Δt_train)`` model steps per decision, within :data:`~torchrl_tawm.dt.DT_RTOL`."""
    return max(1, math.ceil(dt / dt_train * (1 - DT_RTOL)))


def fixed_dt_agents(
    name: str,
    planner: TAWMPlanner,
    dt_train: float,
    *,
    seed: int = 0,
    variants: Sequence[str] = BASELINE_VARIANTS,
    plan_steps: int = 1,
    role: str = "fixed-dt",
) -> list[SweepAgent]:
    """A fixed-Δt baseline as the sweep runs it: one agent per variant, ``<name>-<variant>``.

    ``repeat`` takes one model step per decision at every Δt (its action is held
    over the whole decision, as if Δt were ``dt_train``); ``adjusted`` takes
    ``ceil(Δt/dt_train)`` (one per training step the decision spans). At or below
    ``dt_train`` both take one, so they share a :attr:`SweepAgent.policy_key` there
    and :func:`dt_sweep` runs those episodes once for both. The planner is put in
    eval mode.

    Args:
        name (str): the baseline's name; the agents are ``"<name>-repeat"`` and
            ``"<name>-adjusted"``.
        planner (TAWMPlanner): the trained model's planner.
        dt_train (float): the Δt the baseline was trained at, in seconds.

    Keyword Args:
        seed (int, optional): the training seed, recorded as is. Defaults to ``0``.
        variants (sequence of str, optional): some of :data:`BASELINE_VARIANTS`.
            Defaults to both.
        plan_steps (int, optional): the fewest model steps per planning step, each
            with the planning step's action: a search that looks ``horizon ·
            plan_steps · dt_train`` ahead, the fixed-Δt counterpart of
            :attr:`TAWMPlanner.plan_dt <torchrl_tawm.TAWMPlanner.plan_dt>` ``=
            plan_steps · dt_train``. A variant then takes
            ``max(plan_steps, its own count)`` and is named
            ``<name>-<variant>-plan_steps<plan_steps>``. Defaults to ``1``
            (TD-MPC2's own search).
        role (str, optional): the agents' :attr:`SweepAgent.role`. Defaults to
            ``"fixed-dt"`` (a baseline); ``"reference"`` for a fixed-rate model
            reported beside the comparison, e.g. one trained at another Δt.

    Returns:
        A list of :class:`SweepAgent`, one per variant, in the order given.

    Raises:
        ValueError: if ``name`` is empty, ``dt_train`` is not a positive number of
            seconds, ``variants`` is empty, repeats one, or names an unknown one, or
            ``plan_steps`` is not a positive integer, or ``role`` is not
            ``"fixed-dt"`` or ``"reference"``.

    Examples:
        >>> from types import SimpleNamespace
        >>> from torchrl.data import Bounded, Composite, Unbounded
        >>> from torchrl_tawm import make_tawm
        >>> from torchrl_tawm.evaluation import fixed_dt_agents
        >>> specs = SimpleNamespace(
        ...     observation_spec=Composite(observation=Unbounded(3)),
        ...     full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))),
        ... )
        >>> planner = make_tawm(specs, preset="tiny", time_aware=False).planner
        >>> repeat, adjusted = fixed_dt_agents("baseline", planner, 0.05)
        >>> repeat.name, adjusted.name
        ('baseline-repeat', 'baseline-adjusted')
        >>> _ = adjusted.policy_for(0.2)
        >>> planner.model_steps_per_action
        4
        >>> repeat.policy_key(0.02) == adjusted.policy_key(0.02)
        True
        >>> (far,) = fixed_dt_agents("baseline", planner, 0.05, variants=["adjusted"], plan_steps=2)
        >>> far.name, far.policy_for(0.05).model_steps_per_action
        ('baseline-adjusted-plan_steps2', 2)
    """
    _check_name(name)
    check_dt(dt_train, "dt_train")
    dt_train = float(dt_train)
    variants = list(variants)
    unknown = [v for v in variants if v not in BASELINE_VARIANTS]
    if unknown or not variants or len(set(variants)) != len(variants):
        raise ValueError(
            f"variants must be distinct entries of {list(BASELINE_VARIANTS)}, at least one, "
            f"got {variants!r}."
        )
    check_positive_int("plan_steps", plan_steps)
    if role not in ("fixed-dt", "reference"):
        raise ValueError(
            f"role must be 'fixed-dt' (a baseline) or 'reference' for a fixed-Δt model, "
            f"got {role!r}; a time-aware model is built by time_aware_agent."
        )
    suffix = "" if plan_steps == 1 else f"-plan_steps{plan_steps}"
    planner.eval()
    agents = []
    for variant in variants:

        def model_steps(dt: float, variant: str = variant) -> int:
            own = 1 if variant == "repeat" else _adjusted_steps(dt, dt_train)
            return max(plan_steps, own)

        def policy_for(dt: float, model_steps: Callable[[float], int] = model_steps):
            planner.model_steps_per_action = model_steps(dt)
            return planner

        agents.append(
            SweepAgent(
                f"{name}-{variant}{suffix}",
                policy_for,
                "none",
                int(seed),
                # the same planner with as many model steps per decision is the same policy
                policy_key=lambda dt, model_steps=model_steps: (id(planner), model_steps(dt)),
                role=role,
            )
        )
    return agents


def dt_sweep(
    make_env: Callable[[float, int], EnvBase],
    agents: Sequence[SweepAgent],
    eval_dts: Sequence[float],
    *,
    episodes: int,
    max_steps: Callable[[float], int] | int,
    env_seed: int = 0,
    progress: bool | Callable[..., Any] = True,
    on_record: Callable[[EpisodeRecord], None] | None = None,
    episode_set: str = "",
    exploration_type: ExplorationType = ExplorationType.DETERMINISTIC,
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
        progress (bool or callable, optional): show a progress bar counting
            *decisions* (one step of one recorded episode), whose total is the
            decisions of every episode the sweep runs (``max_steps`` each; an
            episode that ends earlier is counted in full when it ends), so that the
            remaining time holds however many episodes run side by side. A callable
            is called as tqdm is, ``progress(total=..., desc=..., unit=...,
            smoothing=0)``, and must return an object with tqdm's ``update``,
            ``set_postfix`` and ``close``. Defaults to ``True`` (tqdm).
        on_record (callable, optional): called with each record as it is made (for
            writing results incrementally, so an interrupted sweep loses nothing).
        episode_set (str, optional): recorded as is in every record's
            ``episode_set``: which initial states ``env_seed`` stands for, e.g.
            ``"dev"`` (settings are chosen on them) or ``"test"`` (held out).
            Defaults to ``""``.
        exploration_type (ExplorationType, optional): the policies' mode while they act.
            Defaults to ``ExplorationType.DETERMINISTIC`` (a planner adds no exploration
            noise); ``ExplorationType.RANDOM`` acts as training collects.

    Returns:
        The records, one per agent and episode; the episodes of agents that share a
        policy at a Δt (see :attr:`SweepAgent.policy_key`) are run once.

    Examples:
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from torchrl.envs.utils import RandomPolicy
        >>> from torchrl_tawm import FixedDt, SweepAgent, VariableDtTransform, dt_sweep
        >>> def make_env(dt, seed):
        ...     env = TransformedEnv(
        ...         GymEnv("Pendulum-v1"), VariableDtTransform(FixedDt(dt), max_time=1.0)
        ...     )
        ...     env.set_seed(seed)
        ...     return env
        >>> random = SweepAgent(
        ...     "random", lambda dt: RandomPolicy(make_env(dt, 0).action_spec), role="reference"
        ... )
        >>> records = dt_sweep(
        ...     make_env, [random], [0.05, 0.2], episodes=2, max_steps=100, progress=False
        ... )
        >>> [(r.model, r.dt, r.episode, r.steps) for r in records]
        [('random', 0.05, 0, 20), ('random', 0.05, 1, 20), ('random', 0.2, 0, 5), ('random', 0.2, 1, 5)]
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}.")
    if not eval_dts:
        raise ValueError("eval_dts must hold at least one time step.")
    records: list[EpisodeRecord] = []
    jobs = []  # (agent, dt, key, whether its episodes run or are another agent's)
    planned: set[tuple[Hashable, float]] = set()
    for agent in agents:
        for dt in eval_dts:
            dt = float(dt)
            key = agent.policy_key(dt) if agent.policy_key is not None else None
            runs = key is None or (key, dt) not in planned
            if key is not None:
                planned.add((key, dt))
            jobs.append((agent, dt, key, runs))

    def steps_at(dt: float) -> int:
        return max_steps(dt) if callable(max_steps) else int(max_steps)

    bar = None
    if progress:
        if callable(progress):
            make_bar = progress
        else:
            from tqdm.auto import tqdm as make_bar
        total = sum(episodes * steps_at(dt) for _, dt, _, runs in jobs if runs)
        bar = make_bar(total=total, desc="Δt sweep", unit="decision", smoothing=0)
    ran: dict[tuple[Hashable, float], list[dict]] = {}
    for agent, dt, key, runs in jobs:
        if not runs:
            results: Iterable[dict] = ran[(key, dt)]
        else:
            results = seeded_episodes(
                make_env,
                agent.policy_for(dt),
                dt,
                episodes,
                steps_at(dt),
                env_seed,
                [float(x) for x in eval_dts].index(dt),
                bar,
                exploration_type=exploration_type,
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
                action_rms=result.get("action_rms"),
                role=agent.role,
                episode_set=episode_set,
            )
            records.append(record)
            if on_record is not None:
                on_record(record)
            if bar is not None:
                bar.set_postfix(model=agent.name, dt=f"{dt:g}", ret=f"{record.return_:.1f}")
        if key is not None and runs:
            ran[(key, dt)] = kept
    if bar is not None:
        bar.close()
    return records
