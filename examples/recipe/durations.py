"""A trained run's planner choosing how long each decision lasts: its episodes and their time.

``chosen_duration_episodes`` gives a run's planner a :class:`~torchrl_tawm.DurationSearch`
over ``[low, high]`` and runs it in the task's environment built with
``VariableDtTransform(policy_dt=True)``, from seeded initial states as the sweep's; each
episode's time-averaged reward is ``Σ r Δt / Σ Δt`` and it records its decisions per second
of simulated time. ``examples/dt_max_bandit.py`` scores its arms with it.
"""

from __future__ import annotations

import copy

from omegaconf import DictConfig, OmegaConf
from torchrl.envs import EnvBase

from torchrl_tawm import DurationSearch, LogUniformDt, TAWMParts
from torchrl_tawm.episodes import seeded_episodes

from .envs import episode_steps, make_env


def run_search(
    cfg: DictConfig, parts: TAWMParts, low: float, high: float, decision_cost: float = 0.0
) -> DurationSearch:
    """A search over ``[low, high]`` for a loaded run: its ``ref`` the planner's discount Δt
    (``discount_dt_ref``, else the task's default Δt), as the planner requires."""
    ref = parts.planner.discount_dt_ref
    return DurationSearch(
        low,
        high,
        ref=float(cfg.env.default_dt if ref is None else ref),
        decision_cost=decision_cost,
    )


def chosen_durations_env(
    cfg: DictConfig, search: DurationSearch, seed: int, num_envs: int
) -> EnvBase:
    """The task's environment, ``num_envs`` side by side, running the Δt each decision writes.

    Its sampler (which gives each episode's first ``"dt"`` entry and bounds what a policy
    may choose) is log-uniform over the search's range. The run's own redraws within an
    episode (``per_step``, ``segment_steps``, ``segment_time``: how its training data was
    drawn) are dropped: here the policy chooses every step's Δt.
    """
    cfg = copy.deepcopy(cfg)
    OmegaConf.update(cfg, "dt.policy_dt", True, force_add=True)
    for key in ("per_step", "segment_steps", "segment_time"):
        OmegaConf.update(cfg, f"dt.{key}", None, force_add=True)
    sampler = LogUniformDt(search.low, search.high, seed=seed)
    return make_env(cfg, sampler, seed, num_envs=num_envs)


def chosen_duration_episodes(
    cfg: DictConfig,
    parts: TAWMParts,
    search: DurationSearch,
    *,
    episodes: int,
    env_seed: int,
    num_envs: int | None = None,
) -> list[dict]:
    """``episodes`` episodes of the run's planner choosing each decision's duration in ``search``.

    Episode ``i`` starts from the seed ``env_seed + i``
    (:func:`~torchrl_tawm.episodes.seeded_episodes`), ``min(num_envs, episodes)`` side by
    side (all by default). The planner keeps ``search`` as its :attr:`durations` afterwards.

    Returns:
        One dict per episode, as :func:`~torchrl_tawm.run_episodes` with ``dt_key``:
        ``return``, ``time_avg_reward`` (over simulated time), ``time``,
        ``decisions_per_second``, ``steps``, ``action_rms`` (and ``success`` where the
        task has one).

    Raises:
        ValueError: if the run's model does not read Δt (a fixed-Δt TD-MPC2 cannot predict
            a step of another length), or if ``search.ref`` is not the planner's
            ``discount_dt_ref``.
    """
    planner = parts.planner
    planner.plan_dt = None  # the search chooses each step's span; plan_dt would fix it
    planner.durations = search
    width = min(episodes if num_envs is None else num_envs, episodes)

    def make(_dt: float, seed: int) -> EnvBase:
        env = chosen_durations_env(cfg, search, seed, width)
        env.append_transform(planner.make_tensordict_primer())
        return env

    return list(
        seeded_episodes(
            make,
            planner,
            search.low,
            episodes,
            episode_steps(cfg, search.low),
            env_seed=env_seed,
            dt_index=0,
            dt_key=planner.dt_key,
        )
    )
