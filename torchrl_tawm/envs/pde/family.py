"""The PDE tasks as a simulator family (``pde``): what ``adapter="auto"`` and the recipe know of them."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from torchrl.data.utils import DEVICE_TYPING
from torchrl.envs import ActionScaling, EnvBase, TransformedEnv

from torchrl_tawm.adapters import AttributeAdapter, DtAdapter
from torchrl_tawm.envs.pde.base import PDEControlEnv
from torchrl_tawm.envs.pde.factory import make_pde_env
from torchrl_tawm.simulators import SimulatorFamily, register_family

__all__ = ["PDEFamily"]


class PDEFamily(SimulatorFamily):
    """The batched PDE environments (:class:`~torchrl_tawm.envs.PDEControlEnv`), ``pde``.

    - **Recognises** a :class:`~torchrl_tawm.envs.PDEControlEnv`;
    - **adapter**: :class:`~torchrl_tawm.AttributeAdapter` on its per-element ``sample_time``,
      over the environment's ``dt_range``;
    - **factory**: :func:`~torchrl_tawm.envs.make_pde_env` of ``settings["task"]``, batched
      (:attr:`batched`: ``num_envs`` environments in one);
    - **state**: the environment's own ``simulator_state`` (``{"own": ...}``);
    - **clock**: none (the physics runs a fresh span of Δt per decision).

    Examples:
        >>> from torchrl_tawm.simulators import family_named, family_of
        >>> family = family_named("pde")
        >>> env = family.make_env({"task": "wave", "action_limit": 2.0}, seed=0, num_envs=3)
        >>> env.batch_size, type(env.transform).__name__  # the planner's [-1, 1] onto ±2
        (torch.Size([3]), 'ActionScaling')
        >>> family_of(env.base_env) is family, family.adapter(env.base_env).attribute
        (True, 'sample_time')
    """

    name = "pde"
    priority = 5  # above the gym family, whose attribute rule would take sample_time as well
    batched = True

    def recognises(self, env: EnvBase) -> bool:
        return isinstance(env, PDEControlEnv)

    def adapter(self, env: EnvBase) -> DtAdapter:
        return AttributeAdapter("sample_time")

    def _make_env(
        self, settings: Mapping[str, Any], seed: int | None, device: DEVICE_TYPING | None, n: int
    ) -> EnvBase:
        """:func:`~torchrl_tawm.envs.make_pde_env` of ``settings["task"]``, ``num_envs`` in one batch.

        ``settings["action_limit"]`` (default 1, control-gym's) bounds the actions; another
        value than 1 maps the planner's [-1, 1] onto it (:class:`~torchrl.envs.ActionScaling`).
        """
        limit = float(settings.get("action_limit", 1.0))
        if not limit > 0:
            raise ValueError(f"env.action_limit must be positive, got {limit}.")
        env = make_pde_env(
            settings["task"],
            num_envs=n,
            device="cpu" if device is None else device,
            seed=seed,
            action_limit=limit,
        )
        if limit != 1.0:  # the planner acts in [-1, 1]: map it onto [-limit, limit]
            env = TransformedEnv(env, ActionScaling())
        return env


register_family(PDEFamily())
