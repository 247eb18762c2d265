"""The layers of the time-aware networks and their CPU kernels.

- :func:`encode_dt` and :class:`DtConditioned`: how Δt enters a network (one
  more input feature, concatenated last);
- :func:`mish` / :class:`Mish` and :class:`SimNorm`: TD-MPC2's activation and
  simplicial normalization, computed faster on CPU than torch's kernels;
- :func:`tdmpc2_mlp`: TD-MPC2's MLP (LayerNorm + Mish hidden layers, dropout
  after the first, truncated-normal init), the same networks as TorchRL's
  TD-MPC2 builders, without their Hydra dependency;
- :func:`stacked_mlp`: an ensemble of such MLPs run as batched matrix products
  (the Q ensemble's forward).

This module imports only :mod:`torchrl_tawm.dt` of the package.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn as nn
import torch.nn.functional as F
from tensordict import TensorDictBase
from torchrl.modules import MLP
from torchrl.modules.models.tdmpc2 import SimplicialNormalization

from torchrl_tawm.dt import is_vmapped, log_time

__all__ = [
    "DT_ENCODINGS",
    "DtConditioned",
    "Mish",
    "SimNorm",
    "concat_dt",
    "encode_dt",
    "mish",
    "stacked_mlp",
    "tdmpc2_mlp",
]

#: How Δt enters the networks: seconds (the published code), ``log10`` seconds, or
#: ``"tau"``, the log-time map :func:`~torchrl_tawm.log_time`.
DT_ENCODINGS = ("raw", "log10", "tau")


def _check_choice(name: str, value: str, valid: Sequence[str]) -> str:
    if value not in valid:
        raise ValueError(f"Unknown {name} {value!r}; expected one of {sorted(valid)}.")
    return value


def encode_dt(dt: torch.Tensor, encoding: str = "raw") -> torch.Tensor:
    """The network feature of a time step.

    Args:
        dt (torch.Tensor): time steps in seconds.
        encoding (str, optional): ``"raw"`` (seconds), ``"log10"`` or ``"tau"``
            (:func:`~torchrl_tawm.log_time`). Defaults to ``"raw"``.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.layers import encode_dt
        >>> encode_dt(torch.tensor([[0.01]]), "log10")
        tensor([[-2.]])
    """
    if encoding == "raw":
        return dt
    if encoding == "log10":
        return torch.log10(dt)
    if encoding == "tau":
        return log_time(dt)
    raise ValueError(f"Unknown dt_encoding {encoding!r}; expected one of {sorted(DT_ENCODINGS)}.")


def _broadcast_dt(dt: torch.Tensor, reference: torch.Tensor, name: str = "dt") -> torch.Tensor:
    """Expand ``dt`` (``[*batch, 1]``) to the batch shape of ``reference`` (``[*batch, n]``)."""
    if dt.ndim == 0 or dt.shape[-1] != 1:
        raise ValueError(
            f"{name} must have a trailing singleton dimension ([*batch, 1]), got shape "
            f"{tuple(dt.shape)}."
        )
    if dt.dtype != reference.dtype:
        if not dt.is_floating_point():
            raise TypeError(
                f"{name} must hold floating-point seconds, got {dt.dtype}; cast it first."
            )
        dt = dt.to(reference.dtype)  # a float64 Δt meets float32 networks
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


def _closed_form_mish(
    input: torch.Tensor, with_derivative: bool
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Closed-form Mish of ``input`` (and its derivative), chunk by chunk (see below)."""
    input = input.contiguous()
    out = torch.empty_like(input)
    derivative = torch.empty_like(input) if with_derivative else None
    chunks = input.view(-1).split(_MISH_CHUNK_NUMEL)
    out_chunks = out.view(-1).split(_MISH_CHUNK_NUMEL)
    derivative_chunks = (
        [None] * len(chunks) if derivative is None else derivative.view(-1).split(_MISH_CHUNK_NUMEL)
    )
    for chunk, out_chunk, derivative_chunk in zip(
        chunks, out_chunks, derivative_chunks, strict=True
    ):
        _mish_into(chunk, out_chunk, derivative_chunk)
    return out, derivative


class _ClosedFormMish(torch.autograd.Function):
    """Mish and its derivative in closed form: ``t = n / (n + 2)``, ``n = e^x (e^x + 2)``.

    ``mish(x) = x t`` and ``mish'(x) = t + x · 4 e^x (e^x + 1) / (n + 2)²``. Beyond
    ``x = 20``, ``t`` rounds to 1 and the second term to 0; below ``x = -80`` both are
    below 1e-33. ``x`` is clamped to ``[-80, 20]`` before the exponential: below about
    -87, ``e^x`` is a denormal float, and CPU arithmetic on denormals is 15-30x slower.
    Returns ``(mish(x), mish'(x))``, the derivative not differentiable.
    """

    @staticmethod
    def forward(input: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return _closed_form_mish(input, with_derivative=True)

    @staticmethod
    def setup_context(ctx, inputs, output) -> None:
        derivative = output[1]
        ctx.mark_non_differentiable(derivative)
        ctx.save_for_backward(derivative)

    @staticmethod
    def backward(ctx, grad_output: torch.Tensor, grad_derivative: torch.Tensor) -> torch.Tensor:
        (derivative,) = ctx.saved_tensors
        return grad_output * derivative

    @staticmethod
    def vmap(info, in_dims, input):
        # elementwise: a stacked input (StackedTAWM's seeds) is one tensor to the kernel
        return _ClosedFormMish.apply(input), (in_dims[0], in_dims[0])


def mish(input: torch.Tensor) -> torch.Tensor:
    """Mish, ``x * tanh(softplus(x))``, in closed form on CPU tensors of 8192 elements or more.

    torch's CPU mish kernel is 2-3x slower than the closed form
    ``x * n / (n + 2)`` with ``n = e^x (e^x + 2)``, which equals
    ``x * tanh(softplus(x))`` within 4e-7 relative (docs/model.md, "Speed").
    Off CPU, or below 8192 elements (where launching the
    closed form's kernels costs more than the one kernel saves), this is
    :func:`torch.nn.functional.mish`. Gradients are exact for the closed form. Under
    :func:`torch.vmap` (the stacked seeds) the closed form runs on the whole stack.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.layers import mish
        >>> x = torch.linspace(-30, 30, 10001)
        >>> torch.allclose(mish(x), torch.nn.functional.mish(x), rtol=1e-6, atol=1e-7)
        True
    """
    if input.device.type != "cpu" or input.numel() < _MISH_MIN_NUMEL:
        return F.mish(input)
    if is_vmapped(input) or (torch.is_grad_enabled() and input.requires_grad):
        return _ClosedFormMish.apply(input)[0]
    return _closed_form_mish(input, with_derivative=False)[0]


class Mish(nn.Mish):
    """:class:`torch.nn.Mish` computed by :func:`mish` (faster planning on CPU).

    Examples:
        >>> import torch
        >>> from torchrl_tawm.layers import Mish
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
        >>> from torchrl_tawm.layers import SimNorm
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


def tdmpc2_mlp(
    *,
    in_features: int,
    out_features: int,
    depth: int,
    num_cells: int,
    output_activation: nn.Module | None = None,
    dropout: float = 0.0,
    activation_class: type[nn.Module] = nn.Mish,
    device: torch.device | str | None = None,
) -> MLP:
    """TD-MPC2's MLP, as TorchRL's TD-MPC2 builds it.

    ``depth`` hidden layers of ``num_cells`` units, each Linear -> LayerNorm ->
    Mish, with dropout after the first hidden layer only, then a Linear output
    and, if ``output_activation`` is given, LayerNorm and that activation. Linear
    weights are drawn from a truncated normal (std 0.02), biases are zero: the
    same modules, in the same order, with the same random draws as
    ``torchrl.trainers.algorithms.configs.modules._make_tdmpc2_mlp``.

    The time-aware networks pass ``activation_class=Mish`` and a :class:`SimNorm`
    output (the same functions, computed faster on CPU); the plain TD-MPC2
    baseline keeps torch's :class:`~torch.nn.Mish` and TorchRL's
    :class:`~torchrl.modules.models.tdmpc2.SimplicialNormalization`.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.layers import tdmpc2_mlp
        >>> net = tdmpc2_mlp(in_features=5, out_features=3, depth=2, num_cells=16)
        >>> net(torch.randn(4, 5)).shape
        torch.Size([4, 3])
    """
    network = MLP(
        in_features=in_features,
        out_features=out_features,
        depth=depth,
        num_cells=num_cells,
        activation_class=activation_class,
        activation_kwargs={"inplace": False},
        norm_class=nn.LayerNorm,
        norm_kwargs=[{"normalized_shape": num_cells} for _ in range(depth)],
        dropout=dropout or None,
        activate_last_layer=False,
        device=device,
    )
    if dropout:  # MLP puts dropout after every hidden layer; TD-MPC2 after the first only
        for module in [m for m in network.children() if isinstance(m, nn.Dropout)][1:]:
            module.p = 0.0
    if output_activation is not None:
        network.append(nn.LayerNorm(out_features, device=device))
        network.append(output_activation if device is None else output_activation.to(device=device))
    for module in network.modules():
        if isinstance(module, nn.Linear):
            nn.init.trunc_normal_(module.weight, std=0.02)
            if module.bias is not None:
                nn.init.zeros_(module.bias)
    return network


def concat_dt(
    features: Sequence[torch.Tensor], dt: torch.Tensor, encoding: str = "raw", name: str = "dt"
) -> torch.Tensor:
    """``features`` concatenated with the Δt feature last: how every TAWM head reads Δt.

    ``dt`` (``[*batch, 1]``, seconds) is checked, cast and broadcast to the batch shape of the
    first feature, then encoded with :func:`encode_dt`.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.layers import concat_dt
        >>> concat_dt([torch.zeros(2, 3)], torch.tensor([[0.01]]), "log10")
        tensor([[ 0.,  0.,  0., -2.],
                [ 0.,  0.,  0., -2.]])
    """
    dt = _broadcast_dt(dt, features[0], name=name)
    return torch.cat([*features, encode_dt(dt, encoding)], dim=-1)


class DtConditioned(nn.Module):
    """Call a network on its inputs with the Δt feature concatenated last.

    The last positional input is Δt (``[*batch, 1]``, seconds); it is encoded
    with :func:`encode_dt` and broadcast to the batch shape of the first input.

    Args:
        network (nn.Module): maps the concatenated features to the output.
        dt_encoding (str, optional): see :func:`encode_dt`. Defaults to ``"raw"``.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.layers import DtConditioned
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
        return self.network(concat_dt(features, dt, self.dt_encoding))


#: the layers :func:`stacked_mlp` runs; an ensemble with any other falls back to vmap
STACKED_LAYERS = (nn.Linear, nn.LayerNorm, nn.Mish, nn.Dropout)


def stacked_mlp(
    params: TensorDictBase, layers: Sequence[tuple[str, nn.Module]], x: torch.Tensor
) -> torch.Tensor:
    """Run ``n`` MLPs of the same shape on the same input as batched matrix products.

    Args:
        params (TensorDictBase): the stacked parameters, batch size ``[n]``, keyed
            ``(layer name, "weight" | "bias")`` as :meth:`TensorDict.from_modules` gives them.
        layers (sequence of (name, module)): the template network's children, each one of
            :data:`STACKED_LAYERS` (dropout uses the template's ``p`` and training flag).
        x (torch.Tensor): the input, ``[n, batch, features]`` (expanded, not copied).

    Returns:
        ``[n, batch, out_features]``. ``vmap`` with ``to_module`` gives the same
        values, at a cost of milliseconds per call at the small sizes of the
        ``cpu`` preset.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torch import nn
        >>> from torchrl_tawm.layers import stacked_mlp
        >>> nets = [nn.Sequential(nn.Linear(3, 8), nn.Mish(), nn.Linear(8, 1)) for _ in range(2)]
        >>> params = TensorDict.from_modules(*nets, as_module=False)
        >>> x = torch.randn(5, 3)
        >>> out = stacked_mlp(params, list(nets[0].named_children()), x.expand(2, 5, 3))
        >>> out.shape, torch.allclose(out[1], nets[1](x), atol=1e-6)
        (torch.Size([2, 5, 1]), True)
    """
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
    return x
