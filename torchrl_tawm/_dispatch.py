"""Calling TensorDict modules on tensors: the dispatch the planner and the loss share.

The networks of the ``cpu`` preset are so small that building a TensorDict and
dispatching through it costs about as much as the networks themselves (about
12% of a plan). :func:`call_module` calls a plain
:class:`~tensordict.nn.TensorDictModule` (or a sequence of them) on the tensors
directly and falls back to a TensorDict for anything else;
:func:`call_world_model` does the same for a world model's ``step`` and
``encode``. Private to the package: the planner and the loss are its callers.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import torch
import torch.nn as nn
from tensordict import NestedKey, TensorDict, TensorDictBase, unravel_key
from tensordict.nn import TensorDictModule
from torchrl.modules import WorldModel

from torchrl_tawm._upstream import forward_hooked, plain_module, plain_sequence


def missing_dt_error(key: NestedKey, owner: str) -> KeyError:
    """The error for a tensordict without the time step."""
    return KeyError(
        f"{owner} needs the time step under the key {key!r} (float32, shape [*batch, 1], "
        "seconds), but the tensordict has none. Add VariableDtTransform to the "
        "environment (it writes 'dt' at reset and step), or write the key yourself."
    )


def with_dt(
    entries: list[tuple[NestedKey, torch.Tensor]],
    key: NestedKey,
    dt: torch.Tensor,
    reference: torch.Tensor,
) -> list[tuple[NestedKey, torch.Tensor]]:
    """``entries`` with ``(key, dt)`` appended, Δt expanded to the batch shape of ``reference``.

    How the planner and the loss give a module the Δt of its call.

    Examples:
        >>> import torch
        >>> from torchrl_tawm._dispatch import with_dt
        >>> [(k, v.shape) for k, v in with_dt([], "dt", torch.tensor([[0.05]]), torch.ones(4, 3))]
        [('dt', torch.Size([4, 1]))]
    """
    entries.append((key, dt.expand(*reference.shape[:-1], 1)))
    return entries


class _Outputs(dict):
    """Tensors by unravelled key, read with ``.get(key)`` as a TensorDict's."""

    def get(self, key: NestedKey, default: torch.Tensor | None = None) -> torch.Tensor | None:
        return dict.get(self, unravel_key(key), default)


def _plain_parts(module: nn.Module) -> tuple[TensorDictModule, ...] | None:
    """The TensorDictModules of ``module`` when calling them on tensors is what its forward does."""
    parts = (module,) if type(module) is TensorDictModule else plain_sequence(module)
    if parts is None or not all(plain_module(part) for part in parts):
        return None
    return parts


def make_tensordict(
    entries: Sequence[tuple[NestedKey, torch.Tensor]],
    batch_size: Sequence[int],
    device: torch.device | str | None = None,
) -> TensorDict:
    """A TensorDict holding ``entries``, ``(key, tensor)`` pairs.

    Examples:
        >>> import torch
        >>> from torchrl_tawm._dispatch import make_tensordict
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
        >>> from torchrl_tawm._dispatch import call_module
        >>> linear = TensorDictModule(torch.nn.Linear(3, 2), in_keys=["x"], out_keys=[("next", "y")])
        >>> call_module(linear, [("x", torch.ones(4, 3))], [4]).get(("next", "y")).shape
        torch.Size([4, 2])
    """
    parts = _plain_parts(module)
    if parts is None or forward_hooked((module, *parts)):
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
