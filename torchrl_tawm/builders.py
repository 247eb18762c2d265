"""make_tawm: the world model, policy prior, Q ensemble, planner and loss from an environment's specs."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from tensordict.nn import TensorDictModule
from torchrl.data import Bounded
from torchrl.modules.models.tdmpc2 import TdMpc2QEnsemble

from torchrl_tawm.loss import TAWMLoss, tdmpc2_discount
from torchrl_tawm.planner import TimeAwarePlanner
from torchrl_tawm.world_model import TAWMWorldModel, make_policy_prior, make_q_ensemble

__all__ = ["PRESETS", "TAWMParts", "make_tawm"]

_PLANNING_1M = dict(num_samples=512, num_elites=64, num_pi_trajs=24, iterations=6)

#: Model sizes and planning budgets by name. ``batch_size`` is the replay batch
#: the recipes train with; ``make_tawm`` records it in :attr:`TAWMParts.config`.
PRESETS: dict[str, dict[str, Any]] = {
    # for tests: seconds per test
    "tiny": dict(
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
    # at 0.2 s over 3 seeds (results/rejected_cpu_iterations2), so this keeps 3.
    "cpu": dict(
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
    "1M": dict(
        latent_dim=128, mlp_dim=384, encoder_dim=256, num_q=2, batch_size=256, **_PLANNING_1M
    ),
    # TD-MPC2's default (5M) model
    "5M": dict(
        latent_dim=512, mlp_dim=512, encoder_dim=256, num_q=5, batch_size=256, **_PLANNING_1M
    ),
}

#: Options of :func:`make_tawm` beyond the preset's sizes, with their defaults.
_OPTIONS: dict[str, Any] = dict(
    encoder_depth=1,
    simnorm_dim=8,
    num_bins=101,
    vmin=-10.0,
    vmax=10.0,
    dropout=0.01,
    log_std_min=-10.0,
    log_std_max=2.0,
    dt_encoding="raw",
    simnorm="state",
    horizon=3,
    min_std=0.05,
    max_std=2.0,
    temperature=0.5,
    model_steps_per_action=1,
    mpc=True,
    discount=None,
    episode_length=None,
    discount_dt_ref=None,
    rho=0.5,
    consistency_coef=20.0,
    reward_coef=0.1,
    value_coef=0.1,
    entropy_coef=1e-4,
    observation_key="observation",
    dt_key="dt",
    device=None,
)


@dataclass
class TAWMParts:
    """What :func:`make_tawm` builds; the planner and the loss share the three modules."""

    world_model: TAWMWorldModel
    policy_prior: TensorDictModule
    q_ensemble: TdMpc2QEnsemble
    planner: TimeAwarePlanner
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
            "Rescale the actions to [-1, 1] first (for example with a transform that maps "
            "[-1, 1] to the environment's bounds)."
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
        **overrides: any preset entry (sizes, planning budget) or option:
            ``dt_encoding``, ``simnorm``, ``horizon``, ``discount``,
            ``episode_length`` (TD-MPC2's discount heuristic),
            ``discount_dt_ref``, ``model_steps_per_action``, ``mpc``, loss
            coefficients, keys, ``device``...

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
    unknown = sorted(set(overrides) - set(PRESETS[preset]) - set(_OPTIONS))
    if unknown:
        raise TypeError(
            f"make_tawm got unknown options {unknown}; valid ones are "
            f"{sorted(set(PRESETS[preset]) | set(_OPTIONS))}."
        )
    cfg = {**_OPTIONS, **PRESETS[preset], **overrides}
    cfg.update(preset=preset, time_aware=time_aware)
    if integrator is None:
        integrator = "euler" if time_aware else "none"
    cfg["integrator"] = integrator
    observation_dim, action_dim = _spec_dims(env, cfg["observation_key"], cfg["dt_key"], time_aware)
    cfg.update(observation_dim=observation_dim, action_dim=action_dim)
    if cfg["discount"] is None:
        episode_length = cfg["episode_length"]
        cfg["discount"] = 0.99 if episode_length is None else tdmpc2_discount(episode_length)
    elif cfg["episode_length"] is not None:
        raise ValueError("Pass either discount or episode_length, not both.")
    common = dict(time_aware=time_aware, dt_encoding=cfg["dt_encoding"], device=cfg["device"])

    world_model = TAWMWorldModel(
        observation_dim,
        action_dim,
        cfg["latent_dim"],
        encoder_dim=cfg["encoder_dim"],
        encoder_depth=cfg["encoder_depth"],
        mlp_dim=cfg["mlp_dim"],
        simnorm_dim=cfg["simnorm_dim"],
        num_bins=cfg["num_bins"],
        integrator=integrator,
        simnorm=cfg["simnorm"],
        observation_key=cfg["observation_key"],
        dt_key=cfg["dt_key"],
        **common,
    )
    policy_prior = make_policy_prior(
        cfg["latent_dim"],
        action_dim,
        mlp_dim=cfg["mlp_dim"],
        log_std_min=cfg["log_std_min"],
        log_std_max=cfg["log_std_max"],
        dt_key=cfg["dt_key"],
        **common,
    )
    q_ensemble = make_q_ensemble(
        cfg["latent_dim"],
        action_dim,
        mlp_dim=cfg["mlp_dim"],
        num_q=cfg["num_q"],
        num_bins=cfg["num_bins"],
        vmin=cfg["vmin"],
        vmax=cfg["vmax"],
        dropout=cfg["dropout"],
        dt_key=cfg["dt_key"],
        **common,
    )
    loss = TAWMLoss(
        world_model,
        policy_prior,
        q_ensemble,
        horizon=cfg["horizon"],
        discount=cfg["discount"],
        discount_dt_ref=cfg["discount_dt_ref"],
        dt_key=cfg["dt_key"],
        rho=cfg["rho"],
        consistency_coef=cfg["consistency_coef"],
        reward_coef=cfg["reward_coef"],
        value_coef=cfg["value_coef"],
        entropy_coef=cfg["entropy_coef"],
        observation_key=cfg["observation_key"],
    )
    planner = TimeAwarePlanner(
        world_model,
        policy_prior,
        q_ensemble,
        horizon=cfg["horizon"],
        discount=cfg["discount"],
        num_samples=cfg["num_samples"],
        num_elites=cfg["num_elites"],
        num_pi_trajs=cfg["num_pi_trajs"],
        iterations=cfg["iterations"],
        min_std=cfg["min_std"],
        max_std=cfg["max_std"],
        temperature=cfg["temperature"],
        dt_key=cfg["dt_key"],
        model_steps_per_action=cfg["model_steps_per_action"],
        mpc=cfg["mpc"],
        discount_dt_ref=cfg["discount_dt_ref"],
        action_dim=action_dim,
    )
    return TAWMParts(world_model, policy_prior, q_ensemble, planner, loss, cfg)
