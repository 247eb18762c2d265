"""The TAWM world model: TorchRL's TD-MPC2 networks with the time step Δt as an input.

:class:`TAWMWorldModel` is a :class:`~torchrl.modules.WorldModel` whose
``dynamics`` (a :class:`TAWMDynamics`) and ``reward_head`` read ``"dt"`` next
to the latent and the action; :class:`TAWMQEnsemble` and
:class:`TAWMPolicyPrior` give the Q ensemble and the policy prior the same
extra input. With ``time_aware=False`` nothing reads ``"dt"`` and every piece
is built exactly as TorchRL's TD-MPC2. The builders of the Q ensemble and the
policy prior, and :func:`~torchrl_tawm.make_tawm`, live in
:mod:`torchrl_tawm.builders`; the layers in :mod:`torchrl_tawm.layers`.

This module knows nothing of environments.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import torch
import torch.nn as nn
from tensordict import NestedKey, TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.modules import WorldModel
from torchrl.modules.models.tdmpc2 import (
    SimplicialNormalization,
    TdMpc2QEnsemble,
    symlog_two_hot_decode,
)

from torchrl_tawm._upstream import TdMpc2PolicyPrior
from torchrl_tawm.dt import check_dt, check_positive_int, log_time
from torchrl_tawm.integrators import DEFAULT_INTEGRATOR, INTEGRATORS, get_integrator
from torchrl_tawm.layers import (
    DT_ENCODINGS,
    STACKED_LAYERS,
    DtConditioned,
    Mish,
    SimNorm,
    _broadcast_dt,
    _check_choice,
    concat_dt,
    stacked_mlp,
    tdmpc2_mlp,
)

__all__ = [
    "SIMNORM_MODES",
    "TAWMDynamics",
    "TAWMPolicyPrior",
    "TAWMQEnsemble",
    "TAWMWorldModel",
]

#: Where SimNorm applies: to the increment ``d`` (the published code) or to ``z + tau * d``.
SIMNORM_MODES = ("increment", "state")


class TAWMDynamics(nn.Module):
    """TAWM latent dynamics: ``z' = integrator(d, z, a, dt)`` with ``d`` a Δt-conditioned MLP.

    Args:
        network (nn.Module): the increment MLP over ``cat(z, a, dt feature)``.
        integrator (str, optional): one of ``"euler"``, ``"rk4"``,
            ``"rk4_classic"``, ``"none"`` (the network's output is ``z'``).
            Defaults to ``"euler"``.
        dt_encoding (str, optional): see :func:`encode_dt`. Defaults to ``"raw"``.
        simnorm (str, optional): ``"state"`` (default) or ``"increment"``; with
            ``"state"``, SimNorm is applied to the integrated latent, which then
            lies on the simplex product like the encoder's (note that
            ``SimNorm(z)`` is not ``z``, so the map is not the identity at
            ``tau = 0``); with ``"increment"`` (the published code) the network
            ends in SimNorm. Ignored with ``integrator="none"``.
        simnorm_dim (int, optional): SimNorm group size. Defaults to ``8``.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.world_model import TAWMDynamics
        >>> dynamics = TAWMDynamics(torch.nn.Linear(16 + 2 + 1, 16))
        >>> dynamics(torch.randn(4, 16), torch.randn(4, 2), torch.full((4, 1), 0.01)).shape
        torch.Size([4, 16])
    """

    def __init__(
        self,
        network: nn.Module,
        integrator: str = DEFAULT_INTEGRATOR,
        dt_encoding: str = "raw",
        simnorm: str = "state",
        simnorm_dim: int = 8,
    ) -> None:
        super().__init__()
        self.increment = DtConditioned(network, dt_encoding)
        self.integrator = _check_choice("integrator", integrator, tuple(INTEGRATORS))
        self._integrate = get_integrator(integrator)
        self.simnorm = _check_choice("simnorm", simnorm, SIMNORM_MODES)
        self.state_norm = (
            SimNorm(simnorm_dim) if simnorm == "state" and integrator != "none" else None
        )

    def forward(self, latent: torch.Tensor, action: torch.Tensor, dt: torch.Tensor) -> torch.Tensor:
        dt = _broadcast_dt(check_dt(dt), latent)
        next_latent = self._integrate(self.increment, latent, action, dt, tau=log_time)
        if self.state_norm is not None:
            next_latent = self.state_norm(next_latent)
        return next_latent


class TAWMPolicyPrior(TdMpc2PolicyPrior):
    """TD-MPC2's policy prior ``π(z, Δt)``: the Δt feature is concatenated last to the latent.

    Takes the arguments of upstream's ``_TdMpc2PolicyPrior`` plus
    ``dt_encoding``; returns the same five tensors (action, mean, log_std,
    entropy, scaled_entropy).

    Examples:
        >>> import torch
        >>> from torchrl_tawm.world_model import TAWMPolicyPrior
        >>> prior = TAWMPolicyPrior(torch.nn.Linear(16 + 1, 2 * 3), -10.0, 2.0)
        >>> action, *_ = prior(torch.randn(4, 16), torch.full((4, 1), 0.01))
        >>> action.shape
        torch.Size([4, 3])
    """

    def __init__(
        self,
        network: nn.Module,
        log_std_min: float,
        log_std_max: float,
        device: torch.device | str | None = None,
        dt_encoding: str = "raw",
    ) -> None:
        super().__init__(network, log_std_min, log_std_max, device=device)
        self.dt_encoding = _check_choice("dt_encoding", dt_encoding, DT_ENCODINGS)

    # Upstream's forward takes the latent only: append the Δt feature, then defer to it.
    def forward(self, latent: torch.Tensor, dt: torch.Tensor):
        return super().forward(concat_dt([latent], dt, self.dt_encoding))


class TAWMQEnsemble(TdMpc2QEnsemble):
    """TD-MPC2's Q ensemble with a third input, Δt: ``Q(z, a, Δt)``.

    Same arguments as :class:`~torchrl.modules.models.tdmpc2.TdMpc2QEnsemble`,
    except that ``in_keys`` holds three keys (latent, action, Δt; defaults to
    ``["latent", "action", "dt"]``) and ``dt_encoding`` selects the Δt feature.
    Each Q network reads ``cat(latent, action, dt feature)``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.modules import MLP
        >>> from torchrl_tawm.world_model import TAWMQEnsemble
        >>> nets = [MLP(in_features=4 + 2 + 1, out_features=5, depth=1, num_cells=8) for _ in range(2)]
        >>> q = TAWMQEnsemble(nets, num_bins=5, vmin=-10.0, vmax=10.0)
        >>> td = TensorDict(
        ...     {"latent": torch.randn(3, 4), "action": torch.randn(3, 2), "dt": torch.full((3, 1), 0.05)},
        ...     batch_size=[3],
        ... )
        >>> q(td)["q_logits"].shape
        torch.Size([3, 2, 5])
    """

    def __init__(
        self,
        q_networks: Sequence[nn.Module],
        *,
        num_bins: int,
        vmin: float,
        vmax: float,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        q_value_key: NestedKey = "q_value",
        dt_encoding: str = "raw",
    ) -> None:
        in_keys = ["latent", "action", "dt"] if in_keys is None else list(in_keys)
        if len(in_keys) != 3:
            raise ValueError(
                "TAWMQEnsemble requires exactly three input keys (latent, action, dt), "
                f"got {in_keys}."
            )
        super().__init__(
            q_networks,
            num_bins=num_bins,
            vmin=vmin,
            vmax=vmax,
            in_keys=in_keys[:2],
            out_keys=out_keys,
            q_value_key=q_value_key,
        )
        dt_key = tuple(in_keys[2]) if isinstance(in_keys[2], list) else in_keys[2]
        if dt_key in self.in_keys or dt_key in self.out_keys:
            raise ValueError(f"The dt key {dt_key!r} must be distinct from the other keys.")
        self.in_keys = [*self.in_keys, dt_key]
        self.dt_encoding = _check_choice("dt_encoding", dt_encoding, DT_ENCODINGS)

    @property
    def dt_key(self) -> NestedKey:
        """The key of the Δt input."""
        return self.in_keys[2]

    # Upstream evaluates all num_q heads and keeps two; with dropout off (planning), the other
    # heads cannot change the result, so evaluate only the two drawn (same randperm draw).
    def reduce(
        self,
        tensordict: TensorDictBase,
        *,
        reduction: Literal["min", "avg"],
        source: Literal["online", "detached", "target"] = "online",
    ) -> TensorDictBase:
        """Write TD-MPC2's two-Q reduction (``"min"`` or ``"avg"``) to ``tensordict``.

        As upstream's :meth:`~torchrl.modules.models.tdmpc2.TdMpc2QEnsemble.reduce`
        (same draw of the two Q functions, same values); when no dropout is active
        only the two drawn Q networks are evaluated.
        """
        if self._dropout_active(source) or reduction not in {"min", "avg"}:
            return super().reduce(tensordict, reduction=reduction, source=source)
        latent, action = self._inputs(tensordict)
        qidx = torch.randperm(self.num_q, device=latent.device)[:2]
        values = symlog_two_hot_decode(
            self._q_logits(latent, action, source, qidx), self.vmin, self.vmax, self.num_bins
        )
        q_value = values.min(dim=0).values if reduction == "min" else values.sum(dim=0) / 2
        tensordict.set(self.q_value_key, q_value)
        return tensordict

    def _dropout_active(self, source: str) -> bool:
        module = self._source(source)[1]
        return module.training and any(
            isinstance(layer, nn.Dropout) and layer.p > 0 for layer in module.modules()
        )

    # Fold the Δt feature into the action input, so upstream's forward/reduce run unchanged.
    # vmap + to_module cost milliseconds per call at small sizes: run the stacked MLP as batched matmuls.
    def _q_logits(
        self,
        latent: torch.Tensor,
        action: torch.Tensor,
        source: str,
        index: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The logits of every Q network, ``[num_q, *batch, num_bins]``, or of those in ``index``."""
        params, module = self._source(source)
        layers = list(module.named_children())
        if not all(isinstance(layer, STACKED_LAYERS) for _, layer in layers):
            logits = super()._q_logits(latent, action, source)
            return logits if index is None else logits[index]
        if index is not None:
            params = params[index]
        x = torch.cat((latent, action), dim=-1)
        batch_shape = x.shape[:-1]
        x = x.reshape(1, -1, x.shape[-1]).expand(
            self.num_q if index is None else len(index), -1, -1
        )
        x = stacked_mlp(params, layers, x)
        return x.reshape(x.shape[0], *batch_shape, x.shape[-1])

    def _inputs(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        values = tuple(tensordict.get(key, None) for key in self.in_keys)
        missing = [key for key, value in zip(self.in_keys, values, strict=True) if value is None]
        if missing:
            raise KeyError(f"Missing TAWM Q ensemble input keys: {missing}")
        latent, action, dt = values
        return latent, concat_dt([action], dt, self.dt_encoding, name=str(self.dt_key))


def _next_key(key: NestedKey) -> NestedKey:
    if isinstance(key, tuple):
        return key if key and key[0] == "next" else ("next", *key)
    return ("next", key)


def _resolve_integrator(time_aware: bool, integrator: str | None) -> str:
    """The dynamics' integrator: the default of its kind when ``None``; refused if it does not fit."""
    if integrator is None:
        integrator = DEFAULT_INTEGRATOR if time_aware else "none"
    _check_choice("integrator", integrator, tuple(INTEGRATORS))
    if time_aware and integrator == "none":
        raise ValueError(
            "integrator='none' is plain TD-MPC2's next-state network, which ignores the "
            "time step's span: use time_aware=False for it, or an integrator "
            f"({', '.join(name for name in INTEGRATORS if name != 'none')}) with time_aware=True."
        )
    if not time_aware and integrator != "none":
        raise ValueError(
            f"integrator={integrator!r} needs Δt: use time_aware=True, or "
            "integrator='none' for plain TD-MPC2."
        )
    return integrator


class TAWMWorldModel(WorldModel):
    """TD-MPC2's state-based world model with Δt-conditioned dynamics and reward.

    - ``encoder``: ``observation -> latent`` (not conditioned on Δt), as upstream.
    - ``dynamics``: ``(latent, action, dt) -> ("next", latent)``, a
      :class:`TAWMDynamics`: ``z' = z + tau(dt) * d(z, a, dt)`` for Euler.
    - ``reward_head``: ``(latent, action, dt) -> ("next", reward_logits)``.

    With ``time_aware=False`` the three modules are TorchRL's TD-MPC2 ones
    (the dynamics MLP maps ``(z, a)`` to ``z'``, nothing reads ``"dt"``): the
    same architecture, initialization and keys as TorchRL's TD-MPC2 world model
    (``torchrl.trainers.algorithms.configs.TdMpc2WorldModelConfig``).

    Args:
        observation_dim (int): size of the (flat) observation.
        action_dim (int): size of the action.
        latent_dim (int): size of the latent; a multiple of ``simnorm_dim``.

    Keyword Args:
        encoder_dim (int, optional): encoder width. Defaults to ``256``.
        encoder_depth (int, optional): encoder hidden layers. Defaults to ``1``.
        mlp_dim (int, optional): dynamics/reward width. Defaults to ``512``.
        simnorm_dim (int, optional): SimNorm group size. Defaults to ``8``.
        num_bins (int, optional): reward bins. Defaults to ``101``.
        time_aware (bool, optional): condition dynamics and reward on Δt.
            Defaults to ``True``.
        integrator (str, optional): ``"euler"`` (default when time aware),
            ``"rk4"`` (the paper's, 6 evaluations), ``"rk4_classic"`` or
            ``"none"`` (the only one, and the default, without ``time_aware``).
        dt_encoding (str, optional): ``"raw"`` (default, as the published
            code), ``"log10"`` or ``"tau"``.
        simnorm (str, optional): ``"state"`` (default: better on Pendulum at
            0.2 s over 3 seeds, docs/recipes.md) or ``"increment"`` (the
            published code); see :class:`TAWMDynamics`.
        observation_key, action_key, latent_key, reward_logits_key, dt_key
            (NestedKey, optional): the keys read and written.
        device (torch.device, optional): where to build the networks.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_tawm import TAWMWorldModel
        >>> wm = TAWMWorldModel(3, 1, 16, encoder_dim=32, mlp_dim=32)
        >>> td = TensorDict(
        ...     {"observation": torch.randn(4, 3), "action": torch.rand(4, 1), "dt": torch.full((4, 1), 0.05)},
        ...     batch_size=[4],
        ... )
        >>> wm(td)["next", "latent"].shape
        torch.Size([4, 16])
    """

    def __init__(
        self,
        observation_dim: int,
        action_dim: int,
        latent_dim: int,
        *,
        encoder_dim: int = 256,
        encoder_depth: int = 1,
        mlp_dim: int = 512,
        simnorm_dim: int = 8,
        num_bins: int = 101,
        time_aware: bool = True,
        integrator: str | None = None,
        dt_encoding: str = "raw",
        simnorm: str = "state",
        observation_key: NestedKey = "observation",
        action_key: NestedKey = "action",
        latent_key: NestedKey = "latent",
        reward_logits_key: NestedKey = "reward_logits",
        dt_key: NestedKey = "dt",
        device: torch.device | str | None = None,
    ) -> None:
        for name, value in (
            ("observation_dim", observation_dim),
            ("action_dim", action_dim),
            ("latent_dim", latent_dim),
            ("encoder_dim", encoder_dim),
            ("mlp_dim", mlp_dim),
        ):
            check_positive_int(name, value)
        if simnorm_dim <= 0 or latent_dim % simnorm_dim:
            raise ValueError(
                f"simnorm_dim must be a positive divisor of latent_dim={latent_dim}, "
                f"got {simnorm_dim}."
            )
        integrator = _resolve_integrator(time_aware, integrator)
        _check_choice("dt_encoding", dt_encoding, DT_ENCODINGS)
        _check_choice("simnorm", simnorm, SIMNORM_MODES)

        # time-aware networks use the faster CPU kernels; plain TD-MPC2 keeps upstream's modules
        activation, norm = (Mish, SimNorm) if time_aware else (nn.Mish, SimplicialNormalization)
        encoder = TensorDictModule(
            tdmpc2_mlp(
                in_features=observation_dim,
                out_features=latent_dim,
                depth=encoder_depth,
                num_cells=encoder_dim,
                output_activation=norm(simnorm_dim),
                activation_class=activation,
                device=device,
            ),
            in_keys=[observation_key],
            out_keys=[latent_key],
        )
        extra = 1 if time_aware else 0
        normalize_increment = integrator == "none" or simnorm == "increment"
        dynamics_net = tdmpc2_mlp(
            in_features=latent_dim + action_dim + extra,
            out_features=latent_dim,
            depth=2,
            num_cells=mlp_dim,
            output_activation=norm(simnorm_dim) if normalize_increment else None,
            activation_class=activation,
            device=device,
        )
        reward_net = tdmpc2_mlp(
            in_features=latent_dim + action_dim + extra,
            out_features=num_bins,
            depth=2,
            num_cells=mlp_dim,
            activation_class=activation,
            device=device,
        )
        with torch.no_grad():
            reward_net[-1].weight.zero_()
        if time_aware:
            dynamics = TensorDictModule(
                TAWMDynamics(
                    dynamics_net,
                    integrator=integrator,
                    dt_encoding=dt_encoding,
                    simnorm=simnorm,
                    simnorm_dim=simnorm_dim,
                ),
                in_keys=[latent_key, action_key, dt_key],
                out_keys=[_next_key(latent_key)],
            )
            reward = TensorDictModule(
                DtConditioned(reward_net, dt_encoding),
                in_keys=[latent_key, action_key, dt_key],
                out_keys=[_next_key(reward_logits_key)],
            )
        else:
            dynamics = TensorDictModule(
                dynamics_net,
                in_keys=[latent_key, action_key],
                out_keys=[_next_key(latent_key)],
            )
            reward = TensorDictModule(
                reward_net,
                in_keys=[latent_key, action_key],
                out_keys=[_next_key(reward_logits_key)],
            )
        super().__init__(encoder, dynamics, reward)
        self.time_aware = bool(time_aware)
        self.integrator = integrator
        self.dt_encoding = dt_encoding
        self.simnorm = simnorm
        self.dt_key = dt_key if time_aware else None
