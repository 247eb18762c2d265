"""Gymnasium's environments as simulator families: classic control (``gym``) and MuJoCo (``gym-mujoco``).

Both register themselves when this module is imported (the package imports it), so that
``adapter="auto"`` and the recipe's ``env.kind=gym`` know them:

- :class:`GymnasiumFamily` (``gym``, priority 0): Gymnasium's classic control (Pendulum's
  ``dt``) and any simulator with a settable float ``dt`` or tensor ``sample_time``, driven by an
  :class:`~torchrl_tawm.AttributeAdapter`; a Gymnasium environment without one (CartPole's step
  is ``tau``) is the family's, but ``adapter="auto"`` refuses it and names the fix;
- :class:`GymnasiumMuJoCoFamily` (``gym-mujoco``, priority 10): any simulator with a MuJoCo
  ``model`` and ``data`` (Gymnasium's MuJoCo environments), driven by a
  :class:`~torchrl_tawm.MuJoCoSubstepAdapter`; its clock is MuJoCo's ``data.time``.

A checkpoint keeps of a Gymnasium environment (:meth:`GymnasiumFamily.simulator_state`) the
numbers, arrays and random generators of each of its wrappers and of the environment itself,
and MuJoCo's integration state: a copy built the same way continues the episode in progress
bit for bit. The factory (``make_env``) is ``gymnasium.make(name)`` in a
:class:`~torchrl.envs.GymWrapper`, Gymnasium's step limit lifted (episodes are ended by
:class:`~torchrl_tawm.VariableDtTransform`), its actions mapped onto [-1, 1]
(:class:`~torchrl.envs.ActionScaling`) where their bounds are others.

Examples:
    >>> import torch
    >>> from torchrl_tawm import FixedDt, VariableDtTransform
    >>> from torchrl_tawm.simulators import family_named, family_of
    >>> env = family_named("gym").make_env({"name": "InvertedPendulum-v5"})  # actions scaled
    >>> family = family_of(env.base_env)
    >>> family.name
    'gym-mujoco'
    >>> env = env.append_transform(VariableDtTransform(FixedDt(0.1)))  # adapter="auto"
    >>> _ = env.rollout(3, policy=lambda td: td.set("action", torch.zeros(1)))
    >>> env.transform[-1].adapter
    MuJoCoSubstepAdapter(low=2e-06, high=40.0)
    >>> round(family.simulated_time(env), 6)  # 3 decisions of 0.1 s
    0.3
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torchrl.data.utils import DEVICE_TYPING
from torchrl.envs import ActionScaling, EnvBase, GymWrapper, TransformedEnv

from torchrl_tawm._upstream import wrapped_env
from torchrl_tawm.adapters import AttributeAdapter, DtAdapter, MuJoCoSubstepAdapter
from torchrl_tawm.mujoco_state import load_mujoco_integration_state, mujoco_integration_state
from torchrl_tawm.simulators import SimulatorFamily, find_simulator, register_family

__all__ = ["GymnasiumFamily", "GymnasiumMuJoCoFamily"]

#: Gymnasium's step limit, lifted: episodes are ended by VariableDtTransform (max_time, max_steps).
_NO_LIMIT = 10**9

_NUMBERS = (bool, int, float, np.ndarray, torch.Tensor)
_GENERATORS = (np.random.Generator, np.random.RandomState, torch.Generator)


def _plain(value: Any) -> bool:
    if isinstance(value, _NUMBERS):
        return True
    if isinstance(value, (list, tuple)):
        return all(_plain(v) for v in value)
    return False


def _generator_state(generator) -> Any:
    if isinstance(generator, np.random.Generator):
        return copy.deepcopy(generator.bit_generator.state)
    return generator.get_state()


def _set_generator_state(generator, state: Any) -> None:
    if isinstance(generator, np.random.Generator):
        generator.bit_generator.state = copy.deepcopy(state)
    else:
        generator.set_state(state)


def _attributes(obj: Any) -> dict[str, dict]:
    """``obj``'s own numbers, arrays and random generators (their states), copied."""
    values, scalars, generators = {}, {}, {}
    for name, value in vars(obj).items():
        if _plain(value):
            values[name] = copy.deepcopy(value)
        elif isinstance(value, np.generic):  # kept as a 0-d array: checkpoints store arrays
            scalars[name] = np.asarray(value)
        elif isinstance(value, _GENERATORS):
            generators[name] = _generator_state(value)
    return {"values": values, "scalars": scalars, "generators": generators}


def _set_attributes(obj: Any, state: dict[str, dict]) -> None:
    for name, value in state["values"].items():
        current = vars(obj).get(name)
        # in place where the shape allows: other objects may hold the same array
        if (
            isinstance(current, np.ndarray)
            and current.shape == value.shape
            and current.flags.writeable
        ):
            current[...] = value
        elif isinstance(current, torch.Tensor) and current.shape == value.shape:
            current.copy_(value)
        else:
            vars(obj)[name] = copy.deepcopy(value)
    for name, value in state["scalars"].items():
        vars(obj)[name] = np.asarray(value)[()]
    for name, generator_state in state["generators"].items():
        _set_generator_state(vars(obj)[name], generator_state)


def _gym_layers(gym_env) -> list:
    """A Gymnasium environment's wrappers, outermost first, then the environment itself."""
    layers = [gym_env]
    while hasattr(layers[-1], "env"):
        layers.append(layers[-1].env)
    return layers


def _mujoco_parts(sim) -> tuple | None:
    try:
        import mujoco
    except ImportError:
        return None
    model, data = vars(sim).get("model"), vars(sim).get("data")
    if isinstance(model, mujoco.MjModel) and isinstance(data, mujoco.MjData):
        return model, data
    return None


def _gym_state(gym_env) -> dict:
    layers = _gym_layers(gym_env)
    state: dict[str, Any] = {"layers": [_attributes(layer) for layer in layers]}
    parts = _mujoco_parts(layers[-1])
    if parts is not None:
        state["mujoco"] = mujoco_integration_state(*parts)
    return state


def _load_gym_state(gym_env, state: dict) -> None:
    layers = _gym_layers(gym_env)
    if len(layers) != len(state["layers"]):
        raise ValueError(
            f"The saved Gymnasium environment had {len(state['layers'])} wrapper layers, this one "
            f"{len(layers)}: resume with the same environment."
        )
    for layer, saved in zip(layers, state["layers"], strict=True):
        _set_attributes(layer, saved)
    if "mujoco" in state:
        # a MuJoCo step starts from the integration state: derived quantities are recomputed
        load_mujoco_integration_state(*_mujoco_parts(layers[-1]), state["mujoco"])


class _GymnasiumFamily(SimulatorFamily):
    """The factory and checkpoint state of Gymnasium's environments, for the families below."""

    def _make_env(
        self, settings: Mapping[str, Any], seed: int | None, device: DEVICE_TYPING | None, n: int
    ) -> EnvBase:
        # Gymnasium draws nothing at construction: the caller's env.set_seed(seed) seeds it
        gym_env = gym.make(settings["name"], max_episode_steps=_NO_LIMIT)
        env = GymWrapper(gym_env, device=device)
        low, high = gym_env.action_space.low, gym_env.action_space.high
        if not ((low == -1).all() and (high == 1).all()):  # the planner acts in [-1, 1]
            env = TransformedEnv(env, ActionScaling())
        return env

    def simulator_state(self, env: EnvBase) -> dict[str, Any] | None:
        if isinstance(env, GymWrapper):
            return {"gym": _gym_state(wrapped_env(env))}
        return super().simulator_state(env)

    def load_simulator_state(self, env: EnvBase, state: dict[str, Any]) -> None:
        if "gym" in state:
            _load_gym_state(wrapped_env(env), state["gym"])
        else:
            super().load_simulator_state(env, state)


class GymnasiumFamily(_GymnasiumFamily):
    """Gymnasium's classic control, and any simulator whose Δt is a settable attribute (``gym``).

    - **Recognises** a :class:`~torchrl.envs.GymWrapper` / :class:`~torchrl.envs.GymEnv` whose
      simulator is not MuJoCo, and any simulator with a settable float ``dt`` or tensor
      ``sample_time``;
    - **adapter**: :class:`~torchrl_tawm.AttributeAdapter` on that attribute (``None``, so
      ``adapter="auto"`` refuses, for a Gymnasium environment without one);
    - **factory**: ``gymnasium.make(settings["name"])`` in a :class:`~torchrl.envs.GymWrapper`,
      its actions mapped onto [-1, 1] where their bounds are others;
    - **state**: each wrapper's and the environment's attributes (and MuJoCo's integration
      state), as ``{"gym": ...}``; an environment that is not Gymnasium's keeps its own
      ``simulator_state`` where it has one;
    - **clock**: none (Pendulum keeps no time).

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_tawm.simulators import family_named, family_of
        >>> family = family_of(GymEnv("CartPole-v1"))
        >>> family.name, family.adapter(GymEnv("CartPole-v1"))  # its step is `tau`, not `dt`
        ('gym', None)
        >>> env = family_named("gym").make_env({"name": "Pendulum-v1"})
        >>> env.action_spec.space.low, type(env.transform).__name__  # Pendulum's ±2 N·m
        (tensor([-1.]), 'ActionScaling')
    """

    name = "gym"
    priority = 0

    def recognises(self, env: EnvBase) -> bool:
        if MuJoCoSubstepAdapter.detect(env):
            return False
        return isinstance(env, GymWrapper) or AttributeAdapter.detect(env)

    def adapter(self, env: EnvBase) -> DtAdapter | None:
        return AttributeAdapter.for_env(env) if AttributeAdapter.detect(env) else None


class GymnasiumMuJoCoFamily(_GymnasiumFamily):
    """Gymnasium's MuJoCo environments, and any simulator with a MuJoCo ``model`` and ``data`` (``gym-mujoco``).

    As :class:`GymnasiumFamily` (its factory and checkpoint state), with a
    :class:`~torchrl_tawm.MuJoCoSubstepAdapter` (the stable timestep kept, Δt spanned by
    sub-steps) and MuJoCo's clock ``data.time`` as :meth:`simulated_time`.
    """

    name = "gym-mujoco"
    priority = 10  # above the attribute simulators': MuJoCo's dt is read-only
    adapter_class = MuJoCoSubstepAdapter

    def simulated_time(self, env: EnvBase) -> float:
        """MuJoCo's clock (``data.time``, seconds); ``env`` bare or a ``TransformedEnv`` of it."""
        return float(find_simulator(getattr(env, "base_env", env)).data.time)


register_family(GymnasiumFamily())
register_family(GymnasiumMuJoCoFamily())
