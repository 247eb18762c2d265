"""The PDE tasks by name (:func:`make_pde_env`) and the paper's episode lengths on them."""

from __future__ import annotations

import math

import torch

from torchrl_tawm.envs.pde.allen_cahn import AllenCahnEnv
from torchrl_tawm.envs.pde.base import PDEControlEnv
from torchrl_tawm.envs.pde.burgers import BurgersEnv
from torchrl_tawm.envs.pde.wave import WaveEnv

__all__ = ["PDE_TASKS", "make_pde_env", "episode_steps"]


def episode_steps(
    dt: float, episode_time: float = 10.0, min_steps: int = 100, max_steps: int = 500
) -> int:
    """The episode length (in decisions) TAWM used on the PDE tasks: ``clip(int(T / Δt), lo, hi)``.

    Args:
        dt (float): the sample time in seconds.
        episode_time (float, optional): the physical duration ``T``. Defaults to 10 s.
        min_steps (int, optional): the lower clip. Defaults to 100.
        max_steps (int, optional): the upper clip. Defaults to 500.

    Examples:
        >>> from torchrl_tawm.envs import episode_steps
        >>> episode_steps(0.01), episode_steps(0.05), episode_steps(0.5)
        (500, 200, 100)
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a finite positive number of seconds, got {dt}.")
    return int(min(max(int(episode_time / dt), min_steps), max_steps))


#: Task names accepted by :func:`make_pde_env` and the classes they build.
PDE_TASKS: dict[str, type[PDEControlEnv]] = {
    "burgers": BurgersEnv,
    "allen_cahn": AllenCahnEnv,
    "wave": WaveEnv,
}

# recipe-level fields of ``examples/config/env/pde-*.yaml`` that are not env arguments
_RECIPE_FIELDS = (
    "name",
    "kind",
    "task",
    "dt_min",
    "dt_max",
    "eval_dts",
    "episode_time",
    "episode_min_steps",
    "episode_max_steps",
    "num_envs",
)


def make_pde_env(
    task: str,
    num_envs: int = 1,
    device: torch.device | str = "cpu",
    *,
    default_dt: float | None = None,
    **kwargs,
) -> PDEControlEnv:
    """Build a batched PDE control environment by task name.

    Args:
        task (str): ``"burgers"``, ``"allen_cahn"`` (or ``"allen-cahn"``) or ``"wave"``;
            a ``"pde-"`` prefix is accepted.
        num_envs (int, optional): the batch size. Defaults to 1.
        device (torch.device or str, optional): defaults to ``"cpu"``.

    Keyword Args:
        default_dt (float, optional): the initial sample time of every element
            (the ``sample_time`` argument). Defaults to the task's default.
        **kwargs: passed to the environment's constructor. The recipe-only fields of the
            ``env=pde-*`` configs (``name``, ``kind``, ``dt_min``, ``dt_max``, ``eval_dts``,
            ``episode_time``, ``episode_min_steps``, ``episode_max_steps``) are accepted and
            ignored, except that ``dt_min``/``dt_max`` must lie within the environment's
            ``dt_range``.

    Examples:
        >>> from torchrl_tawm.envs import make_pde_env
        >>> env = make_pde_env("pde-wave", num_envs=8)
        >>> env.batch_size, float(env.sample_time[0])
        (torch.Size([8]), 0.1)
    """
    key = task.lower().removeprefix("pde-").replace("-", "_")
    if key not in PDE_TASKS:
        raise ValueError(f"Unknown PDE task {task!r}; expected one of {sorted(PDE_TASKS)}.")
    recipe = {k: kwargs.pop(k) for k in _RECIPE_FIELDS if k in kwargs}
    if default_dt is not None:
        kwargs["sample_time"] = default_dt
    env = PDE_TASKS[key](batch_size=num_envs, device=device, **kwargs)
    for field in ("dt_min", "dt_max"):
        value = recipe.get(field)
        if value is not None:
            env._check_dt_values(torch.tensor([float(value)], dtype=torch.float64))
    return env
