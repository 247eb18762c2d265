"""The PDE tasks by name (:func:`make_pde_env`) and the paper's episode lengths on them."""

from __future__ import annotations

import inspect

import torch

from torchrl_tawm import dt as _dt
from torchrl_tawm.envs.pde.allen_cahn import AllenCahnEnv
from torchrl_tawm.envs.pde.base import PDEControlEnv
from torchrl_tawm.envs.pde.burgers import BurgersEnv
from torchrl_tawm.envs.pde.wave import WaveEnv

__all__ = [
    "PDE_TASKS",
    "PDE_EPISODE_TIME",
    "PDE_EPISODE_MIN_STEPS",
    "PDE_EPISODE_MAX_STEPS",
    "make_pde_env",
    "episode_steps",
]

#: Task names accepted by :func:`make_pde_env` and the classes they build.
PDE_TASKS: dict[str, type[PDEControlEnv]] = {
    "burgers": BurgersEnv,
    "allen_cahn": AllenCahnEnv,
    "wave": WaveEnv,
}

#: The physical duration of a TAWM PDE episode, in seconds.
PDE_EPISODE_TIME: float = 10.0
#: The fewest decisions of a TAWM PDE episode (it lasts longer than 10 s above Δt = 0.1 s).
PDE_EPISODE_MIN_STEPS: int = 100
#: The most decisions of a TAWM PDE episode (it lasts less than 10 s below Δt = 0.02 s).
PDE_EPISODE_MAX_STEPS: int = 500


def episode_steps(
    dt: float,
    episode_time: float = PDE_EPISODE_TIME,
    min_steps: int = PDE_EPISODE_MIN_STEPS,
    max_steps: int = PDE_EPISODE_MAX_STEPS,
) -> int:
    """The episode length (in decisions) TAWM used on the PDE tasks: ``clip(ceil(T / Δt), lo, hi)``.

    It is :func:`torchrl_tawm.dt.episode_steps` with the PDE defaults, the count at which
    ``VariableDtTransform(sampler, max_time=episode_time, min_steps=min_steps,
    max_steps=max_steps)`` truncates: a Δt that divides ``T`` (within
    :data:`~torchrl_tawm.dt.DT_RTOL`, so float32 values too) gives ``T / Δt`` decisions and
    any other one rounds up, e.g. 334 at Δt = 0.03 s.

    Args:
        dt (float): the sample time in seconds.
        episode_time (float, optional): the physical duration ``T``. Defaults to
            :data:`PDE_EPISODE_TIME` (10 s).
        min_steps (int, optional): the lower clip. Defaults to :data:`PDE_EPISODE_MIN_STEPS` (100).
        max_steps (int, optional): the upper clip. Defaults to :data:`PDE_EPISODE_MAX_STEPS` (500).

    Raises:
        ValueError: if ``dt`` is not a finite positive number.

    Examples:
        >>> from torchrl_tawm.envs import episode_steps
        >>> episode_steps(0.01), episode_steps(0.05), episode_steps(0.03), episode_steps(0.5)
        (500, 200, 334, 100)
    """
    return _dt.episode_steps(dt, episode_time, min_steps, max_steps)


def _constructor_arguments(cls: type[PDEControlEnv]) -> set[str]:
    """The keyword arguments ``cls(...)`` accepts, along its ``__init__`` chain."""
    names: set[str] = set()
    for klass in cls.__mro__[: cls.__mro__.index(PDEControlEnv) + 1]:
        init = klass.__dict__.get("__init__")
        if init is not None:
            names.update(
                name
                for name, param in inspect.signature(init).parameters.items()
                if name != "self"
                and param.kind in (param.POSITIONAL_OR_KEYWORD, param.KEYWORD_ONLY)
            )
    return names


def make_pde_env(
    task: str,
    num_envs: int = 1,
    device: torch.device | str = "cpu",
    *,
    seed: int | None = None,
    default_dt: float | None = None,
    **physics,
) -> PDEControlEnv:
    """Build a batched PDE control environment by task name.

    The environment is the bare simulator: no Δt transform, no episode limit (see
    :mod:`torchrl_tawm.envs` for the contract). Wrap it with
    :class:`~torchrl_tawm.VariableDtTransform`, whose ``adapter="auto"`` sets its
    :attr:`~PDEControlEnv.sample_time`, and give the transform the paper's episode limit.

    Args:
        task (str): ``"burgers"``, ``"allen_cahn"`` (or ``"allen-cahn"``) or ``"wave"``;
            a ``"pde-"`` prefix is accepted.
        num_envs (int, optional): the batch size. Defaults to 1.
        device (torch.device or str, optional): defaults to ``"cpu"``.

    Keyword Args:
        seed (int, optional): seeds the environment's generator (initial states, sensor
            and process noise), as ``env.set_seed(seed)`` does. Defaults to ``None``
            (fresh entropy).
        default_dt (float, optional): the initial sample time of every element
            (the ``sample_time`` argument). Defaults to the task's default.
        **physics: passed to the environment's constructor (``integration_time``,
            ``physics_dtype``, ``sensor_noise``, ``dt_range``, ...; see the task's class).

    Raises:
        ValueError: for an unknown task.
        TypeError: for an argument the task's environment does not take.

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from torchrl_tawm import LogUniformDt, VariableDtTransform
        >>> from torchrl_tawm.envs import (
        ...     PDE_EPISODE_MAX_STEPS, PDE_EPISODE_MIN_STEPS, PDE_EPISODE_TIME, make_pde_env
        ... )
        >>> base = make_pde_env("pde-wave", num_envs=8, seed=0)
        >>> base.batch_size, float(base.sample_time[0])
        (torch.Size([8]), 0.1)
        >>> env = TransformedEnv(
        ...     base,
        ...     VariableDtTransform(
        ...         LogUniformDt(0.01, 1.0),
        ...         max_time=PDE_EPISODE_TIME,
        ...         min_steps=PDE_EPISODE_MIN_STEPS,
        ...         max_steps=PDE_EPISODE_MAX_STEPS,
        ...     ),
        ... )
        >>> env.rollout(3)["next", "dt"].shape
        torch.Size([8, 3, 1])
    """
    key = task.lower().removeprefix("pde-").replace("-", "_")
    if key not in PDE_TASKS:
        raise ValueError(f"Unknown PDE task {task!r}; expected one of {sorted(PDE_TASKS)}.")
    cls = PDE_TASKS[key]
    allowed = _constructor_arguments(cls) - {"batch_size", "device", "seed"}
    unknown = sorted(set(physics) - allowed)
    if unknown:
        raise TypeError(
            f"make_pde_env({task!r}) got {', '.join(map(repr, unknown))}, which "
            f"{cls.__name__} does not take. Its arguments are: {', '.join(sorted(allowed))}. "
            "A Δt range belongs to the sampler of VariableDtTransform, and an episode limit "
            "to VariableDtTransform(max_time=..., min_steps=..., max_steps=...)."
        )
    if default_dt is not None:
        physics["sample_time"] = default_dt
    return cls(batch_size=num_envs, device=device, seed=seed, **physics)
