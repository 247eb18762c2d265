"""The simulator families and their one registry (what ``adapter="auto"`` and the recipe read).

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
    >>> from torchrl_tawm.simulators import family_named, family_of, find_simulator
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

The adapters themselves (how a Δt reaches a simulator) are in :mod:`torchrl_tawm.adapters`,
which registers a :class:`~torchrl_tawm.DtAdapter` subclass that sets an ``auto_priority`` as a
family of its own. This module knows nothing of models.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from torchrl.data.utils import DEVICE_TYPING
from torchrl.envs import EnvBase
from torchrl.envs.batched_envs import BatchedEnvBase

from torchrl_tawm.dt import check_positive_int

if TYPE_CHECKING:  # the adapters import the registry: no import back at run time
    from torchrl_tawm.adapters import DtAdapter

__all__ = [
    "SimulatorFamily",
    "register_family",
    "unregister_family",
    "families",
    "family_of",
    "family_named",
    "find_simulator",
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
        >>> from torchrl_tawm.simulators import find_simulator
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
        >>> from torchrl_tawm.simulators import family_of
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
        >>> from torchrl_tawm.simulators import families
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
        >>> from torchrl_tawm.simulators import family_of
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
        "torchrl_tawm.register_family (see torchrl_tawm.simulators)."
    )


def family_named(name: str) -> SimulatorFamily:
    """The registered family called ``name`` (the recipe's ``env.kind``).

    The family of an extra (``dmc``, ``metaworld``) is imported on first use.

    Raises:
        ValueError: if no family has that name (the message lists them).

    Examples:
        >>> from torchrl_tawm.simulators import family_named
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
