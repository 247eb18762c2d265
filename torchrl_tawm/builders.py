"""Builders: the Q ensemble, the policy prior, and make_tawm with its presets.

:func:`make_tawm` builds the world model, policy prior, Q ensemble, planner and
loss from an environment's specs. Its settings are one typed record,
:class:`TAWMConfig`: the model sizes and planning budgets are its :data:`PRESETS`,
every other field takes the default of the class or builder it is passed to (read
from their signatures, upstream's included), so a default changed there is the
default here.
"""

from __future__ import annotations

import functools
import inspect
import math
import numbers
import types
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import torch
import torch.nn as nn
from tensordict import NestedKey
from tensordict.nn import TensorDictModule
from torchrl.data import Bounded, LazyTensorStorage, SliceSampler, TensorDictReplayBuffer
from torchrl.modules import TdMpc2Planner
from torchrl.modules.models.tdmpc2 import TdMpc2QEnsemble
from torchrl.objectives import TdMpc2Loss

from torchrl_tawm._upstream import TdMpc2PolicyPrior
from torchrl_tawm.durations import DurationSearch
from torchrl_tawm.layers import Mish, tdmpc2_mlp
from torchrl_tawm.loss import TAWMLoss, resolve_discount
from torchrl_tawm.planner import TAWMPlanner
from torchrl_tawm.world_model import TAWMPolicyPrior, TAWMQEnsemble, TAWMWorldModel

__all__ = [
    "PRESETS",
    "TAWMConfig",
    "TAWMParts",
    "make_policy_prior",
    "make_q_ensemble",
    "make_tawm",
]


def make_q_ensemble(
    latent_dim: int,
    action_dim: int,
    *,
    mlp_dim: int = 512,
    num_q: int = 5,
    num_bins: int = 101,
    vmin: float = -10.0,
    vmax: float = 10.0,
    dropout: float = 0.01,
    time_aware: bool = True,
    dt_encoding: str = "raw",
    latent_key: NestedKey = "latent",
    action_key: NestedKey = "action",
    dt_key: NestedKey = "dt",
    q_value_key: NestedKey = "q_value",
    device: torch.device | str | None = None,
) -> TdMpc2QEnsemble:
    """Build the Q ensemble: a :class:`TAWMQEnsemble`, or upstream's with ``time_aware=False``.

    Networks as TorchRL's TD-MPC2 (two hidden layers, LayerNorm, Mish, dropout
    after the first layer, zero-initialized output).

    Examples:
        >>> from torchrl_tawm.builders import make_q_ensemble
        >>> make_q_ensemble(16, 2, mlp_dim=32, num_q=2).in_keys
        ['latent', 'action', 'dt']
    """
    if latent_dim <= 0 or action_dim <= 0 or mlp_dim <= 0:
        raise ValueError("latent_dim, action_dim, and mlp_dim must be positive")
    if num_bins <= 1:
        raise ValueError("num_bins must be greater than 1")
    if not 0 <= dropout <= 1:
        raise ValueError(f"dropout must be in [0, 1], got {dropout}.")
    q_networks = [
        tdmpc2_mlp(
            in_features=latent_dim + action_dim + (1 if time_aware else 0),
            out_features=num_bins,
            depth=2,
            num_cells=mlp_dim,
            dropout=dropout,
            activation_class=Mish if time_aware else nn.Mish,
            device=device,
        )
        for _ in range(num_q)
    ]
    with torch.no_grad():
        for network in q_networks:
            network[-1].weight.zero_()
    if not time_aware:
        return TdMpc2QEnsemble(
            q_networks,
            num_bins=num_bins,
            vmin=vmin,
            vmax=vmax,
            in_keys=[latent_key, action_key],
            out_keys=["q_logits"],
            q_value_key=q_value_key,
        )
    return TAWMQEnsemble(
        q_networks,
        num_bins=num_bins,
        vmin=vmin,
        vmax=vmax,
        in_keys=[latent_key, action_key, dt_key],
        q_value_key=q_value_key,
        dt_encoding=dt_encoding,
    )


def make_policy_prior(
    latent_dim: int,
    action_dim: int,
    *,
    mlp_dim: int = 512,
    log_std_min: float = -10.0,
    log_std_max: float = 2.0,
    time_aware: bool = True,
    dt_encoding: str = "raw",
    latent_key: NestedKey = "latent",
    dt_key: NestedKey = "dt",
    out_keys: Sequence[NestedKey] = ("action", "mean", "log_std", "entropy", "scaled_entropy"),
    device: torch.device | str | None = None,
) -> TensorDictModule:
    """Build the policy prior ``(latent, dt) -> (action, mean, log_std, entropy, scaled_entropy)``.

    With ``time_aware=False`` this is upstream's policy prior over the latent only.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_tawm.builders import make_policy_prior
        >>> prior = make_policy_prior(16, 2, mlp_dim=32)
        >>> td = TensorDict({"latent": torch.randn(3, 16), "dt": torch.full((3, 1), 0.05)}, [3])
        >>> prior(td)["action"].shape
        torch.Size([3, 2])
    """
    out_keys = list(out_keys)
    if latent_dim <= 0 or action_dim <= 0 or mlp_dim <= 0:
        raise ValueError("latent_dim, action_dim, and mlp_dim must be positive")
    if len(out_keys) != 5:
        raise ValueError(
            "The policy prior requires five output keys: action, mean, log_std, entropy "
            f"and scaled_entropy, got {out_keys}."
        )
    if (
        not (math.isfinite(log_std_min) and math.isfinite(log_std_max))
        or log_std_max <= log_std_min
    ):
        raise ValueError(
            f"log_std_max must be greater than log_std_min, got {log_std_min}, {log_std_max}."
        )
    network = tdmpc2_mlp(
        in_features=latent_dim + (1 if time_aware else 0),
        out_features=2 * action_dim,
        depth=2,
        num_cells=mlp_dim,
        activation_class=Mish if time_aware else nn.Mish,
        device=device,
    )
    if not time_aware:
        return TensorDictModule(
            TdMpc2PolicyPrior(network, log_std_min, log_std_max, device=device),
            in_keys=[latent_key],
            out_keys=out_keys,
        )
    return TensorDictModule(
        TAWMPolicyPrior(network, log_std_min, log_std_max, device=device, dt_encoding=dt_encoding),
        in_keys=[latent_key, dt_key],
        out_keys=out_keys,
    )


def _default(function: Callable, name: str) -> Any:
    """The signature default of ``function``'s parameter ``name``."""
    return inspect.signature(function).parameters[name].default


def _accepts(hint: Any, value: Any) -> bool:
    """Whether ``value`` is of the type ``hint`` (a class or a union of classes).

    ``bool`` is not taken for ``int`` or ``float``; an integer is taken for ``float``
    (the numeric tower of PEP 484).
    """
    members = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
    for member in members:
        if member is type(None):
            matches = value is None
        elif member in (int, float):
            number = numbers.Integral if member is int else numbers.Real
            matches = isinstance(value, number) and not isinstance(value, bool)
        else:
            matches = isinstance(value, member)
        if matches:
            return True
    return False


@dataclass(frozen=True, kw_only=True)
class TAWMConfig:
    """The settings of a model :func:`make_tawm` builds: sizes, planning budget, options.

    TorchRL describes TD-MPC2 with one config dataclass per part
    (``TdMpc2WorldModelConfig``, ``TdMpc2QEnsembleConfig``, ``TdMpc2PolicyPriorConfig``,
    ``TdMpc2PlannerConfig``, ``TdMpc2LossConfig`` in
    ``torchrl.trainers.algorithms.configs``); this is their fields in one flat record,
    with their names and defaults (a test compares them), plus the time-aware options.
    It does not subclass them: that module needs Hydra to import, which the core does
    not require, and each of them builds upstream's part, which is not time aware.

    The sizes and the planning budget have no default: each of :data:`PRESETS` states
    them. Every other field takes the default of the class or builder it is passed to,
    read from its signature (upstream's included), so a default changed there is the
    default here. Instances are frozen; :func:`dataclasses.replace` makes a variant, and
    a value of the wrong type raises a :class:`TypeError` naming the field.

    Args:
        encoder_depth, simnorm_dim, num_bins, dt_encoding, simnorm: the world model's
            (:class:`~torchrl_tawm.TAWMWorldModel`); ``num_bins`` and ``dt_encoding``
            reach the Q ensemble and the policy prior too.
        vmin, vmax, dropout: the Q ensemble's (:func:`make_q_ensemble`).
        log_std_min, log_std_max: the policy prior's (:func:`make_policy_prior`).
        horizon, min_std, max_std, temperature: TD-MPC2's planning (``horizon`` is the
            loss's too).
        control_dt_key, model_steps_per_action, mpc, discount_dt_ref, plan_dt, latency, durations:
            the planner's (:class:`~torchrl_tawm.TAWMPlanner`); ``discount_dt_ref`` and
            ``latency`` are the loss's too.
        discount, episode_length: the discount, or the episode length its TD-MPC2
            heuristic reads (:func:`~torchrl_tawm.tdmpc2_discount`); neither: 0.99.
        rho, consistency_coef, reward_coef, value_coef, entropy_coef: the loss's
            (:class:`~torchrl_tawm.TAWMLoss`).
        observation_key, dt_key, device: where the parts read and live.
        latent_dim, mlp_dim, encoder_dim, num_q: the model's sizes.
        num_samples, num_elites, num_pi_trajs, iterations: the planning budget.
        batch_size: the replay batch the recipes train with (sub-trajectories).

    Examples:
        >>> from dataclasses import replace
        >>> from torchrl_tawm import PRESETS
        >>> PRESETS["cpu"].latent_dim, PRESETS["cpu"].iterations, PRESETS["cpu"].horizon
        (32, 3, 3)
        >>> replace(PRESETS["cpu"], num_samples=128).num_samples
        128
        >>> replace(PRESETS["cpu"], horizon="3")
        Traceback (most recent call last):
            ...
        TypeError: TAWMConfig.horizon must be int, got '3' (str).
    """

    # The order of the fields is the order of TAWMParts.config, which checkpoints store.
    encoder_depth: int = _default(TAWMWorldModel, "encoder_depth")
    simnorm_dim: int = _default(TAWMWorldModel, "simnorm_dim")
    num_bins: int = _default(TAWMWorldModel, "num_bins")
    dt_encoding: str = _default(TAWMWorldModel, "dt_encoding")
    simnorm: str = _default(TAWMWorldModel, "simnorm")
    vmin: float = _default(make_q_ensemble, "vmin")
    vmax: float = _default(make_q_ensemble, "vmax")
    dropout: float = _default(make_q_ensemble, "dropout")
    log_std_min: float = _default(make_policy_prior, "log_std_min")
    log_std_max: float = _default(make_policy_prior, "log_std_max")
    horizon: int = _default(TdMpc2Planner, "horizon")
    min_std: float = _default(TdMpc2Planner, "min_std")
    max_std: float = _default(TdMpc2Planner, "max_std")
    temperature: float = _default(TdMpc2Planner, "temperature")
    control_dt_key: NestedKey | None = _default(TAWMPlanner, "control_dt_key")
    model_steps_per_action: int = _default(TAWMPlanner, "model_steps_per_action")
    mpc: bool = _default(TAWMPlanner, "mpc")
    discount_dt_ref: float | None = _default(TAWMPlanner, "discount_dt_ref")
    plan_dt: float | None = _default(TAWMPlanner, "plan_dt")
    latency: bool = _default(TAWMPlanner, "latency")
    durations: DurationSearch | None = _default(TAWMPlanner, "durations")
    discount: float | None = _default(TAWMLoss, "discount")
    episode_length: int | None = _default(TAWMLoss, "episode_length")
    rho: float = _default(TdMpc2Loss, "rho")
    consistency_coef: float = _default(TdMpc2Loss, "consistency_coef")
    reward_coef: float = _default(TdMpc2Loss, "reward_coef")
    value_coef: float = _default(TdMpc2Loss, "value_coef")
    entropy_coef: float = _default(TdMpc2Loss, "entropy_coef")
    observation_key: NestedKey = _default(TAWMWorldModel, "observation_key")
    dt_key: NestedKey = _default(TAWMWorldModel, "dt_key")
    # what torch.device takes
    device: torch.device | str | int | None = _default(TAWMWorldModel, "device")
    # the preset's
    latent_dim: int
    mlp_dim: int
    encoder_dim: int
    num_q: int
    num_samples: int
    num_elites: int
    num_pi_trajs: int
    iterations: int
    batch_size: int

    def __post_init__(self) -> None:
        hints = _field_types()
        for item in fields(self):
            value = getattr(self, item.name)
            if not _accepts(hints[item.name], value):
                key = (
                    " (a str, or a tuple of str for a nested key)"
                    if "NestedKey" in item.type
                    else ""
                )
                raise TypeError(
                    f"TAWMConfig.{item.name} must be {item.type}{key}, got {value!r} "
                    f"({type(value).__name__})."
                )


@functools.cache
def _field_types() -> dict[str, Any]:
    """:class:`TAWMConfig`'s annotations as types (they are strings in this module)."""
    return typing.get_type_hints(TAWMConfig)


_PLANNING_1M = dict(num_samples=512, num_elites=64, num_pi_trajs=24, iterations=6)

#: Model sizes and planning budgets by name, each a :class:`TAWMConfig` whose other
#: fields are the defaults. ``batch_size`` is the replay batch the recipes train with;
#: ``make_tawm`` records it in :attr:`TAWMParts.config`.
PRESETS: dict[str, TAWMConfig] = {
    # for tests: seconds per test
    "tiny": TAWMConfig(
        latent_dim=16,
        mlp_dim=32,
        encoder_dim=32,
        num_q=2,
        num_samples=32,
        num_elites=4,
        num_pi_trajs=4,
        iterations=2,
        batch_size=16,
    ),
    # minutes-scale experiments on two CPU cores, sized by measurement
    # (benchmarks/bench_model.py and a grid over sizes, one thread, machine
    # shared with other jobs, CPU time per training-loop step = one plan for
    # one environment + one update): latent 64 / MLP 128 / 128 samples x 4
    # iterations: 87 ms; latent 64 / MLP 128 / 64 x 3: 70 ms; latent 32 /
    # MLP 64 / 64 x 3: 51-52 ms. The cost there is mostly per-call overhead
    # (batch 32 and 64 cost the same), so the model is kept small and the
    # search short. With 2 iterations examples/train.py ran 23.2 steps/s instead
    # of 18.6 (Pendulum, one thread, idle machine), but TAWM then lost its lead
    # at 0.2 s over 3 seeds (docs/decisions.md, "The cpu preset plans with 3 MPPI
    # iterations"), so this keeps 3.
    "cpu": TAWMConfig(
        latent_dim=32,
        mlp_dim=64,
        encoder_dim=64,
        num_q=2,
        num_samples=64,
        num_elites=8,
        num_pi_trajs=8,
        iterations=3,
        batch_size=64,
    ),
    # TD-MPC2's 1M model (num_q=2; official num_enc_layers=2 is encoder_depth=1 here)
    "1M": TAWMConfig(
        latent_dim=128, mlp_dim=384, encoder_dim=256, num_q=2, batch_size=256, **_PLANNING_1M
    ),
    # TD-MPC2's default (5M) model
    "5M": TAWMConfig(
        latent_dim=512, mlp_dim=512, encoder_dim=256, num_q=5, batch_size=256, **_PLANNING_1M
    ),
}


#: Where each setting of :func:`make_tawm` goes: the keywords each part is built with, by
#: :class:`TAWMConfig` field; ``latent_dim`` is positional, ``episode_length`` resolves
#: ``discount``, ``dt_encoding`` and ``device`` reach every part.
_DESTINATIONS: dict[str, tuple[str, ...]] = {
    "world_model": (
        "encoder_dim", "encoder_depth", "mlp_dim", "simnorm_dim", "num_bins", "simnorm",
        "observation_key", "dt_key",
    ),
    "policy_prior": ("mlp_dim", "log_std_min", "log_std_max", "dt_key"),
    "q_ensemble": ("mlp_dim", "num_q", "num_bins", "vmin", "vmax", "dropout", "dt_key"),
    "loss": (
        "horizon", "discount", "discount_dt_ref", "dt_key", "rho", "consistency_coef",
        "reward_coef", "value_coef", "entropy_coef", "observation_key", "latency",
    ),
    "planner": (
        "horizon", "discount", "num_samples", "num_elites", "num_pi_trajs", "iterations",
        "min_std", "max_std", "temperature", "dt_key", "control_dt_key",
        "model_steps_per_action", "mpc", "discount_dt_ref", "plan_dt", "latency", "durations",
    ),
}  # fmt: skip


def _settings_for(cfg: dict[str, Any], part: str) -> dict[str, Any]:
    return {name: cfg[name] for name in _DESTINATIONS[part]}


@dataclass
class TAWMParts:
    """What :func:`make_tawm` builds; the planner and the loss share the three modules.

    Examples:
        >>> from types import SimpleNamespace
        >>> from torchrl.data import Bounded, Composite, Unbounded
        >>> from torchrl_tawm import make_tawm
        >>> specs = SimpleNamespace(
        ...     observation_spec=Composite(observation=Unbounded(3), dt=Unbounded(1)),
        ...     full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))),
        ... )
        >>> parts = make_tawm(specs, preset="tiny")
        >>> parts.loss.world_model is parts.planner.world_model  # one set of modules
        True
        >>> model_optimizer, actor_optimizer = parts.optimizers()
        >>> parts.config["preset"], parts.config["integrator"]
        ('tiny', 'euler')
    """

    world_model: TAWMWorldModel
    policy_prior: TensorDictModule
    q_ensemble: TdMpc2QEnsemble
    planner: TAWMPlanner
    loss: TAWMLoss
    config: dict[str, Any] = field(default_factory=dict)

    def model_parameters(self) -> list[torch.nn.Parameter]:
        """The parameters of TD-MPC2's model optimizer: world model and online Qs."""
        return [*self.world_model.parameters(), *self.q_ensemble.q_params.values(True, True)]

    def optimizers(
        self, lr: float = 3e-4, encoder_lr_scale: float = 0.3
    ) -> tuple[torch.optim.Adam, torch.optim.Adam]:
        """TD-MPC2's optimizers (model with encoder lr × 0.3; actor), for ``TdMpc2OptimizationStepper``.

        Both are :class:`torch.optim.Adam` with ``fused=True`` on CPU and CUDA
        (the same update as the default for-loop Adam, in one kernel: on CPU the
        default loops over parameters in Python, 2 ms a step at the ``cpu`` preset).
        """
        encoder = list(self.world_model.encoder.parameters())
        encoder_ids = {id(p) for p in encoder}
        rest = [p for p in self.model_parameters() if id(p) not in encoder_ids]
        actor_parameters = list(self.policy_prior.parameters())
        fused = all(
            p.device.type in ("cpu", "cuda") and p.dtype in (torch.float32, torch.float64)
            for p in [*encoder, *rest, *actor_parameters]
        )
        model = torch.optim.Adam(
            [{"params": encoder, "lr": lr * encoder_lr_scale}, {"params": rest}],
            lr=lr,
            fused=fused or None,
        )
        actor = torch.optim.Adam(actor_parameters, lr=lr, eps=1e-5, fused=fused or None)
        return model, actor

    def replay_buffer(
        self,
        size: int,
        batch_size: int | None = None,
        *,
        traj_key: NestedKey = ("collector", "traj_ids"),
        device: torch.device | str | None = None,
    ) -> TensorDictReplayBuffer:
        """The replay buffer the loss learns from: sub-trajectories of ``horizon`` transitions.

        A :class:`~torchrl.data.TensorDictReplayBuffer` of ``size`` transitions whose
        :class:`~torchrl.data.SliceSampler` cuts ``batch_size`` sub-trajectories (the
        preset's by default) of ``loss.horizon`` transitions, ``horizon + 1`` observations with
        each transition's ``"next"``, along the collector's trajectory ids, batch-major
        (``[batch_size, horizon]``), as :class:`~torchrl.objectives.TdMpc2Loss` reads them.

        Examples:
            >>> from torchrl.envs import GymEnv, TransformedEnv, ActionScaling, Compose
            >>> from torchrl_tawm import LogUniformDt, VariableDtTransform, make_tawm
            >>> env = TransformedEnv(GymEnv("Pendulum-v1"), Compose(
            ...     VariableDtTransform(LogUniformDt(0.01, 0.2, seed=0)), ActionScaling()))
            >>> parts = make_tawm(env, preset="tiny")
            >>> buffer = parts.replay_buffer(1000)
            >>> buffer.sampler.slice_len == parts.loss.horizon
            True
        """
        horizon = self.loss.horizon
        return TensorDictReplayBuffer(
            storage=LazyTensorStorage(int(size), device="cpu" if device is None else device),
            sampler=SliceSampler(
                slice_len=horizon, traj_key=traj_key, strict_length=True, output_layout="batch_time"
            ),
            batch_size=int(self.config["batch_size"] if batch_size is None else batch_size)
            * horizon,
        )


def _spec_dims(env: Any, observation_key: Any, dt_key: Any, time_aware: bool) -> tuple[int, int]:
    observation_spec = env.observation_spec
    if observation_key not in observation_spec.keys(True):
        raise KeyError(
            f"The environment has no {observation_key!r} observation; its observation keys "
            f"are {list(observation_spec.keys(True, True))}."
        )
    observation_dim = observation_spec[observation_key].shape[-1]
    if time_aware and dt_key not in observation_spec.keys(True):
        raise KeyError(
            f"A time-aware model needs the environment to write {dt_key!r}; add "
            "VariableDtTransform to the environment (or pass time_aware=False)."
        )
    action_spec = env.full_action_spec
    action_keys = list(action_spec.keys(True, True))
    if len(action_keys) != 1:
        raise ValueError(f"make_tawm expects a single action, got keys {action_keys}.")
    action_spec = action_spec[action_keys[0]]
    if not isinstance(action_spec, Bounded) or not (
        torch.allclose(action_spec.space.low, torch.tensor(-1.0))
        and torch.allclose(action_spec.space.high, torch.tensor(1.0))
    ):
        bounds = (
            f"[{action_spec.space.low.min().item()}, {action_spec.space.high.max().item()}]"
            if isinstance(action_spec, Bounded)
            else "unbounded"
        )
        raise ValueError(
            f"TD-MPC2 plans actions in [-1, 1], but the environment's action spec is {bounds}. "
            "Rescale the actions to [-1, 1] first: append torchrl.envs.ActionScaling() to the "
            "environment (it maps the policy's [-1, 1] to the environment's bounds)."
        )
    return int(observation_dim), int(action_spec.shape[-1])


def make_tawm(
    env: Any,
    preset: str = "cpu",
    integrator: str | None = None,
    time_aware: bool = True,
    **overrides: Any,
) -> TAWMParts:
    """Build TAWM (or, with ``time_aware=False``, TorchRL's TD-MPC2) for an environment.

    The observation size is read from ``env.observation_spec["observation"]``
    and the action size from ``env.full_action_spec``. Actions must be
    bounded in ``[-1, 1]`` (as TD-MPC2 plans them); a time-aware model needs
    ``"dt"`` among the environment's observations (``VariableDtTransform``
    writes it).

    Args:
        env: a TorchRL environment (anything with ``observation_spec`` and
            ``full_action_spec``).
        preset (str, optional): one of :data:`PRESETS` (``"tiny"``, ``"cpu"``,
            ``"1M"``, ``"5M"``). Defaults to ``"cpu"``.
        integrator (str, optional): ``"euler"`` (default when time aware),
            ``"rk4"``, ``"rk4_classic"`` or ``"none"``.
        time_aware (bool, optional): condition on Δt. Defaults to ``True``.
        **overrides: any :class:`TAWMConfig` field, replacing the preset's value
            (:func:`dataclasses.replace`): sizes, planning budget, ``dt_encoding``,
            ``simnorm``, ``horizon``, ``discount``, ``episode_length`` (TD-MPC2's
            discount heuristic), ``discount_dt_ref``, ``model_steps_per_action``,
            ``mpc``, ``latency`` (loss and planner model late commands), loss
            coefficients, keys, ``device``...

    Raises:
        TypeError: an unknown option (naming the known ones), or a value of the
            wrong type for its field.

    Returns:
        A :class:`TAWMParts` whose planner and loss share the modules.

    Examples:
        >>> from types import SimpleNamespace
        >>> from torchrl.data import Bounded, Composite, Unbounded
        >>> from torchrl_tawm import make_tawm
        >>> specs = SimpleNamespace(
        ...     observation_spec=Composite(observation=Unbounded(3), dt=Unbounded(1)),
        ...     full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))),
        ... )
        >>> parts = make_tawm(specs, preset="tiny", episode_length=200)
        >>> parts.planner.discount
        0.975
    """
    if preset not in PRESETS:
        raise ValueError(f"Unknown preset {preset!r}; expected one of {list(PRESETS)}.")
    known = [item.name for item in fields(TAWMConfig)]
    unknown = sorted(set(overrides) - set(known))
    if unknown:
        raise TypeError(f"make_tawm got unknown options {unknown}; valid ones are {sorted(known)}.")
    settings = replace(PRESETS[preset], **overrides)
    cfg = {name: getattr(settings, name) for name in known}
    cfg.update(preset=preset, time_aware=time_aware)
    observation_dim, action_dim = _spec_dims(env, cfg["observation_key"], cfg["dt_key"], time_aware)
    cfg.update(observation_dim=observation_dim, action_dim=action_dim)
    cfg["discount"] = resolve_discount(cfg["discount"], cfg["episode_length"])
    common = dict(time_aware=time_aware, dt_encoding=cfg["dt_encoding"], device=cfg["device"])

    world_model = TAWMWorldModel(
        observation_dim,
        action_dim,
        cfg["latent_dim"],
        integrator=integrator,
        **_settings_for(cfg, "world_model"),
        **common,
    )
    policy_prior = make_policy_prior(
        cfg["latent_dim"], action_dim, **_settings_for(cfg, "policy_prior"), **common
    )
    q_ensemble = make_q_ensemble(
        cfg["latent_dim"], action_dim, **_settings_for(cfg, "q_ensemble"), **common
    )
    cfg["integrator"] = world_model.integrator
    loss = TAWMLoss(world_model, policy_prior, q_ensemble, **_settings_for(cfg, "loss"))
    planner = TAWMPlanner(
        world_model,
        policy_prior,
        q_ensemble,
        action_dim=action_dim,
        **_settings_for(cfg, "planner"),
    )
    return TAWMParts(world_model, policy_prior, q_ensemble, planner, loss, cfg)
