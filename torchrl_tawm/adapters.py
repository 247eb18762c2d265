"""How a time step Δt reaches a simulator, and the simulator families ``adapter="auto"`` reads.

An adapter binds to the base environment of a
:class:`~torchrl_tawm.VariableDtTransform` and makes one decision of that
environment span Δt seconds of simulated time. Three ship with the package:

- :class:`AttributeAdapter`: sets an attribute of the simulator, e.g.
  Gymnasium Pendulum's ``dt`` or a PDE environment's ``sample_time``;
- :class:`MuJoCoTimestepAdapter`: sets ``model.opt.timestep`` to ``Δt / frame_skip``;
- :class:`MuJoCoSubstepAdapter`: steps the environment ``floor(Δt / (frame_skip·h))``
  times at its stable timestep ``h`` and once more at the remainder, so the
  interval is exactly Δt while integration stays stable.

To drive another simulator, subclass :class:`DtAdapter` and implement
:meth:`~DtAdapter.bind`, :meth:`~DtAdapter.apply` and the ``low``/``high``
range, and pass an instance as ``VariableDtTransform(sampler, adapter=...)``.

Simulator families
------------------
What the package knows of one kind of simulator is a :class:`SimulatorFamily`: its
``name``, how to recognise one of its environments
(:meth:`~SimulatorFamily.recognises`), the adapter that applies Δt to it
(:meth:`~SimulatorFamily.adapter`), the factory that builds one from settings
(:meth:`~SimulatorFamily.make_env`, what the recipe's ``env.kind`` names), what a checkpoint
keeps of it (:meth:`~SimulatorFamily.simulator_state` /
:meth:`~SimulatorFamily.load_simulator_state`) and its simulated clock
(:meth:`~SimulatorFamily.simulated_time`). One registry holds them: :func:`register_family`,
:func:`unregister_family`, :func:`families`, :func:`family_of` (the family of an environment,
whose adapter ``adapter="auto"`` takes; the recipe's resume asks it for the state) and
:func:`family_named` (the family the recipe's ``env.kind`` names, whose factory builds the
environment).

The package's families, highest :attr:`~SimulatorFamily.priority` first: ``metaworld``
(:mod:`torchrl_tawm.envs.metaworld`), ``dmc`` (:mod:`torchrl_tawm.envs.dmc`), ``gym-mujoco``
(Gymnasium's MuJoCo environments), ``pde`` (:mod:`torchrl_tawm.envs.pde`) and ``gym``
(Gymnasium's classic control); the two Gymnasium ones live in :mod:`torchrl_tawm.envs.gym`. Each
registers itself when its module is imported: the package imports the Gymnasium and PDE ones,
and the registry imports the module of an extra's family (Meta-World, DeepMind Control) when it
meets one of its simulators or is asked for it by name. A new family is one module that
subclasses :class:`SimulatorFamily` and calls :func:`register_family`.

Examples:
    A family for Gymnasium's Acrobot that honours Δt in [50 ms, 400 ms], asked before the
    Gymnasium family (which would set Acrobot's ``dt`` over its default range):

    >>> from torchrl.envs import GymEnv, TransformedEnv
    >>> from torchrl_tawm import (
    ...     AttributeAdapter, FixedDt, SimulatorFamily, VariableDtTransform, register_family,
    ...     unregister_family,
    ... )
    >>> from torchrl_tawm.adapters import family_named, family_of, find_simulator
    >>> class AcrobotFamily(SimulatorFamily):
    ...     name = "acrobot"
    ...     priority = 1
    ...     def recognises(self, env):
    ...         return type(find_simulator(env)).__name__ == "AcrobotEnv"
    ...     def adapter(self, env):
    ...         return AttributeAdapter("dt", low=0.05, high=0.4)
    ...     def _make_env(self, settings, seed, device, num_envs):  # behind make_env
    ...         return GymEnv(settings.get("name", "Acrobot-v1"), device=device)
    >>> family = register_family(AcrobotFamily())
    >>> env = TransformedEnv(family_named("acrobot").make_env({}), VariableDtTransform(FixedDt(0.1)))
    >>> family_of(env.base_env).name, env.reset()["dt"].item()
    ('acrobot', 0.10000000149011612)
    >>> env.transform.adapter  # adapter="auto": the family's
    AttributeAdapter(low=0.05, high=0.4)
    >>> unregister_family("acrobot") is family
    True
    >>> family_of(GymEnv("Acrobot-v1")).name  # the Gymnasium family again
    'gym'

This module knows nothing of models.
"""

from __future__ import annotations

import abc
import copy
import importlib
import math
from collections.abc import Mapping
from typing import Any, ClassVar, Literal

import torch
from tensordict import TensorDictBase
from torchrl.data.utils import DEVICE_TYPING
from torchrl.envs import EnvBase
from torchrl.envs.batched_envs import BatchedEnvBase

from torchrl_tawm._upstream import base_step
from torchrl_tawm.dt import DT_RTOL, check_positive_int

__all__ = [
    "DtAdapter",
    "AttributeAdapter",
    "MuJoCoTimestepAdapter",
    "MuJoCoSubstepAdapter",
    "SimulatorFamily",
    "register_family",
    "unregister_family",
    "families",
    "family_of",
    "family_named",
    "find_simulator",
    "make_adapter",
    "check_adapter_name",
    "ADAPTERS",
]


def find_simulator(env: EnvBase) -> Any:
    """The object that holds a TorchRL environment's physics.

    For a :class:`~torchrl.envs.GymWrapper` / :class:`~torchrl.envs.GymEnv` it is the
    unwrapped Gymnasium environment; for a native TorchRL environment it is the
    environment itself.

    Raises:
        TypeError: if ``env`` is a batched environment (:class:`~torchrl.envs.SerialEnv`,
            :class:`~torchrl.envs.ParallelEnv`), whose simulators live in its workers.

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_tawm.adapters import find_simulator
        >>> type(find_simulator(GymEnv("Pendulum-v1"))).__name__
        'PendulumEnv'
    """
    if isinstance(env, BatchedEnvBase):
        raise TypeError(
            f"VariableDtTransform cannot reach the simulators of a {type(env).__name__}: "
            "they live in its workers. Put the transform inside each worker instead, e.g. "
            "ParallelEnv(n, lambda: TransformedEnv(GymEnv(...), VariableDtTransform(sampler)))."
        )
    gym_env = getattr(env, "_env", None)
    if gym_env is not None and hasattr(gym_env, "unwrapped"):
        return gym_env.unwrapped
    return env


def _is_mujoco(sim: Any) -> bool:
    try:
        import mujoco
    except ImportError:  # pragma: no cover - mujoco is a dependency
        return False
    return isinstance(getattr(sim, "model", None), mujoco.MjModel) and hasattr(sim, "data")


class DtAdapter(abc.ABC):
    """Base class: how a Δt reaches one simulator.

    Subclasses set :attr:`name`, implement :meth:`bind`, :meth:`apply` and the
    :attr:`low` / :attr:`high` range they honour, and may override :meth:`step`
    to run extra simulator steps within one decision.

    ``adapter="auto"`` takes the adapter of the environment's :class:`SimulatorFamily`. A
    subclass that sets an :attr:`auto_priority` is registered as a family of its own, at that
    priority: it recognises the environments the class :meth:`detect`-s and builds the
    adapter with :meth:`for_env` (a whole family, with its factory, checkpoint state and
    clock, is a :class:`SimulatorFamily`).

    Examples:
        >>> import torch
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from torchrl_tawm import DtAdapter, FixedDt, VariableDtTransform
        >>> class PendulumDt(DtAdapter):  # what AttributeAdapter("dt") does, by hand
        ...     name = "pendulum-dt"
        ...     low, high = 1e-3, 0.5
        ...     def apply(self, dt, mask=None):
        ...         self.sim.dt = float(dt.flatten()[0])
        >>> env = TransformedEnv(
        ...     GymEnv("Pendulum-v1"), VariableDtTransform(FixedDt(0.1), adapter=PendulumDt())
        ... )
        >>> _ = env.reset()
        >>> env.transform.adapter.sim.dt
        0.10000000149011612
    """

    name: str = "base"
    #: Set on a subclass: registers it as a :class:`SimulatorFamily` of that priority (higher is
    #: asked first by ``adapter="auto"``); ``None``: the class registers nothing.
    auto_priority: ClassVar[int | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("auto_priority") is not None:
            # keyed by the class's own path: defining the class again replaces its family
            register_family(_AdapterFamily(cls), replace=True)

    def __init__(self) -> None:
        self.sim: Any = None
        self.env: EnvBase | None = None

    @classmethod
    def detect(cls, env: EnvBase) -> bool:
        """Whether this adapter can drive ``env`` (its families ask it for ``adapter="auto"``)."""
        return False

    @classmethod
    def for_env(cls, env: EnvBase) -> DtAdapter:
        """The adapter ``adapter="auto"`` builds for an environment it :meth:`detect`-ed."""
        return cls()

    def bind(self, env: EnvBase) -> None:
        """Attach to the base environment ``env``."""
        self.env = env
        self.sim = find_simulator(env)

    def unbound_copy(self) -> DtAdapter:
        """A copy with the same settings, bound to nothing (for another environment)."""
        clone = copy.copy(self)
        clone.env = None
        clone.sim = None
        return clone

    @property
    def bound(self) -> bool:
        return self.env is not None

    @property
    @abc.abstractmethod
    def low(self) -> float:
        """The smallest Δt this adapter honours, in seconds."""

    @property
    @abc.abstractmethod
    def high(self) -> float:
        """The largest Δt this adapter honours, in seconds."""

    def check_range(self, dt: torch.Tensor) -> None:
        """Raise a ``ValueError`` if some Δt lies outside ``[low, high]``."""
        low, high = self.low, self.high
        outside = (dt < low * (1 - DT_RTOL)) | (dt > high * (1 + DT_RTOL))
        if outside.any():
            raise ValueError(self.range_message(dt[outside].flatten()[0].item()))

    def range_message(self, value: float) -> str:
        """The error for a Δt of ``value`` seconds outside ``[low, high]``; subclasses may say more."""
        return (
            f"dt={value!r} s is outside the range [{self.low!r}, {self.high!r}] s that the "
            f"{type(self).__name__} can honour for this environment. Draw Δt inside that "
            "range, or pass another adapter (see torchrl_tawm.adapters)."
        )

    @abc.abstractmethod
    def apply(self, dt: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        """Make the next decisions span ``dt`` seconds.

        Args:
            dt (torch.Tensor): float32 time steps of shape ``[*batch_size, 1]``.
            mask (torch.Tensor, optional): boolean mask of shape ``[*batch_size, 1]``:
                only the masked elements take their new Δt.
        """

    def step(
        self, tensordict_in: TensorDictBase, next_tensordict: TensorDictBase
    ) -> TensorDictBase:
        """Called after each base-environment step; may run more steps of the same decision."""
        return next_tensordict

    @staticmethod
    def _scalar(dt: torch.Tensor, mask: torch.Tensor | None) -> float | None:
        """The single Δt of an unbatched simulator, or ``None`` if the mask skips it."""
        if dt.numel() != 1:
            raise ValueError(
                f"this simulator runs one environment but got {dt.numel()} time steps "
                f"(shape {tuple(dt.shape)})."
            )
        if mask is not None and not bool(mask.reshape(-1)[0]):
            return None
        return float(dt.reshape(-1)[0])

    def __repr__(self) -> str:
        rng = f"low={self.low}, high={self.high}" if self.bound else "unbound"
        return f"{type(self).__name__}({rng})"


class AttributeAdapter(DtAdapter):
    """Sets an attribute of the simulator to Δt.

    A float attribute (Gymnasium Pendulum's ``dt``) is set for the single
    environment; a tensor attribute of shape ``batch_size`` (a batched PDE
    environment's ``sample_time``) is written in place for the elements being
    reset. If the simulator has a ``set_<attribute>(dt, mask)`` method, it is used
    instead, so the simulator can validate and cache what depends on Δt: it gets
    the Δt of every element with ``mask=None``, else one Δt per selected element
    (``dt[mask]``) and the mask of shape ``batch_size``.

    Args:
        attribute (str): the attribute's name, e.g. ``"dt"``.
        low (float, optional): the smallest Δt honoured. Defaults to the
            simulator's ``dt_range[0]`` if it has one, else ``1e-4``.
        high (float, optional): the largest Δt honoured. Defaults to the
            simulator's ``dt_range[1]`` if it has one, else ``1.0``.
        scale (float, optional): the attribute is set to ``scale * Δt``. Defaults to 1.

    Examples:
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from torchrl_tawm import FixedDt, VariableDtTransform
        >>> from torchrl_tawm.adapters import AttributeAdapter
        >>> env = TransformedEnv(
        ...     GymEnv("Pendulum-v1"),
        ...     VariableDtTransform(FixedDt(0.02), adapter=AttributeAdapter("dt")),
        ... )
        >>> _ = env.reset()
        >>> env.base_env._env.unwrapped.dt
        0.019999999552965164
    """

    name = "attribute"

    def __init__(
        self,
        attribute: str,
        *,
        low: float | None = None,
        high: float | None = None,
        scale: float = 1.0,
    ) -> None:
        super().__init__()
        self.attribute = attribute
        self._low = low
        self._high = high
        self.scale = float(scale)

    @classmethod
    def detect(cls, env: EnvBase) -> bool:
        sim = find_simulator(env)
        return not _is_mujoco(sim) and cls._detect_attribute(sim) is not None

    @classmethod
    def for_env(cls, env: EnvBase) -> AttributeAdapter:
        return cls(cls._detect_attribute(find_simulator(env)))

    @staticmethod
    def _detect_attribute(sim: Any) -> str | None:
        for name in ("sample_time", "dt"):
            value = getattr(sim, name, None)
            if isinstance(value, (float, torch.Tensor)) and not isinstance(value, bool):
                prop = getattr(type(sim), name, None)
                if isinstance(prop, property) and prop.fset is None:
                    continue  # read-only (e.g. MuJoCo's dt): cannot be set
                return name
        return None

    def bind(self, env: EnvBase) -> None:
        super().bind(env)
        if not hasattr(self.sim, self.attribute):
            raise TypeError(
                f"{type(self.sim).__name__} has no attribute {self.attribute!r} to set Δt on."
            )
        dt_range = getattr(self.sim, "dt_range", None)
        if self._low is None:
            self._low = float(dt_range[0]) if dt_range is not None else 1e-4
        if self._high is None:
            self._high = float(dt_range[1]) if dt_range is not None else 1.0
        if not 0 < self._low <= self._high:
            raise ValueError(f"expected 0 < low <= high, got low={self._low}, high={self._high}.")

    @property
    def low(self) -> float:
        return self._low

    @property
    def high(self) -> float:
        return self._high

    def apply(self, dt: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        setter = getattr(self.sim, f"set_{self.attribute}", None)
        current = getattr(self.sim, self.attribute)
        if callable(setter):
            value = dt.reshape(dt.shape[:-1]) * self.scale
            if mask is None:
                setter(value, None)
            else:
                mask = mask.reshape(mask.shape[:-1]).to(value.device)
                setter(value[mask], mask)
        elif isinstance(current, torch.Tensor):
            value = (dt.reshape(dt.shape[:-1]) * self.scale).to(current)
            if mask is None:
                current.copy_(value.expand_as(current))
            else:
                m = mask.reshape(mask.shape[:-1]).to(current.device).expand_as(current)
                current[m] = value.expand_as(current)[m]
        else:
            value = self._scalar(dt, mask)
            if value is not None:
                setattr(self.sim, self.attribute, value * self.scale)


class _MuJoCoAdapter(DtAdapter):
    @classmethod
    def detect(cls, env: EnvBase) -> bool:
        return _is_mujoco(find_simulator(env))

    def bind(self, env: EnvBase) -> None:
        super().bind(env)
        if not _is_mujoco(self.sim):
            raise TypeError(
                f"{type(self).__name__} needs a MuJoCo simulator (an object with an "
                f"mujoco.MjModel `model` and `data`), got {type(self.sim).__name__}."
            )
        # The timestep the model ships with is the one its authors found stable.
        self.stable_timestep = float(self.sim.model.opt.timestep)
        self.frame_skip = int(getattr(self.sim, "frame_skip", 1))

    def _set_timestep(self, timestep: float) -> None:
        self.sim.model.opt.timestep = timestep


class MuJoCoTimestepAdapter(_MuJoCoAdapter):
    """Sets MuJoCo's ``model.opt.timestep`` to ``Δt / frame_skip``.

    One decision (``frame_skip`` simulator steps) then spans Δt. Timesteps above
    the model's own are refused unless ``max_timestep`` allows them: MuJoCo's
    integration may go unstable there; :class:`MuJoCoSubstepAdapter` keeps the
    stable timestep instead.

    Args:
        min_timestep (float, optional): the smallest timestep accepted. Defaults to ``1e-6``.
        max_timestep (float, optional): the largest timestep accepted. Defaults to the
            model's own timestep.

    Examples:
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from torchrl_tawm import FixedDt, MuJoCoTimestepAdapter, VariableDtTransform
        >>> env = TransformedEnv(
        ...     GymEnv("Hopper-v5"),
        ...     VariableDtTransform(FixedDt(0.004), adapter=MuJoCoTimestepAdapter()),
        ... )
        >>> _ = env.reset()
        >>> sim = env.transform.adapter.sim
        >>> sim.frame_skip, round(float(sim.model.opt.timestep), 6)  # Δt / frame_skip
        (4, 0.001)
        >>> env.transform.adapter.high  # frame_skip times the model's own 2 ms
        0.008
    """

    name = "mujoco-timestep"

    def __init__(self, min_timestep: float = 1e-6, max_timestep: float | None = None) -> None:
        super().__init__()
        self.min_timestep = float(min_timestep)
        self.max_timestep = max_timestep

    @property
    def low(self) -> float:
        return self.min_timestep * self.frame_skip

    @property
    def high(self) -> float:
        max_timestep = self.stable_timestep if self.max_timestep is None else self.max_timestep
        return max_timestep * self.frame_skip

    def apply(self, dt: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        value = self._scalar(dt, mask)
        if value is not None:
            self._set_timestep(value / self.frame_skip)


class MuJoCoSubstepAdapter(_MuJoCoAdapter):
    """Spans Δt by stepping the environment several times at its stable timestep.

    With the stable timestep ``h`` and the environment's ``frame_skip`` ``f``, one
    base step spans ``f·h``. A decision of Δt runs ``n = floor(Δt / (f·h))`` base
    steps at ``h`` and, if a remainder ``r = Δt - n·f·h`` is left, one more at the
    timestep ``r / f``: the interval is exactly Δt and no step is longer than
    ``h``. A Δt below ``f·h`` is a single step at ``Δt / f``. The sub-steps stop
    early if the episode ends.

    Args:
        reward (str, optional): how the rewards of the sub-steps combine:
            ``"last"`` (the reference code), ``"sum"`` or ``"mean"``. Defaults to ``"last"``.
        stable_timestep (float, optional): ``h``; defaults to the model's own timestep.
        max_substeps (int, optional): the largest number of base steps in one
            decision; bounds ``high``. Defaults to 1000.
        min_timestep (float, optional): the smallest timestep accepted. Defaults to ``1e-6``.

    Examples:
        >>> import torch
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from torchrl_tawm import FixedDt, VariableDtTransform
        >>> env = TransformedEnv(GymEnv("InvertedPendulum-v5"), VariableDtTransform(FixedDt(0.1)))
        >>> td = env.rollout(3, policy=lambda td: td.set("action", torch.zeros(1)))
        >>> env.transform.adapter  # chosen by adapter="auto"; h = 0.02 s, frame_skip = 2
        MuJoCoSubstepAdapter(low=2e-06, high=40.0)
        >>> env.transform.adapter.substep_timesteps(0.1)
        [0.02, 0.02, 0.010000000000000002]
        >>> round(env.base_env._env.unwrapped.data.time, 6)
        0.3
    """

    name = "mujoco-substep"
    _reductions = ("last", "sum", "mean")

    def __init__(
        self,
        reward: Literal["last", "sum", "mean"] = "last",
        *,
        stable_timestep: float | None = None,
        max_substeps: int = 1000,
        min_timestep: float = 1e-6,
    ) -> None:
        super().__init__()
        if reward not in self._reductions:
            raise ValueError(f"reward must be one of {self._reductions}, got {reward!r}.")
        if max_substeps < 1:
            raise ValueError(f"max_substeps must be at least 1, got {max_substeps}.")
        self.reward = reward
        self._stable = stable_timestep
        self.max_substeps = int(max_substeps)
        self.min_timestep = float(min_timestep)
        self._plan: list[float] = []

    def bind(self, env: EnvBase) -> None:
        super().bind(env)
        if self._stable is not None:
            self.stable_timestep = float(self._stable)

    @property
    def low(self) -> float:
        return self.min_timestep * self.frame_skip

    @property
    def high(self) -> float:
        return self.max_substeps * self.stable_timestep * self.frame_skip

    def substep_timesteps(self, dt: float) -> list[float]:
        """The timesteps of the base steps that make up one decision of ``dt`` seconds."""
        span = self.stable_timestep * self.frame_skip
        # Tolerate float32 rounding of Δt so that, e.g., 0.1 s is 5 steps, not 4 and a sliver.
        n = math.floor(dt / span * (1 + DT_RTOL))
        remainder = dt - n * span
        timesteps = [self.stable_timestep] * n
        if remainder > span * 1e-5:
            timesteps.append(remainder / self.frame_skip)
        elif not timesteps:
            timesteps.append(dt / self.frame_skip)
        return timesteps

    def apply(self, dt: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        value = self._scalar(dt, mask)
        if value is not None:
            self._plan = self.substep_timesteps(value)
            self._set_timestep(self._plan[0])

    def step(
        self, tensordict_in: TensorDictBase, next_tensordict: TensorDictBase
    ) -> TensorDictBase:
        if len(self._plan) <= 1:
            return next_tensordict
        env = self.env
        reward_key = env.reward_key
        rewards = [next_tensordict.get(reward_key)]
        for timestep in self._plan[1:]:
            if next_tensordict.get("done").any():
                break
            self._set_timestep(timestep)
            next_tensordict = base_step(env, tensordict_in)
            rewards.append(next_tensordict.get(reward_key))
        self._set_timestep(self._plan[0])
        if self.reward == "sum":
            next_tensordict.set(reward_key, torch.stack(rewards).sum(0))
        elif self.reward == "mean":
            next_tensordict.set(reward_key, torch.stack(rewards).mean(0))
        return next_tensordict


#: The adapters by name, as ``VariableDtTransform(sampler, adapter=name)`` takes them.
ADAPTERS: dict[str, type[DtAdapter]] = {
    AttributeAdapter.name: AttributeAdapter,
    MuJoCoSubstepAdapter.name: MuJoCoSubstepAdapter,
    MuJoCoTimestepAdapter.name: MuJoCoTimestepAdapter,
}


class SimulatorFamily:
    """What the package knows of one kind of simulator (see the module's "Simulator families").

    A subclass sets ``name`` (unique in the registry: the recipe's ``env.kind``), and
    :attr:`priority` or :attr:`batched` where the defaults do not fit, and either an
    :attr:`adapter_class`, whose :meth:`~DtAdapter.detect` and :meth:`~DtAdapter.for_env` then
    are :meth:`recognises` and :meth:`adapter`, or overrides those two. It overrides what its simulators offer: :meth:`_make_env` (the factory behind
    :meth:`make_env`, as TorchRL's ``_step`` is behind ``step``), :meth:`simulator_state` /
    :meth:`load_simulator_state` (what a checkpoint keeps) and :meth:`simulated_time`. Register
    an instance with :func:`register_family`. The methods that take an environment take the one
    :class:`~torchrl_tawm.VariableDtTransform` wraps (its ``base_env``).

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_tawm.adapters import family_of
        >>> family = family_of(GymEnv("Pendulum-v1"))
        >>> family.name, family.adapter(GymEnv("Pendulum-v1"))
        ('gym', AttributeAdapter(unbound))
        >>> env = family.make_env({"name": "Pendulum-v1"})  # as the recipe's env.kind=gym does
        >>> type(env).__name__, type(env.base_env).__name__  # its actions scaled onto [-1, 1]
        ('TransformedEnv', 'GymWrapper')
        >>> list(family.simulator_state(env.base_env))  # the Gymnasium environment's attributes
        ['gym']
    """

    # the family's name, unique in the registry: the recipe's env.kind (a plain comment: a
    # documented `name` attribute would take the cross-references to `name` of other pages)
    name: str
    #: Rank in :func:`family_of`, higher asked first: a family whose environments another one
    #: recognises as well (Meta-World's are MuJoCo's) ranks above it.
    priority: int = 0
    #: Whether :meth:`make_env` builds ``num_envs`` environments as one batched environment (the
    #: PDEs); otherwise it builds one and a caller batches several (``SerialEnv``).
    batched: bool = False
    #: The adapter whose ``detect`` recognises the family's environments and whose ``for_env``
    #: builds their adapter; ``None`` for a family that overrides :meth:`recognises` and
    #: :meth:`adapter`.
    adapter_class: type[DtAdapter] | None = None

    def recognises(self, env: EnvBase) -> bool:
        """Whether ``env`` is an environment of this family."""
        return self.adapter_class.detect(env)

    def adapter(self, env: EnvBase) -> DtAdapter | None:
        """A new, unbound adapter that applies Δt to ``env`` (what ``adapter="auto"`` takes).

        ``None`` where the family knows the environment but not how Δt reaches it (Gymnasium's
        CartPole calls its step ``tau``): ``adapter="auto"`` then raises, naming the fix.
        """
        return self.adapter_class.for_env(env)

    def make_env(
        self,
        settings: Mapping[str, Any],
        *,
        seed: int | None = None,
        device: DEVICE_TYPING | None = None,
        num_envs: int = 1,
    ) -> EnvBase:
        """A bare environment of the family (no Δt transform), built from ``settings``.

        Args:
            settings (Mapping): what to build, as the recipe's ``env`` config group gives it
                (e.g. ``{"name": "Pendulum-v1"}``, ``{"domain": "cartpole", "task": "swingup"}``);
                an error names a setting as ``env.<key>``.

        Keyword Args:
            seed (int, optional): seeds what the construction draws (Meta-World's goals); the
                caller seeds the environment itself with ``env.set_seed(seed)``.
            device (torch.device, optional): the device of the tensordicts.
            num_envs (int, optional): the batch size of a :attr:`batched` family; any other
                family builds one environment. Defaults to 1.

        Raises:
            ValueError: for ``num_envs`` other than 1 where the family is not :attr:`batched`.
            NotImplementedError: if the family has no factory (:meth:`_make_env`).
        """
        if num_envs != 1 and not self.batched:
            raise ValueError(
                f"The {self.name!r} simulator family builds one environment at a time, got "
                f"num_envs={num_envs!r}: batch several in a SerialEnv or ParallelEnv."
            )
        check_positive_int("num_envs", num_envs)
        return self._make_env(settings, seed, device, num_envs)

    def _make_env(
        self, settings: Mapping[str, Any], seed: int | None, device: DEVICE_TYPING | None, n: int
    ) -> EnvBase:
        """The factory behind :meth:`make_env`, ``n`` its checked ``num_envs``."""
        raise NotImplementedError(
            f"The {self.name!r} simulator family has no factory: build its environment yourself, "
            f"or override {type(self).__name__}._make_env."
        )

    def simulator_state(self, env: EnvBase) -> dict[str, Any] | None:
        """What a checkpoint keeps of ``env``'s simulator to continue its episode in progress.

        ``None`` where the family cannot save it (a resume then restarts the episode). By
        default the environment's own ``simulator_state()``, as ``{"own": ...}``, where it has one
        (:class:`~torchrl_tawm.envs.PDEControlEnv`, :class:`~torchrl_tawm.envs.dmc.FlatDMControlEnv`).
        """
        own = getattr(env, "simulator_state", None)
        return {"own": own()} if callable(own) else None

    def load_simulator_state(self, env: EnvBase, state: dict[str, Any]) -> None:
        """Restore what :meth:`simulator_state` returned into an environment built the same way."""
        if "own" not in state:
            raise ValueError(
                f"The {self.name!r} simulator family loads the state its simulator_state saves "
                f"({{'own': ...}}), got one with the keys {sorted(state)}: resume with the "
                "environment the checkpoint was written with."
            )
        env.load_simulator_state(state["own"])

    def simulated_time(self, env: EnvBase) -> float:
        """The simulator's clock, in seconds (``env`` bare or a ``TransformedEnv`` of it)."""
        raise TypeError(
            f"The {self.name!r} simulator family keeps no simulated clock for "
            f'{type(env).__name__}: sum the transitions\' "dt" instead, or override '
            f"{type(self).__name__}.simulated_time."
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, priority={self.priority})"


class _AdapterFamily(SimulatorFamily):
    """The family of a :class:`DtAdapter` subclass with an ``auto_priority``: its adapter only."""

    def __init__(self, adapter_class: type[DtAdapter]) -> None:
        self.adapter_class = adapter_class
        self.name = f"{adapter_class.__module__}.{adapter_class.__qualname__}"
        self.priority = adapter_class.auto_priority


#: The registered families, highest priority first (registration order among equals).
_FAMILIES: list[SimulatorFamily] = []

#: The package's families that need an extra, by name: the module that registers each, and the
#: top-level package of the simulators it recognises. The registry imports the module when it
#: meets one of them (:func:`family_of`) or is asked for the name (:func:`family_named`).
_EXTRA_FAMILIES: dict[str, tuple[str, str]] = {
    "dmc": ("torchrl_tawm.envs.dmc", "dm_control"),
    "metaworld": ("torchrl_tawm.envs.metaworld", "metaworld"),
}

_RAISE = object()


def _names() -> str:
    return ", ".join(family.name for family in _FAMILIES)


def register_family(family: SimulatorFamily, *, replace: bool = False) -> SimulatorFamily:
    """Add ``family`` to the registry that :func:`family_of` and :func:`family_named` read.

    Args:
        family (SimulatorFamily): the family, with a ``name`` no other
            registered family has.

    Keyword Args:
        replace (bool, optional): replace a registered family of the same name instead of
            refusing it. Defaults to ``False``.

    Returns:
        ``family``, so that a module can keep it: ``FAMILY = register_family(MyFamily())``.

    Examples: the module's docstring registers one and removes it again.
    """
    if not isinstance(family, SimulatorFamily):
        raise TypeError(
            f"register_family takes a SimulatorFamily instance, got {family!r}: subclass "
            "torchrl_tawm.SimulatorFamily and register an instance of it."
        )
    name = getattr(family, "name", None)
    if not isinstance(name, str) or not name:
        raise ValueError(
            f"{type(family).__name__} needs a name (a non-empty str, the recipe's env.kind), "
            f"got {name!r}."
        )
    if isinstance(family.priority, bool) or not isinstance(family.priority, int):
        raise TypeError(
            f"{type(family).__name__}.priority must be an int, got {family.priority!r}."
        )
    inherited = [
        method
        for method in ("recognises", "adapter")
        if getattr(type(family), method) is getattr(SimulatorFamily, method)
    ]
    if family.adapter_class is None and inherited:
        raise TypeError(
            f"{type(family).__name__} has no adapter_class and does not override "
            f"{' and '.join(inherited)}: set adapter_class (a DtAdapter with detect and for_env) "
            "or implement them."
        )
    taken = [other for other in _FAMILIES if other.name == name]
    if taken and not replace:
        raise ValueError(
            f"A simulator family named {name!r} is registered already ({taken[0]!r}): "
            f"unregister_family({name!r}) first, or pass replace=True."
        )
    _FAMILIES[:] = [other for other in _FAMILIES if other.name != name]
    _FAMILIES.append(family)
    _FAMILIES.sort(key=lambda other: -other.priority)
    return family


def unregister_family(name: str) -> SimulatorFamily:
    """Remove the family named ``name`` from the registry and return it.

    Raises:
        ValueError: if no registered family has that name (the message lists them).
    """
    for index, family in enumerate(_FAMILIES):
        if family.name == name:
            return _FAMILIES.pop(index)
    raise ValueError(f"No simulator family named {name!r} is registered; the families: {_names()}.")


def families() -> tuple[SimulatorFamily, ...]:
    """The registered families, in the order :func:`family_of` asks them (highest priority first).

    Those of the extras (``dmc``, ``metaworld``) are there once their module has been imported.

    Examples:
        >>> from torchrl_tawm.adapters import families
        >>> [family.name for family in families() if family.name in ("gym", "gym-mujoco", "pde")]
        ['gym-mujoco', 'pde', 'gym']
    """
    return tuple(_FAMILIES)


def _import_extra_families(env: EnvBase) -> None:
    classes = [*type(env).__mro__, *type(find_simulator(env)).__mro__]
    packages = {cls.__module__.split(".")[0] for cls in classes}
    packages |= {"dm_control" for cls in classes if cls.__module__.endswith("libs.dm_control")}
    for module, package in _EXTRA_FAMILIES.values():
        if package in packages:
            importlib.import_module(module)


def family_of(env: EnvBase, default: Any = _RAISE) -> SimulatorFamily:
    """The family of ``env``: the registered family of highest priority that recognises it.

    ``env`` is the environment :class:`~torchrl_tawm.VariableDtTransform` wraps (its
    ``base_env``).

    Args:
        env (EnvBase): the environment.
        default (optional): returned where no family recognises ``env``; without it, that is a
            ``TypeError``.

    Raises:
        TypeError: if ``env`` is a batched environment (its simulators live in its workers), or
            if no family recognises it and no ``default`` is given.

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_tawm.adapters import family_of
        >>> family_of(GymEnv("Hopper-v5")).name
        'gym-mujoco'
        >>> from torchrl.envs import PendulumEnv  # TorchRL's own: no attribute holds its Δt
        >>> family_of(PendulumEnv(), None) is None
        True
    """
    _import_extra_families(env)
    for family in _FAMILIES:
        if family.recognises(env):
            return family
    if default is not _RAISE:
        return default
    raise TypeError(
        f"No simulator family recognises {type(find_simulator(env)).__name__} (from "
        f"{type(env).__name__}); the families: {_names()}. Register one with "
        "torchrl_tawm.register_family (see torchrl_tawm.adapters)."
    )


def family_named(name: str) -> SimulatorFamily:
    """The registered family called ``name`` (the recipe's ``env.kind``).

    The family of an extra (``dmc``, ``metaworld``) is imported on first use.

    Raises:
        ValueError: if no family has that name (the message lists them).

    Examples:
        >>> from torchrl_tawm.adapters import family_named
        >>> family_named("pde").batched
        True
    """
    if name in _EXTRA_FAMILIES and all(family.name != name for family in _FAMILIES):
        importlib.import_module(_EXTRA_FAMILIES[name][0])
    for family in _FAMILIES:
        if family.name == name:
            return family
    known = sorted({*(family.name for family in _FAMILIES), *_EXTRA_FAMILIES})
    raise ValueError(
        f"No simulator family is named {name!r}; the families: {', '.join(known)}. Register "
        "another with torchrl_tawm.register_family."
    )


def make_adapter(adapter: str | DtAdapter, env: EnvBase) -> DtAdapter:
    """Resolve ``adapter`` (an instance, a name in :data:`ADAPTERS` or ``"auto"``) for ``env``.

    ``"auto"`` is the adapter of the environment's family (:func:`family_of`).

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_tawm.adapters import make_adapter
        >>> make_adapter("auto", GymEnv("Pendulum-v1"))  # Pendulum's ``dt`` attribute
        AttributeAdapter(unbound)
        >>> type(make_adapter("auto", GymEnv("Hopper-v5"))).__name__
        'MuJoCoSubstepAdapter'
    """
    if isinstance(adapter, DtAdapter):
        return adapter
    if adapter == "auto":
        family = family_of(env, None)
        chosen = None if family is None else family.adapter(env)
        if chosen is not None:
            return chosen
        sim = find_simulator(env)
        known = (
            ""
            if family is None
            else f"; the {family.name!r} family recognises it but knows nothing of it to set Δt on"
        )
        raise TypeError(
            f"No Δt adapter understands {type(sim).__name__} (from {type(env).__name__}). "
            f"The adapters are: {', '.join(ADAPTERS)}; 'auto' asked the simulator families "
            f"{_names()}{known}. An AttributeAdapter(name) sets a float "
            "or tensor attribute of the simulator, the MuJoCo adapters need an mujoco.MjModel "
            "`model`. To drive another simulator, subclass torchrl_tawm.adapters.DtAdapter "
            "(implement bind, apply, low and high) and pass VariableDtTransform(sampler, "
            "adapter=YourAdapter()), or register a SimulatorFamily whose adapter it is "
            "(torchrl_tawm.register_family)."
        )
    check_adapter_name(adapter)
    return ADAPTERS[adapter]()


def check_adapter_name(adapter: str) -> None:
    """Raise a ``ValueError`` unless ``adapter`` is ``"auto"`` or names an adapter built without arguments.

    Examples:
        >>> from torchrl_tawm.adapters import check_adapter_name
        >>> check_adapter_name("mujoco-substep")
        >>> check_adapter_name("attribute")
        Traceback (most recent call last):
            ...
        ValueError: adapter='attribute' needs the attribute's name: pass AttributeAdapter('dt') instead.
    """
    if adapter == "auto":
        return
    if adapter == AttributeAdapter.name:
        raise ValueError(
            "adapter='attribute' needs the attribute's name: pass AttributeAdapter('dt') instead."
        )
    if adapter not in ADAPTERS:
        raise ValueError(
            f"Unknown adapter {adapter!r}; expected 'auto', one of {sorted(ADAPTERS)}, "
            "or a DtAdapter instance."
        )
