"""The private names of TorchRL, tensordict and PyTorch that the package and its recipe use.

Every use of an upstream name that starts with an underscore goes through this module, so that
a release that renames or changes one breaks here and nowhere else; ``tests/test_upstream.py``
pins each against the installed versions (``torchrl>=0.15,<0.16``). Each entry says why no
public name does the job. The simulators' own internals (dm_control, Meta-World, Gymnasium)
stay in the one env module that adapts each.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import torch.nn as nn
from tensordict import NestedKey, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch.nn.modules import module as _torch_module
from torchrl.envs import EnvBase, SerialEnv, Transform
from torchrl.modules.models.tdmpc2 import _TdMpc2PolicyPrior
from torchrl.objectives.tdmpc2 import _tdmpc2_next_key

__all__ = [
    "TdMpc2PolicyPrior",
    "base_step",
    "collector_carrier",
    "extend_ray_store_timeout",
    "forward_hooked",
    "next_key",
    "plain_module",
    "plain_sequence",
    "post_step_hooks",
    "q_templates",
    "ray_worker_priority",
    "serial_workers",
    "trajectory_pool",
    "transform_step",
    "wrapped_env",
]

#: TD-MPC2's policy prior: the class ``make_tdmpc2`` builds; TorchRL exports no public name.
TdMpc2PolicyPrior = _TdMpc2PolicyPrior


def next_key(key: NestedKey) -> NestedKey:
    """The ``("next", ...)`` counterpart of ``key``, as TorchRL's TD-MPC2 loss and planner name it.

    Upstream keeps the convention in a private function (one copy in the loss, one in the
    planner); using it keeps our keys what theirs are.

    Examples:
        >>> next_key("reward_logits"), next_key(("next", "latent"))
        (('next', 'reward_logits'), ('next', 'latent'))
    """
    return _tdmpc2_next_key(key)


def base_step(env: EnvBase, tensordict: TensorDictBase) -> TensorDictBase:
    """One more simulator step of ``env``, its done entries completed, without ``env.step``'s hooks.

    An adapter that splits a decision into several simulator steps runs them inside one
    ``env.step``; ``EnvBase._step`` and ``_complete_done`` are what ``step`` itself calls.
    """
    out = env._step(tensordict)
    env._complete_done(env.full_done_spec, out)
    return out


def transform_step(
    transform: Transform, tensordict_in: TensorDictBase, next_tensordict: TensorDictBase
) -> TensorDictBase:
    """``transform``'s processing of a step's output, as ``TransformedEnv._step`` calls it.

    A transform that runs a second base step within one decision (latency's second phase) passes
    its output through the transforms before it; ``Transform._step`` is what the env calls.
    """
    return transform._step(tensordict_in, next_tensordict)


def plain_module(part: nn.Module) -> bool:
    """Whether calling ``part.module`` on the in_keys' tensors is what the TensorDictModule does.

    TensorDictModule keeps its keyword inputs in ``_kwargs``; no public attribute says so.
    """
    return (
        type(part) is TensorDictModule
        and part._kwargs is None
        and part.method is None
        and not part.method_kwargs
        and part.inplace is True
        and list(part.out_keys) == list(part.out_keys_source)
        and "_" not in part.out_keys
    )


def plain_sequence(module: nn.Module) -> tuple[TensorDictModule, ...] | None:
    """The parts of a TensorDictSequential that runs them in order and keeps every output, or None.

    ``_select_before_return`` (set by ``selected_out_keys``) has no public reader.
    """
    if type(module) is not TensorDictSequential or (
        module.partial_tolerant or module._select_before_return or module.inplace is False
    ):
        return None
    children = module.module
    return tuple(children.values() if isinstance(children, nn.ModuleDict) else children)


def forward_hooked(modules: Iterable[nn.Module]) -> bool:
    """Whether a forward (pre-)hook, global or on one of ``modules``, would run on their call.

    PyTorch keeps the hooks in private dicts: calling ``module.module`` directly must not skip them.
    """
    if getattr(_torch_module, "_global_forward_hooks", None) or getattr(
        _torch_module, "_global_forward_pre_hooks", None
    ):
        return True
    return any(m._forward_hooks or m._forward_pre_hooks for m in modules)


def q_templates(q_ensemble: nn.Module) -> list[nn.Module]:
    """The Q ensemble's functional templates: not submodules, so ``modules()`` does not reach them."""
    found = []
    for name in ("_q_template", "_target_q_template"):
        template = getattr(q_ensemble, name, None)
        if isinstance(template, nn.Module):
            found.append(template)
    return found


def serial_workers(env: SerialEnv) -> list[EnvBase]:
    """A started SerialEnv's worker environments (it exposes no public list of them)."""
    return list(env._envs)


def post_step_hooks(trainer: Any) -> list[Any]:
    """The operations a TorchRL ``Trainer`` runs after each collected batch (``post_steps``).

    As registered, unwrapped from the trainer's timing wrapper. ``register_op`` adds to them and
    nothing reads them back; the recipe retunes the weight update interval of the one the
    trainer registered itself.
    """
    return [getattr(op, "__wrapped__", op) for op, _ in trainer._post_steps_ops]


def collector_carrier(collector: Any, carrier: TensorDictBase | None = None) -> TensorDictBase:
    """The tensordict a collector's next step starts from; with ``carrier``, replace it first.

    TorchRL's collectors keep it between batches (``_carrier``) and rebuild it by a reset on
    ``load_state_dict``; a resume that continues the episodes in progress puts the saved one back.
    """
    if carrier is not None:
        collector._carrier = carrier
    return collector._carrier


def trajectory_pool(collector: Any) -> Any:
    """The collector's trajectory-id counter, whose state a resumed worker continues."""
    return collector._traj_pool


def wrapped_env(env: EnvBase) -> Any:
    """The library environment a TorchRL wrapper (``GymEnv``, ``DMControlEnv``) holds as ``_env``."""
    return env._env


def ray_worker_priority() -> dict[str, Any]:
    """The ``ray.init`` keywords of a local Ray whose workers keep its starter's CPU priority.

    Ray lowers its workers' priority (niceness 15) unless told otherwise, and ``ray.init`` takes
    ``worker_niceness`` only in its private ``_system_config``. A synchronous collector's learner
    waits on its workers, so on a loaded machine the lower priority only slows the run: a
    200-step ``collector=ray`` run beside a two-core study took 314 s at Ray's default and 39 s
    at the starter's priority.
    """
    return {"_system_config": {"worker_niceness": 0}}


def extend_ray_store_timeout(seconds: float) -> None:
    """Let TorchRL's Ray weight sync wait at least ``seconds`` for its TCPStore (no-op without Ray).

    The wait is a module constant of ``torchrl.weight_update._ray`` (60 s), not an argument; on a
    loaded machine a worker's first batch can take longer and the run dies with DistStoreError.
    """
    try:
        from datetime import timedelta

        import torchrl.weight_update._ray as ray_sync
    except ImportError:  # no Ray: collector=ray refuses to start with its own message
        return
    ray_sync._DIST_TIMEOUT = max(ray_sync._DIST_TIMEOUT, timedelta(seconds=seconds))
