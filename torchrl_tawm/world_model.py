"""The TAWM world model: TorchRL's TD-MPC2 networks with the time step Δt as an input.

:class:`TAWMWorldModel` is a :class:`~torchrl.modules.WorldModel` whose
``dynamics`` and ``reward_head`` read ``"dt"`` next to the latent and the
action; :class:`TAWMQEnsemble` and :func:`make_policy_prior` give the Q
ensemble and the policy prior the same extra input. With ``time_aware=False``
nothing reads ``"dt"`` and every piece is built exactly as TorchRL's TD-MPC2
(``torchrl.trainers.algorithms.configs.modules._make_tdmpc2_*``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Literal

import torch
import torch.nn as nn
import torch.nn.functional as F
from tensordict import NestedKey, TensorDict, TensorDictBase, unravel_key
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.modules import WorldModel
from torchrl.modules.models.tdmpc2 import (
    SimplicialNormalization,
    TdMpc2QEnsemble,
    _TdMpc2PolicyPrior,
    symlog_two_hot_decode,
)
from torchrl.trainers.algorithms.configs.modules import (
    _make_tdmpc2_mlp,
    _make_tdmpc2_policy_prior,
    _make_tdmpc2_q_ensemble,
)

from torchrl_tawm.dt import check_dt, tau
from torchrl_tawm.integrators import INTEGRATORS, get_integrator

__all__ = [
    "DT_ENCODINGS",
    "SIMNORM_MODES",
    "DtConditioned",
    "TAWMQEnsemble",
    "TAWMWorldModel",
    "TimeAwareDynamics",
    "TimeAwarePolicyPrior",
    "call_module",
    "make_tensordict",
    "call_world_model",
    "encode_dt",
    "make_policy_prior",
    "make_q_ensemble",
]

#: How Δt enters the networks: seconds (the published code), ``log10`` seconds, or ``tau``.
DT_ENCODINGS = ("raw", "log10", "tau")
#: Where SimNorm applies: to the increment ``d`` (the published code) or to ``z + tau * d``.
SIMNORM_MODES = ("increment", "state")


def _check_choice(name: str, value: str, valid: Sequence[str]) -> str:
    if value not in valid:
        raise ValueError(f"Unknown {name} {value!r}; expected one of {sorted(valid)}.")
    return value


def encode_dt(dt: torch.Tensor, encoding: str = "raw") -> torch.Tensor:
    """The network feature of a time step.

    Args:
        dt (torch.Tensor): time steps in seconds.
        encoding (str, optional): ``"raw"`` (seconds), ``"log10"`` or ``"tau"``
            (:func:`~torchrl_tawm.tau`). Defaults to ``"raw"``.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.world_model import encode_dt
        >>> encode_dt(torch.tensor([[0.01]]), "log10")
        tensor([[-2.]])
    """
    if encoding == "raw":
        return dt
    if encoding == "log10":
        return torch.log10(dt)
    if encoding == "tau":
        return tau(dt)
    raise ValueError(f"Unknown dt_encoding {encoding!r}; expected one of {sorted(DT_ENCODINGS)}.")


def _broadcast_dt(dt: torch.Tensor, reference: torch.Tensor, name: str = "dt") -> torch.Tensor:
    """Expand ``dt`` (``[*batch, 1]``) to the batch shape of ``reference`` (``[*batch, n]``)."""
    if dt.ndim == 0 or dt.shape[-1] != 1:
        raise ValueError(
            f"{name} must have a trailing singleton dimension ([*batch, 1]), got shape "
            f"{tuple(dt.shape)}."
        )
    shape = (*reference.shape[:-1], 1)
    if dt.shape == shape:
        return dt
    try:
        return dt.expand(shape)
    except RuntimeError:
        raise ValueError(
            f"{name} of shape {tuple(dt.shape)} does not broadcast to the batch shape "
            f"{tuple(reference.shape[:-1])} of its inputs."
        ) from None


class _Outputs(dict):
    """Tensors by unravelled key, read with ``.get(key)`` as a TensorDict's."""

    def get(self, key: NestedKey, default: torch.Tensor | None = None) -> torch.Tensor | None:
        return dict.get(self, unravel_key(key), default)


def _plain_parts(module: nn.Module) -> tuple[TensorDictModule, ...] | None:
    """The TensorDictModules of ``module`` when calling them on tensors is what its forward does."""
    parts = None
    if type(module) is TensorDictModule:
        parts = (module,)
    elif type(module) is TensorDictSequential and not (
        module.partial_tolerant or module._select_before_return or module.inplace is False
    ):
        children = module.module
        parts = tuple(children.values() if isinstance(children, nn.ModuleDict) else children)
    if parts is not None and not all(
        type(part) is TensorDictModule
        and part._kwargs is None
        and part.method is None
        and not part.method_kwargs
        and part.inplace is True
        and list(part.out_keys) == list(part.out_keys_source)
        and "_" not in part.out_keys
        for part in parts
    ):
        parts = None
    return parts


def _hooked(modules: Iterable[nn.Module]) -> bool:
    from torch.nn.modules import module as _module

    if getattr(_module, "_global_forward_hooks", None) or getattr(
        _module, "_global_forward_pre_hooks", None
    ):
        return True
    return any(m._forward_hooks or m._forward_pre_hooks for m in modules)


def make_tensordict(
    entries: Sequence[tuple[NestedKey, torch.Tensor]],
    batch_size: Sequence[int],
    device: torch.device | str | None = None,
) -> TensorDict:
    """A TensorDict holding ``entries``, ``(key, tensor)`` pairs.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.world_model import make_tensordict
        >>> make_tensordict([("x", torch.ones(4, 3))], [4])["x"].shape
        torch.Size([4, 3])
    """
    td = TensorDict({}, batch_size=batch_size, device=device)
    for key, value in entries:
        td.set(key, value)
    return td


def call_module(
    module: nn.Module,
    entries: Sequence[tuple[NestedKey, torch.Tensor]],
    batch_size: Sequence[int],
    device: torch.device | str | None = None,
) -> TensorDictBase | _Outputs:
    """Run a TensorDict module on ``entries`` and return what it wrote, readable with ``.get``.

    A :class:`~tensordict.nn.TensorDictModule`, or a
    :class:`~tensordict.nn.TensorDictSequential` of them, without hooks, keyword
    inputs or methods, is called on the tensors directly: its forward would read
    the same tensors and write the same outputs, but building and dispatching
    through a TensorDict costs about as much as the small networks of the ``cpu``
    preset (about 12% of a plan). Any other module gets a TensorDict.

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_tawm.world_model import call_module
        >>> linear = TensorDictModule(torch.nn.Linear(3, 2), in_keys=["x"], out_keys=[("next", "y")])
        >>> call_module(linear, [("x", torch.ones(4, 3))], [4]).get(("next", "y")).shape
        torch.Size([4, 2])
    """
    parts = _plain_parts(module)
    if parts is None or _hooked((module, *parts)):
        return module(make_tensordict(entries, batch_size, device))
    values = _Outputs((unravel_key(key), value) for key, value in entries)
    for part in parts:
        out = part.module(*[values[key] for key in part.in_keys])
        values.update(zip(part.out_keys, out if type(out) is tuple else (out,), strict=True))
    return values


#: the WorldModel methods that planner and loss call, with the module each runs
_WORLD_MODEL_CALLS = {"step": "step_module", "encode": "encoder"}


def call_world_model(
    world_model: WorldModel,
    method: Literal["step", "encode"],
    entries: Sequence[tuple[NestedKey, torch.Tensor]],
    batch_size: Sequence[int],
    device: torch.device | str | None = None,
) -> TensorDictBase | _Outputs:
    """``world_model.step`` or ``.encode`` on ``entries``, through :func:`call_module`.

    The step module (or the encoder) is called on the tensors; a world model that
    overrides :meth:`~torchrl.modules.WorldModel.step` (or ``encode``) gets a
    TensorDict and its own method.
    """
    if getattr(type(world_model), method) is getattr(WorldModel, method):
        module = getattr(world_model, _WORLD_MODEL_CALLS[method])
        return call_module(module, entries, batch_size, device)
    return getattr(world_model, method)(make_tensordict(entries, batch_size, device))


#: below this size the closed form's six kernel launches cost more than torch's one
_MISH_MIN_NUMEL = 8192
#: the closed form runs over chunks of this many elements (1 MiB of float32), so
#: that its temporaries stay in cache; on a whole ``1M``-preset plan activation
#: (4096 x 384) it is about 1.7x slower than chunked
_MISH_CHUNK_NUMEL = 1 << 18


def _mish_into(input: torch.Tensor, out: torch.Tensor, derivative: torch.Tensor | None) -> None:
    """Closed-form Mish of a contiguous chunk into ``out`` (and its derivative)."""
    exp = input.clamp(min=-80.0, max=20.0).exp_()
    n = exp.add(2.0).mul_(exp)
    denominator = n + 2.0
    t = n.div_(denominator)
    if derivative is not None:
        slope = exp.add(1.0).mul_(exp).mul_(4.0).div_(denominator.square_())
        torch.mul(slope, input, out=derivative).add_(t)
    torch.mul(t, input, out=out)


class _ClosedFormMish(torch.autograd.Function):
    """Mish and its derivative in closed form: ``t = n / (n + 2)``, ``n = e^x (e^x + 2)``.

    ``mish(x) = x t`` and ``mish'(x) = t + x · 4 e^x (e^x + 1) / (n + 2)²``. Beyond
    ``x = 20``, ``t`` rounds to 1 and the second term to 0; below ``x = -80`` both are
    below 1e-33. ``x`` is clamped to ``[-80, 20]`` before the exponential: below about
    -87, ``e^x`` is a denormal float, and CPU arithmetic on denormals is 15-30x slower.
    """

    @staticmethod
    def forward(ctx, input: torch.Tensor) -> torch.Tensor:
        input = input.contiguous()
        out = torch.empty_like(input)
        derivative = torch.empty_like(input) if ctx.needs_input_grad[0] else None
        chunks = input.view(-1).split(_MISH_CHUNK_NUMEL)
        out_chunks = out.view(-1).split(_MISH_CHUNK_NUMEL)
        derivative_chunks = (
            [None] * len(chunks)
            if derivative is None
            else derivative.view(-1).split(_MISH_CHUNK_NUMEL)
        )
        for chunk, out_chunk, derivative_chunk in zip(
            chunks, out_chunks, derivative_chunks, strict=True
        ):
            _mish_into(chunk, out_chunk, derivative_chunk)
        if derivative is not None:
            ctx.save_for_backward(derivative)
        return out

    @staticmethod
    def backward(ctx, grad_output: torch.Tensor) -> torch.Tensor:
        (derivative,) = ctx.saved_tensors
        return grad_output * derivative


def mish(input: torch.Tensor) -> torch.Tensor:
    """Mish, ``x * tanh(softplus(x))``, in closed form on CPU tensors of 8192 elements or more.

    torch's CPU mish kernel is slow (about 3.5 ns per element forward and as much
    backward on this project's 2-core machine, 2-3x the closed form
    ``x * n / (n + 2)`` with ``n = e^x (e^x + 2)``, which equals
    ``x * tanh(softplus(x))`` within 4e-7 relative); it takes about 40% of a plan
    at the ``1M`` preset. Off CPU, or below 8192 elements (where launching the
    closed form's kernels costs more than the one kernel saves), this is
    :func:`torch.nn.functional.mish`. Gradients are exact for the closed form.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.world_model import mish
        >>> x = torch.linspace(-30, 30, 10001)
        >>> torch.allclose(mish(x), torch.nn.functional.mish(x), rtol=1e-6, atol=1e-7)
        True
    """
    if input.device.type != "cpu" or input.numel() < _MISH_MIN_NUMEL:
        return F.mish(input)
    if torch.is_grad_enabled() and input.requires_grad:
        return _ClosedFormMish.apply(input)
    return _ClosedFormMish.forward(_NoGradContext, input)


class _NoGradContext:
    needs_input_grad = (False,)


class Mish(nn.Mish):
    """:class:`torch.nn.Mish` computed by :func:`mish` (faster planning on CPU).

    Examples:
        >>> import torch
        >>> from torchrl_tawm.world_model import Mish
        >>> with torch.no_grad():
        ...     Mish()(torch.zeros(2))
        tensor([0., 0.])
    """

    def forward(self, input: torch.Tensor) -> torch.Tensor:
        return mish(input)


class SimNorm(SimplicialNormalization):
    """:class:`~torchrl.modules.models.tdmpc2.SimplicialNormalization`, 5-7x faster on CPU.

    Overridden because torch's CPU softmax over a last dimension as short as a
    simplex (8) is not vectorized: on CPU the softmax runs over the simplex
    dimension of a transposed view, which gives the same values within 1e-7.

    Examples:
        >>> import torch
        >>> from torchrl.modules.models.tdmpc2 import SimplicialNormalization
        >>> from torchrl_tawm.world_model import SimNorm
        >>> x = torch.randn(4, 32)
        >>> torch.allclose(SimNorm(8)(x), SimplicialNormalization(8)(x), atol=1e-7)
        True
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.device.type != "cpu" or x.ndim == 0 or x.shape[-1] % self.dim:
            return super().forward(x)  # off CPU, and upstream's error for a bad shape
        shape = x.shape
        groups = x.reshape(*shape[:-1], -1, self.dim).transpose(-1, -2)
        return groups.softmax(dim=-2).transpose(-1, -2).reshape(shape)


def _make_mlp(time_aware: bool, **kwargs) -> nn.Module:
    """Upstream's TD-MPC2 MLP; time-aware networks get :class:`Mish` and :class:`SimNorm`.

    Plain TD-MPC2 (``time_aware=False``) keeps upstream's modules, so that it is
    TorchRL's TD-MPC2 exactly.
    """
    network = _make_tdmpc2_mlp(**kwargs)
    if time_aware:
        for module in list(network.modules()):
            for name, child in module.named_children():
                if type(child) is nn.Mish:
                    setattr(module, name, Mish())
                elif type(child) is SimplicialNormalization:
                    setattr(module, name, SimNorm(child.dim))
    return network


class DtConditioned(nn.Module):
    """Call a network on its inputs with the Δt feature concatenated last.

    The last positional input is Δt (``[*batch, 1]``, seconds); it is encoded
    with :func:`encode_dt` and broadcast to the batch shape of the first input.

    Args:
        network (nn.Module): maps the concatenated features to the output.
        dt_encoding (str, optional): see :func:`encode_dt`. Defaults to ``"raw"``.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.world_model import DtConditioned
        >>> module = DtConditioned(torch.nn.Linear(4 + 2 + 1, 3))
        >>> module(torch.randn(5, 4), torch.randn(5, 2), torch.full((5, 1), 0.05)).shape
        torch.Size([5, 3])
    """

    def __init__(self, network: nn.Module, dt_encoding: str = "raw") -> None:
        super().__init__()
        self.network = network
        self.dt_encoding = _check_choice("dt_encoding", dt_encoding, DT_ENCODINGS)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        *features, dt = inputs
        dt = _broadcast_dt(dt, features[0])
        return self.network(torch.cat([*features, encode_dt(dt, self.dt_encoding)], dim=-1))


class TimeAwareDynamics(nn.Module):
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
        >>> from torchrl_tawm.world_model import TimeAwareDynamics
        >>> dynamics = TimeAwareDynamics(torch.nn.Linear(16 + 2 + 1, 16))
        >>> dynamics(torch.randn(4, 16), torch.randn(4, 2), torch.full((4, 1), 0.01)).shape
        torch.Size([4, 16])
    """

    def __init__(
        self,
        network: nn.Module,
        integrator: str = "euler",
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
        next_latent = self._integrate(self.increment, latent, action, dt, tau=tau)
        if self.state_norm is not None:
            next_latent = self.state_norm(next_latent)
        return next_latent


class TimeAwarePolicyPrior(_TdMpc2PolicyPrior):
    """TD-MPC2's policy prior ``π(z, Δt)``: the Δt feature is concatenated last to the latent.

    Takes the arguments of upstream's ``_TdMpc2PolicyPrior`` plus
    ``dt_encoding``; returns the same five tensors (action, mean, log_std,
    entropy, scaled_entropy).

    Examples:
        >>> import torch
        >>> from torchrl_tawm.world_model import TimeAwarePolicyPrior
        >>> prior = TimeAwarePolicyPrior(torch.nn.Linear(16 + 1, 2 * 3), -10.0, 2.0)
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
        dt = _broadcast_dt(dt, latent)
        return super().forward(torch.cat([latent, encode_dt(dt, self.dt_encoding)], dim=-1))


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
        if not all(isinstance(layer, _FAST_LAYERS) for _, layer in layers):
            logits = super()._q_logits(latent, action, source)
            return logits if index is None else logits[index]
        if index is not None:
            params = params[index]
        x = torch.cat((latent, action), dim=-1)
        batch_shape = x.shape[:-1]
        x = x.reshape(1, -1, x.shape[-1]).expand(
            self.num_q if index is None else len(index), -1, -1
        )
        for name, layer in layers:
            if isinstance(layer, nn.Linear):
                weight = params.get((name, "weight"))
                bias = params.get((name, "bias"), None)
                x = (
                    torch.bmm(x, weight.transpose(1, 2))
                    if bias is None
                    else torch.baddbmm(bias.unsqueeze(1), x, weight.transpose(1, 2))
                )
            elif isinstance(layer, nn.LayerNorm):
                x = F.layer_norm(x, layer.normalized_shape, None, None, layer.eps)
                if layer.elementwise_affine:
                    x = x * params.get((name, "weight")).unsqueeze(1)
                    x = x + params.get((name, "bias")).unsqueeze(1)
            elif isinstance(layer, nn.Mish):
                x = layer(x)
            else:  # nn.Dropout
                x = F.dropout(x, layer.p, training=layer.training)
        return x.reshape(x.shape[0], *batch_shape, x.shape[-1])

    def _inputs(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        values = tuple(tensordict.get(key, None) for key in self.in_keys)
        missing = [key for key, value in zip(self.in_keys, values, strict=True) if value is None]
        if missing:
            raise KeyError(f"Missing TAWM Q ensemble input keys: {missing}")
        latent, action, dt = values
        dt = _broadcast_dt(dt, action, name=str(self.dt_key))
        return latent, torch.cat([action, encode_dt(dt, self.dt_encoding)], dim=-1)


_FAST_LAYERS = (nn.Linear, nn.LayerNorm, nn.Mish, nn.Dropout)


def _next_key(key: NestedKey) -> NestedKey:
    if isinstance(key, tuple):
        return key if key and key[0] == "next" else ("next", *key)
    return ("next", key)


class TAWMWorldModel(WorldModel):
    """TD-MPC2's state-based world model with Δt-conditioned dynamics and reward.

    - ``encoder``: ``observation -> latent`` (not conditioned on Δt), as upstream.
    - ``dynamics``: ``(latent, action, dt) -> ("next", latent)``, a
      :class:`TimeAwareDynamics`: ``z' = z + tau(dt) * d(z, a, dt)`` for Euler.
    - ``reward_head``: ``(latent, action, dt) -> ("next", reward_logits)``.

    With ``time_aware=False`` the three modules are TorchRL's TD-MPC2 ones
    (the dynamics MLP maps ``(z, a)`` to ``z'``, nothing reads ``"dt"``): the
    same architecture, initialization and keys as
    ``torchrl.trainers.algorithms.configs.modules._make_tdmpc2_world_model``.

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
            published code); see :class:`TimeAwareDynamics`.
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
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(f"{name} must be a positive integer, got {value!r}.")
        if simnorm_dim <= 0 or latent_dim % simnorm_dim:
            raise ValueError(
                f"simnorm_dim must be a positive divisor of latent_dim={latent_dim}, "
                f"got {simnorm_dim}."
            )
        if integrator is None:
            integrator = "euler" if time_aware else "none"
        _check_choice("integrator", integrator, tuple(INTEGRATORS))
        _check_choice("dt_encoding", dt_encoding, DT_ENCODINGS)
        _check_choice("simnorm", simnorm, SIMNORM_MODES)
        if not time_aware and integrator != "none":
            raise ValueError(
                f"integrator={integrator!r} needs Δt: use time_aware=True, or "
                "integrator='none' for plain TD-MPC2."
            )

        encoder = TensorDictModule(
            _make_mlp(
                time_aware,
                in_features=observation_dim,
                out_features=latent_dim,
                depth=encoder_depth,
                num_cells=encoder_dim,
                output_activation=SimplicialNormalization(simnorm_dim),
                device=device,
            ),
            in_keys=[observation_key],
            out_keys=[latent_key],
        )
        extra = 1 if time_aware else 0
        normalize_increment = integrator == "none" or simnorm == "increment"
        dynamics_net = _make_mlp(
            time_aware,
            in_features=latent_dim + action_dim + extra,
            out_features=latent_dim,
            depth=2,
            num_cells=mlp_dim,
            output_activation=(
                SimplicialNormalization(simnorm_dim) if normalize_increment else None
            ),
            device=device,
        )
        reward_net = _make_mlp(
            time_aware,
            in_features=latent_dim + action_dim + extra,
            out_features=num_bins,
            depth=2,
            num_cells=mlp_dim,
            device=device,
        )
        with torch.no_grad():
            reward_net[-1].weight.zero_()
        if time_aware:
            dynamics = TensorDictModule(
                TimeAwareDynamics(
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
        >>> from torchrl_tawm.world_model import make_q_ensemble
        >>> make_q_ensemble(16, 2, mlp_dim=32, num_q=2).in_keys
        ['latent', 'action', 'dt']
    """
    if not time_aware:
        return _make_tdmpc2_q_ensemble(
            latent_dim=latent_dim,
            action_dim=action_dim,
            mlp_dim=mlp_dim,
            num_q=num_q,
            num_bins=num_bins,
            vmin=vmin,
            vmax=vmax,
            dropout=dropout,
            q_value_key=q_value_key,
            in_keys=[latent_key, action_key],
            device=device,
        )
    if not 0 <= dropout <= 1:
        raise ValueError(f"dropout must be in [0, 1], got {dropout}.")
    q_networks = [
        _make_mlp(
            True,
            in_features=latent_dim + action_dim + 1,
            out_features=num_bins,
            depth=2,
            num_cells=mlp_dim,
            dropout=dropout,
            device=device,
        )
        for _ in range(num_q)
    ]
    with torch.no_grad():
        for network in q_networks:
            network[-1].weight.zero_()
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
        >>> from torchrl_tawm.world_model import make_policy_prior
        >>> prior = make_policy_prior(16, 2, mlp_dim=32)
        >>> td = TensorDict({"latent": torch.randn(3, 16), "dt": torch.full((3, 1), 0.05)}, [3])
        >>> prior(td)["action"].shape
        torch.Size([3, 2])
    """
    out_keys = list(out_keys)
    if not time_aware:
        return _make_tdmpc2_policy_prior(
            latent_dim=latent_dim,
            action_dim=action_dim,
            mlp_dim=mlp_dim,
            log_std_min=log_std_min,
            log_std_max=log_std_max,
            in_keys=[latent_key],
            out_keys=out_keys,
            device=device,
        )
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
    network = _make_mlp(
        True,
        in_features=latent_dim + 1,
        out_features=2 * action_dim,
        depth=2,
        num_cells=mlp_dim,
        device=device,
    )
    return TensorDictModule(
        TimeAwarePolicyPrior(
            network, log_std_min, log_std_max, device=device, dt_encoding=dt_encoding
        ),
        in_keys=[latent_key, dt_key],
        out_keys=out_keys,
    )
