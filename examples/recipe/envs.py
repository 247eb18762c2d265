"""The environment side of the recipe: the Δt sampler, episode limits, the environment.

Each function turns the ``env`` and ``dt`` groups of the Hydra configuration into
TorchRL objects: the environment carries ``VariableDtTransform`` and ``DoubleToFloat``
inside each worker and the usual ``StepCounter``, ``InitTracker`` and ``RewardSum``
outside. ``env.kind`` names the simulator family that builds the environment
(:func:`torchrl_tawm.simulators.family_named`): ``gym``, ``pde``, ``metaworld``, ``dmc``, or
one a user registered (``torchrl_tawm.register_family``).
"""

from __future__ import annotations

import copy
import warnings

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    EnvBase,
    InitTracker,
    RewardSum,
    SerialEnv,
    StepCounter,
    TransformedEnv,
)

from torchrl_tawm import (
    DtSampler,
    FixedDt,
    Latency,
    LogUniformDt,
    PiecewiseConstantSchedule,
    SimulatorFamily,
    TransitionBalancedDt,
    UniformDt,
    VariableDtTransform,
)
from torchrl_tawm.dt import episode_steps as _episode_steps
from torchrl_tawm.simulators import family_named

# Gymnasium warns at every construction that Pendulum's float64 bounds become float32.
warnings.filterwarnings("ignore", message=".*precision lowered by casting to float32.*")


def make_sampler(cfg: DictConfig, seed: int | None) -> DtSampler:
    """The training Δt sampler: the model's ``fixed_dt`` if it has one, else the ``dt`` group.

    ``dt.balanced: true`` wraps the ``dt.kind`` draw in :class:`~torchrl_tawm.TransitionBalancedDt`
    over what each draw lasts: the env config's episode or ``dt.segment_time``.
    """
    if cfg.model.get("fixed_dt") is not None:
        return FixedDt(float(cfg.model.fixed_dt))
    kind = cfg.dt.kind
    if kind == "fixed":
        return FixedDt(float(cfg.env.default_dt))
    schedule = cfg.env.get("dt_max_schedule")
    if schedule is not None:
        schedule = PiecewiseConstantSchedule({int(k): float(v) for k, v in schedule.items()})
    classes = {"loguniform": LogUniformDt, "uniform": UniformDt}
    if kind not in classes:
        raise ValueError(
            f"dt.kind must be one of ['fixed', 'loguniform', 'uniform'], got {kind!r}."
        )
    sampler = classes[kind](
        float(cfg.env.dt_min), float(cfg.env.dt_max), seed=seed, schedule=schedule
    )
    if not cfg.dt.get("balanced", False):
        return sampler
    segment_time = cfg.dt.get("segment_time")
    if segment_time is not None:
        return TransitionBalancedDt(sampler, max_time=float(segment_time))
    limits = episode_limits(cfg.env)
    if limits["max_time"] is None:
        raise ValueError(
            f"dt.balanced=true weighs each episode by its decisions, but the env config "
            f"{cfg.env.name!r} gives every episode {limits['max_steps']} (episode_decisions): "
            "the draws are balanced already. Use dt.balanced=false."
        )
    return TransitionBalancedDt(sampler, **limits)


def redraws(dt_cfg: DictConfig) -> dict:
    """``VariableDtTransform``'s within-episode redraws from a ``dt`` config."""
    return {
        "per_step": bool(dt_cfg.get("per_step", False)),
        "segment_steps": dt_cfg.get("segment_steps"),
        "segment_time": None if dt_cfg.get("segment_time") is None else float(dt_cfg.segment_time),
    }


def timing(cfg: DictConfig) -> dict:
    """``VariableDtTransform``'s jitter and latency from the ``timing`` config (none when unset).

    Examples:
        >>> from omegaconf import OmegaConf
        >>> from recipe.envs import timing
        >>> timing(OmegaConf.create({"timing": {"jitter": 0.1, "latency": [0.1, 0.5]}}))
        {'jitter': 0.1, 'jitter_bound': 2.0, 'latency': Latency(UniformDt(low=0.1, high=0.5), relative=True)}
    """
    settings = cfg.get("timing") or {}
    out = {}
    if settings.get("jitter") is not None:
        out["jitter"] = float(settings.jitter)
        out["jitter_bound"] = float(settings.get("jitter_bound", 2.0))
    latency = settings.get("latency")
    if latency is not None:
        if isinstance(latency, (int, float)):
            draw = FixedDt(float(latency))
        elif len(latency) == 2:
            draw = UniformDt(float(latency[0]), float(latency[1]))
        else:
            raise ValueError(
                f"timing.latency must be a fraction of Δt or [low, high], got {list(latency)}."
            )
        per_step = bool(settings.get("latency_per_step", False))
        out["latency"] = Latency(draw, relative=True, per_step=per_step)
    elif settings.get("latency_per_step", False):
        raise ValueError("timing.latency_per_step draws ℓ at every decision: set timing.latency.")
    return out


def describe_draw(dt_cfg: DictConfig) -> str:
    """How a ``dt`` config draws Δt, in words: ``"loguniform per episode"``.

    Examples:
        >>> from omegaconf import OmegaConf
        >>> from recipe.envs import describe_draw
        >>> describe_draw(OmegaConf.create({"kind": "loguniform", "per_step": False}))
        'loguniform per episode'
        >>> describe_draw(OmegaConf.create({"kind": "loguniform", "segment_time": 0.5, "balanced": True}))
        'loguniform over transitions, redrawn every 0.5 s'
    """
    kind = f"{dt_cfg.kind} over transitions" if dt_cfg.get("balanced", False) else dt_cfg.kind
    segment_steps = 1 if dt_cfg.get("per_step", False) else dt_cfg.get("segment_steps")
    if segment_steps == 1:
        return f"{kind} per decision"
    if segment_steps is not None:
        return f"{kind}, redrawn every {segment_steps} decisions"
    if dt_cfg.get("segment_time") is not None:
        return f"{kind}, redrawn every {float(dt_cfg.segment_time):g} s"
    return f"{kind} per episode"


def episode_limits(env_cfg: DictConfig) -> dict:
    """``VariableDtTransform``'s episode limits from an ``env`` config.

    ``episode_time`` (seconds) with optional ``episode_min_steps`` / ``episode_max_steps``
    (TAWM's PDE episodes: ``clip(ceil(T/Δt), min, max)`` decisions), or
    ``episode_decisions``, a fixed count (Meta-World's 100).
    """
    time = env_cfg.get("episode_time")
    decisions = env_cfg.get("episode_decisions")
    if decisions is not None and time is not None:
        raise ValueError(
            f"The env config {env_cfg.get('name', env_cfg.get('task'))!r} sets both episode_time "
            "and episode_decisions: an episode is limited in physical time or in decisions."
        )
    return {
        "max_time": None if time is None else float(time),
        "min_steps": env_cfg.get("episode_min_steps"),
        "max_steps": int(decisions) if decisions is not None else env_cfg.get("episode_max_steps"),
    }


def episode_steps(cfg: DictConfig, dt: float) -> int:
    """The number of decisions of one episode at ``dt`` (:func:`torchrl_tawm.dt.episode_steps`)."""
    env = cfg.env
    limits = episode_limits(env)
    if limits["max_time"] is None:
        return limits["max_steps"]
    return _episode_steps(dt, limits["max_time"], limits["min_steps"], limits["max_steps"])


def decision_span(env_cfg: DictConfig) -> float:
    """The simulated seconds of one decision per second of Δt: the env config's ``decision_span``.

    1 where ``"dt"`` is the decision's interval (Pendulum, DMC, the PDEs); Meta-World's Δt is
    the MuJoCo timestep and a decision is two raw steps of 5 frames, 10·Δt.
    """
    span = float(env_cfg.get("decision_span", 1))
    if not span > 0:
        raise ValueError(f"env.decision_span must be positive, got {span}.")
    return span


def train_dt(cfg: DictConfig) -> float:
    """The Δt a fixed-rate model was trained at (its ``fixed_dt``, else the env's default)."""
    fixed = cfg.model.get("fixed_dt")
    return float(cfg.env.default_dt if fixed is None else fixed)


def train_range(cfg: DictConfig) -> tuple[float, float]:
    """The range of Δt a time-aware model trains over: ``(env.dt_min, env.dt_max)``."""
    return float(cfg.env.dt_min), float(cfg.env.dt_max)


def env_family(env_cfg: DictConfig) -> SimulatorFamily:
    """The simulator family ``env.kind`` names, which builds the task's environment.

    Examples:
        >>> from omegaconf import OmegaConf
        >>> from recipe.envs import env_family
        >>> env_family(OmegaConf.create({"kind": "pde"})).batched
        True
    """
    try:
        return family_named(str(env_cfg.kind))
    except ValueError as err:
        raise ValueError(f"env.kind: {err}") from None


def _task_env(cfg: DictConfig, sampler: DtSampler, seed: int) -> EnvBase:
    """The task's environment with ``VariableDtTransform``: the one place that builds it.

    The family's factory returns the bare simulator (``torchrl_tawm.envs``' contract); the
    transform, with the env config's episode limit, is added here.
    """
    env_cfg = cfg.env
    family = env_family(env_cfg)
    base = family.make_env(
        env_cfg,
        seed=seed,
        device=cfg.device,
        num_envs=int(cfg.num_envs) if family.batched else 1,
    )
    transform = VariableDtTransform(
        sampler,
        **redraws(cfg.dt),
        **episode_limits(env_cfg),
        **timing(cfg),
        policy_dt=bool(cfg.dt.get("policy_dt", False)),
    )
    return TransformedEnv(base, transform)


def make_base_env(cfg: DictConfig, sampler: DtSampler, seed: int) -> EnvBase:
    """One environment with ``VariableDtTransform`` applied (before any batching), seeded.

    Its float64 entries (DMC's observations) are cast to float32 here, inside each worker:
    a ``SerialEnv`` whose workers have not all ended their episodes fills the others from
    the float32 input, which a float64 step result cannot be written into.
    """
    env = _task_env(cfg, sampler, seed)
    env.append_transform(DoubleToFloat())
    env.set_seed(seed)
    return env


class ScaledRandomActions(TransformedEnv):
    """A ``TransformedEnv`` whose random actions are scaled by a factor drawn in [0, 1].

    TD-MPC2's seed phase takes actions uniform in the bounds (TorchRL's collectors draw them
    with ``env.rand_action``). In ``A`` dimensions the rms of such a draw concentrates near
    ``1/√3`` of the bound: on the PDE tasks' 8 actuators no draw of thousands comes within a
    fifth of the bound of zero, so the data holds no small action and the model extrapolates
    there (docs/pde.md). Here each draw is multiplied by ``u ~ U(0, 1)``, one ``u`` per
    environment and call, from the global generator (which a checkpoint keeps). The recipe
    builds the training environment with it under ``seed_action_scale=uniform``.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        space = self.action_spec.space
        if not torch.equal(space.low, -space.high):
            raise ValueError(
                "ScaledRandomActions scales the actions about zero: it needs bounds symmetric "
                f"about it, got low {space.low.tolist()} and high {space.high.tolist()}."
            )

    # The one override: the seed phase's actions come from here.
    def rand_action(self, tensordict: TensorDictBase | None = None) -> TensorDictBase:
        tensordict = super().rand_action(tensordict)
        action = tensordict.get(self.action_key)
        scale = torch.rand((*action.shape[:-1], 1), dtype=action.dtype, device=action.device)
        tensordict.set(self.action_key, action * scale)
        return tensordict


def make_env(
    cfg: DictConfig, sampler: DtSampler, seed: int, num_envs: int | None = None
) -> EnvBase:
    """The full training or evaluation environment.

    ``VariableDtTransform`` and ``DoubleToFloat`` sit inside each worker; the usual
    ``StepCounter``, ``InitTracker`` and ``RewardSum`` sit outside. The environment of a
    batched family (the PDEs) is batched natively (``cfg.num_envs``); the others run
    ``num_envs`` workers (default ``cfg.num_envs``) in a ``SerialEnv``, worker ``i`` seeded
    ``seed + i`` with its own copy of the sampler. Under ``seed_action_scale=uniform`` the
    outer environment is a :class:`ScaledRandomActions`.
    """
    num_envs = int(cfg.num_envs if num_envs is None else num_envs)
    if env_family(cfg.env).batched or num_envs == 1:
        base = make_base_env(cfg, sampler, seed)
    else:
        base = SerialEnv(
            num_envs,
            [
                (lambda i=i: make_base_env(cfg, _copy_sampler(sampler, seed + i), seed + i))
                for i in range(num_envs)
            ],
        )
    outer = TransformedEnv if cfg.get("seed_action_scale") is None else ScaledRandomActions
    return outer(base, Compose(StepCounter(), InitTracker(), RewardSum()))


def _copy_sampler(sampler: DtSampler, seed: int) -> DtSampler:
    sampler = copy.deepcopy(sampler)
    sampler.set_seed(seed)
    return sampler
