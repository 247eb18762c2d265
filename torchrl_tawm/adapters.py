"""How a time step Δt reaches a simulator: the adapters.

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

``adapter="auto"`` takes the adapter of the environment's simulator family
(:mod:`torchrl_tawm.simulators`). This module knows nothing of models.
"""

from __future__ import annotations

import abc
import copy
import math
from typing import Any, ClassVar, Literal

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase

from torchrl_tawm._upstream import base_step
from torchrl_tawm.dt import DT_RTOL
from torchrl_tawm.simulators import (
    SimulatorFamily,
    families,
    family_of,
    find_simulator,
    register_family,
)

__all__ = [
    "DtAdapter",
    "AttributeAdapter",
    "MuJoCoTimestepAdapter",
    "MuJoCoSubstepAdapter",
    "make_adapter",
    "check_adapter_name",
    "ADAPTERS",
]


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


class _AdapterFamily(SimulatorFamily):
    """The family of a :class:`DtAdapter` subclass with an ``auto_priority``: its adapter only."""

    def __init__(self, adapter_class: type[DtAdapter]) -> None:
        self.adapter_class = adapter_class
        self.name = f"{adapter_class.__module__}.{adapter_class.__qualname__}"
        self.priority = adapter_class.auto_priority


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
            f"{', '.join(f.name for f in families())}{known}. An AttributeAdapter(name) sets a float "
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
