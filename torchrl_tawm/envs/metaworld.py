"""Meta-World v3 tasks, ready for :class:`~torchrl_tawm.VariableDtTransform`.

The TAWM paper's main results are on Meta-World, with its own convention for the
time step: **Δt is the MuJoCo timestep** (``model.opt.timestep``, 2.5 ms by
default). Meta-World integrates ``frame_skip = 5`` timesteps per raw
``env.step`` and TD-MPC2 repeats each action over two raw steps, so one decision
spans ``2 · 5 · Δt = 10·Δt`` of simulated time (25 ms at the default).

How a Δt reaches the simulator (:class:`MetaWorldDtAdapter`):

- ``Δt <= 2.5 ms``: the timestep is set to Δt;
- ``Δt > 2.5 ms``: each MuJoCo frame runs ``n = floor(Δt / 2.5 ms)`` steps at
  2.5 ms and one more at the remainder, so integration stays as stable as at the
  default while the frame spans exactly Δt.

Sub-stepping happens inside each MuJoCo frame, so a decision is always two raw
Meta-World steps and the hand's mocap target still moves by ``a · 0.01`` per raw
step, whatever Δt. The reset (Meta-World settles the hand for 50 frames) always
runs at the default timestep: the initial state does not depend on Δt.

:func:`make_metaworld_env` builds the bare TorchRL environment (the contract of
:mod:`torchrl_tawm.envs`: no Δt, no episode limit); the caller adds
``VariableDtTransform(sampler, max_steps=EPISODE_DECISIONS)``, whose ``adapter="auto"``
chooses :class:`MetaWorldDtAdapter`: the module registers the ``metaworld`` simulator family
(:class:`MetaWorldFamily`; the registry imports the module when it meets a Meta-World
simulator), which the recipe's ``env.kind=metaworld`` builds too.
"""

from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import metaworld  # noqa: F401  (registers the "Meta-World/..." Gymnasium ids)
import mujoco
import numpy as np
import torch
from metaworld.env_dict import ALL_V3_ENVIRONMENTS
from metaworld.sawyer_xyz_env import SawyerXYZEnv
from metaworld.wrappers import RandomTaskSelectWrapper
from torchrl.data import Categorical, Composite
from torchrl.data.utils import DEVICE_TYPING
from torchrl.envs import EnvBase, GymWrapper
from torchrl.envs.gym_like import default_info_dict_reader

from torchrl_tawm.adapters import DtAdapter
from torchrl_tawm.dt import DT_RTOL
from torchrl_tawm.envs.gym import GymnasiumMuJoCoFamily
from torchrl_tawm.simulators import find_simulator, register_family

__all__ = [
    "PAPER_TASKS",
    "EVAL_DTS",
    "DEFAULT_DT",
    "DT_RANGE",
    "ACTION_REPEAT",
    "EPISODE_DECISIONS",
    "MetaWorldDtAdapter",
    "MetaWorldDecisionWrapper",
    "MetaWorldFamily",
    "metaworld_task_id",
    "make_metaworld_env",
    "make_metaworld_gym_env",
    "make_metaworld_base_env",
    "simulated_time",
]

#: The nine Meta-World tasks of the TAWM paper.
PAPER_TASKS: tuple[str, ...] = (
    "assembly",
    "basketball",
    "box-close",
    "faucet-open",
    "hammer",
    "handle-pull",
    "lever-pull",
    "pick-out-of-hole",
    "sweep-into",
)
#: The paper's evaluation Δt on Meta-World, in seconds.
EVAL_DTS: tuple[float, ...] = (0.001, 0.0025, 0.005, 0.01, 0.02, 0.03, 0.05)
#: Meta-World's own MuJoCo timestep, in seconds.
DEFAULT_DT: float = 0.0025
#: The Δt :class:`MetaWorldDtAdapter` honours, in seconds.
DT_RANGE: tuple[float, float] = (0.0005, 0.1)
#: Raw Meta-World steps per decision (TD-MPC2's action repeat).
ACTION_REPEAT: int = 2
#: Decisions per episode (TD-MPC2's Meta-World episodes).
EPISODE_DECISIONS: int = 100

# Meta-World raises once its step count passes ``max_path_length`` (500); the caller ends
# episodes (VariableDtTransform's max_steps), so its limit is lifted out of the way.
_NO_LIMIT = sys.maxsize


def metaworld_task_id(task: str) -> str:
    """The Meta-World v3 id of ``task``: ``"assembly"`` and ``"assembly-v3"`` give ``"assembly-v3"``.

    Raises:
        ValueError: if Meta-World has no such v3 task; the message lists close matches.

    Examples:
        >>> from torchrl_tawm.envs.metaworld import metaworld_task_id
        >>> metaworld_task_id("box-close")
        'box-close-v3'
    """
    if not isinstance(task, str):
        raise TypeError(f"task must be a Meta-World task name (str), got {type(task).__name__}.")
    name = task.strip().lower()
    candidate = name if name.endswith("-v3") else f"{name}-v3"
    if candidate in ALL_V3_ENVIRONMENTS:
        return candidate
    names = sorted(key[: -len("-v3")] for key in ALL_V3_ENVIRONMENTS)
    stem = name.rsplit("-v", 1)[0] if "-v" in name else name
    close = difflib.get_close_matches(stem, names, n=5, cutoff=0.5)
    hint = (
        f" Close matches: {', '.join(close)}." if close else f" The tasks are: {', '.join(names)}."
    )
    raise ValueError(f"Meta-World has no v3 task {task!r}.{hint}")


class MetaWorldDtAdapter(DtAdapter):
    """Makes each MuJoCo frame of a Meta-World environment span Δt (the paper's convention).

    Δt is the simulator timestep. For ``Δt <= h`` (``h`` = the model's own
    timestep, 2.5 ms) ``model.opt.timestep`` is set to Δt. For ``Δt > h`` each
    frame runs ``n = floor(Δt / h)`` MuJoCo steps at ``h`` and one more at the
    remainder ``Δt - n·h`` (if any): the frame spans exactly Δt and no step is
    longer than ``h``. The adapter does this by replacing the bound
    environment's ``_step_mujoco_simulation`` on that instance only; a raw
    Meta-World step (``frame_skip = 5`` frames) then spans ``5·Δt`` and a
    decision of :class:`MetaWorldDecisionWrapper` (two raw steps) ``10·Δt``.

    Resets run at ``h`` whatever Δt, so the hand settles the same way for
    every Δt and episodes at different Δt start from the same distribution.

    Args:
        low (float, optional): the smallest Δt accepted, in seconds. Defaults to 0.5 ms.
        high (float, optional): the largest Δt accepted, in seconds. Defaults to 100 ms.

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from torchrl_tawm import FixedDt, VariableDtTransform
        >>> from torchrl_tawm.envs.metaworld import make_metaworld_env
        >>> env = TransformedEnv(
        ...     make_metaworld_env("reach", seed=0), VariableDtTransform(FixedDt(0.006))
        ... )
        >>> td = env.reset()
        >>> env.transform.adapter  # chosen by adapter="auto"
        MetaWorldDtAdapter(low=0.0005, high=0.1)
        >>> env.transform.adapter.frame_timesteps(0.006)
        [0.0025, 0.0025, 0.001]
    """

    name = "metaworld"

    def __init__(self, low: float = DT_RANGE[0], high: float = DT_RANGE[1]) -> None:
        super().__init__()
        if not 0 < low <= high:
            raise ValueError(f"expected 0 < low <= high, got low={low!r}, high={high!r}.")
        self._low = float(low)
        self._high = float(high)
        self.default_timestep: float = DEFAULT_DT
        self._frame: tuple[int, float, float] = (1, DEFAULT_DT, 0.0)
        self._resetting = False

    @classmethod
    def detect(cls, env: EnvBase) -> bool:
        return isinstance(find_simulator(env), SawyerXYZEnv)

    @property
    def low(self) -> float:
        return self._low

    @property
    def high(self) -> float:
        return self._high

    def range_message(self, value: float) -> str:
        """The range error in Meta-World's terms (milliseconds, the paper's range)."""
        return (
            f"Meta-World takes Δt (its MuJoCo timestep) in [{self.low * 1e3:g} ms, "
            f"{self.high * 1e3:g} ms], got {value * 1e3:g} ms; one decision spans 10·Δt. The "
            f"default is {DEFAULT_DT * 1e3:g} ms and the paper trains on [1 ms, 50 ms]."
        )

    def bind(self, env: EnvBase) -> None:
        super().bind(env)
        sim = self.sim
        if not isinstance(sim, SawyerXYZEnv):
            raise TypeError(
                f"MetaWorldDtAdapter drives Meta-World environments (SawyerXYZEnv), got "
                f"{type(sim).__name__}; build the environment with make_metaworld_env(task)."
            )
        previous = sim.__dict__.get("_tawm_dt_adapter")
        if previous is not None and previous is not self:
            raise RuntimeError(
                "This Meta-World environment is already driven by another MetaWorldDtAdapter; "
                "use one VariableDtTransform per environment."
            )
        # The timestep Meta-World ships with is the one its authors found stable.
        self.default_timestep = float(sim.model.opt.timestep)
        self._frame = (1, self.default_timestep, 0.0)
        if previous is None:
            sim.__dict__["_tawm_dt_adapter"] = self
            sim.__dict__["_step_mujoco_simulation"] = self._step_simulation
            sim.__dict__["reset"] = self._wrap_reset(type(sim).reset.__get__(sim))

    def frame_timesteps(self, dt: float) -> list[float]:
        """The MuJoCo timesteps that make up one frame of ``dt`` seconds.

        Examples:
            >>> from torchrl_tawm.envs.metaworld import MetaWorldDtAdapter
            >>> MetaWorldDtAdapter().frame_timesteps(0.001)
            [0.001]
            >>> len(MetaWorldDtAdapter().frame_timesteps(0.05))
            20
        """
        n, h, r = self._plan(dt)
        return [h] * n + ([r] if r > 0 else [])

    def _plan(self, dt: float) -> tuple[int, float, float]:
        h = self.default_timestep
        # Δt arrives as float32: a relative slack of DT_RTOL keeps 50 ms at 20 steps of
        # 2.5 ms instead of 19 and a sliver, and the default at exactly h.
        if abs(dt - h) <= h * DT_RTOL:
            return 1, h, 0.0
        if dt < h:
            return 1, dt, 0.0
        n = math.floor(dt / h * (1 + DT_RTOL))
        remainder = dt - n * h
        return n, h, remainder if remainder > h * 1e-5 else 0.0

    def apply(self, dt: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        value = self._scalar(dt, mask)
        if value is not None:
            self._frame = self._plan(value)
            self.sim.model.opt.timestep = self._frame[1]

    # -- what replaces the environment's own methods --------------------------------
    def _step_simulation(self, ctrl: Any, n_frames: int) -> None:
        # gymnasium's MujocoEnv._step_mujoco_simulation, with each frame spanning Δt.
        model, data = self.sim.model, self.sim.data
        data.ctrl[:] = ctrl
        n, h, r = (1, self.default_timestep, 0.0) if self._resetting else self._frame
        model.opt.timestep = h
        if r == 0.0:
            mujoco.mj_step(model, data, nstep=n * n_frames)
        else:
            for _ in range(n_frames):
                mujoco.mj_step(model, data, nstep=n)
                model.opt.timestep = r
                mujoco.mj_step(model, data)
                model.opt.timestep = h
        mujoco.mj_rnePostConstraint(model, data)

    def _wrap_reset(self, reset):
        def reset_at_default_timestep(*args, **kwargs):
            self._resetting = True
            try:
                return reset(*args, **kwargs)
            finally:
                self._resetting = False
                self.sim.model.opt.timestep = self._frame[1]

        return reset_at_default_timestep


class MetaWorldDecisionWrapper(gym.Wrapper):
    """One decision of a Meta-World MT1 environment, as TD-MPC2 takes it.

    - **Action repeat**: each action is applied for ``action_repeat`` raw steps
      (2, TD-MPC2's); the reward is their **sum** (TD-MPC2's convention) and the
      info is the last raw step's.
    - **Goals re-randomized at each reset** (as TD-MPC2): the MT1 environment's
      task is set once, then every reset draws a fresh goal and object placement
      from the environment's own (seeded) random generator, instead of picking
      one of MT1's 50 pre-drawn goals.
    - **Observations** are float32 and clipped to Meta-World's observation space
      at reset as well (Meta-World clips them only when stepping), and the
      declared observation space is the fully observable one, whose goal bounds
      are the task's goal space (the MT1 environment declares ``low == high == 0``
      there although its goals vary).
    - ``info["success"]`` is a boolean array of shape ``(1,)``, also at reset (``False``).
    - Meta-World's own step limit (``max_path_length``, 500) and the
      ``TimeLimit`` are lifted: episodes are ended by the caller
      (``VariableDtTransform(sampler, max_steps=EPISODE_DECISIONS)``, or a TorchRL
      :class:`~torchrl.envs.StepCounter`).

    Args:
        env (gym.Env): a ``gymnasium.make("Meta-World/MT1", env_name=...)`` environment.
        action_repeat (int, optional): raw steps per decision. Defaults to 2.

    Examples:
        >>> from torchrl_tawm.envs.metaworld import MetaWorldDecisionWrapper, make_metaworld_gym_env
        >>> env = make_metaworld_gym_env("reach", seed=0)
        >>> isinstance(env, MetaWorldDecisionWrapper), env.action_repeat
        (True, 2)
        >>> obs, info = env.reset(seed=0)
        >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        >>> obs.dtype, info["success"].shape, terminated, truncated
        (dtype('float32'), (1,), False, False)
    """

    def __init__(self, env: gym.Env, action_repeat: int = ACTION_REPEAT) -> None:
        super().__init__(env)
        if int(action_repeat) != action_repeat or action_repeat < 1:
            raise ValueError(f"action_repeat must be a positive integer, got {action_repeat!r}.")
        self.action_repeat = int(action_repeat)
        sim = env.unwrapped
        if not isinstance(sim, SawyerXYZEnv):
            raise TypeError(
                f"MetaWorldDecisionWrapper wraps a Meta-World environment, got {type(sim).__name__}."
            )
        # Set the task once (its kinematics), then let every reset draw a new goal.
        layer = env
        while not isinstance(layer, RandomTaskSelectWrapper):
            if not isinstance(layer, gym.Wrapper):
                raise TypeError(
                    "MetaWorldDecisionWrapper expects a 'Meta-World/MT1' environment "
                    "(with its RandomTaskSelectWrapper)."
                )
            layer = layer.env
        layer._set_random_task()
        layer.toggle_sample_tasks_on_reset(False)
        sim._freeze_rand_vec = False
        sim.seeded_rand_vec = True
        # Lift Meta-World's step limit and the TimeLimit: the caller ends episodes.
        sim.max_path_length = _NO_LIMIT
        layer = env
        while isinstance(layer, gym.Wrapper):
            if isinstance(layer, gym.wrappers.TimeLimit):
                layer._max_episode_steps = _NO_LIMIT
            layer = layer.env
        space = sim.sawyer_observation_space
        self._obs_low, self._obs_high = space.low, space.high
        self.observation_space = gym.spaces.Box(
            space.low.astype(np.float32), space.high.astype(np.float32), dtype=np.float32
        )

    def _observation(self, obs: np.ndarray) -> np.ndarray:
        return np.clip(obs, self._obs_low, self._obs_high).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            # Meta-World ignores reset(seed=...): seed its generators directly.
            self.env.unwrapped.seed(seed)
        obs, info = self.env.reset(seed=seed, options=options)
        info = dict(info)
        info["success"] = np.zeros(1, dtype=bool)
        return self._observation(obs), info

    def step(self, action):
        if not np.isfinite(action).all():  # MuJoCo would only log "simulation is unstable"
            raise ValueError(
                f"{type(self).__name__}: the action contains NaN or infinite values: "
                f"{np.asarray(action).tolist()}."
            )
        total = 0.0
        for _ in range(self.action_repeat):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += float(reward)
            if terminated or truncated:
                break
        info = dict(info)
        info["success"] = np.array([bool(info.get("success", False))])
        return self._observation(obs), total, terminated, truncated, info


def make_metaworld_gym_env(
    task: str, seed: int | None = None, *, action_repeat: int = ACTION_REPEAT
) -> MetaWorldDecisionWrapper:
    """Gymnasium's ``Meta-World/MT1`` for ``task``, taken one decision at a time.

    This is the Gymnasium environment inside :func:`make_metaworld_env`: see
    :class:`MetaWorldDecisionWrapper`. Δt is not varied here.

    Examples:
        >>> from torchrl_tawm.envs.metaworld import make_metaworld_gym_env
        >>> env = make_metaworld_gym_env("reach", seed=0)
        >>> obs, info = env.reset(seed=0)
        >>> obs.dtype, info["success"]
        (dtype('float32'), array([False]))
    """
    task_id = metaworld_task_id(task)
    # Goals are re-drawn at every reset, so MT1's 50 pre-drawn goals would go unused:
    # draw one (a quarter of the construction time of 50). Meta-World's entry point
    # keeps num_goals in a module global; it is restored for other MT1 users.
    n_goals = metaworld._N_GOALS
    try:
        gym_env = gym.make(
            "Meta-World/MT1", env_name=task_id, seed=seed, num_goals=1, disable_env_checker=True
        )
    finally:
        metaworld._N_GOALS = n_goals
    return MetaWorldDecisionWrapper(gym_env, action_repeat=action_repeat)


def make_metaworld_base_env(
    task: str,
    seed: int | None = None,
    *,
    action_repeat: int = ACTION_REPEAT,
    device: torch.device | str | None = None,
) -> GymWrapper:
    """:func:`make_metaworld_env` without its ``env.set_seed(seed)``.

    A :class:`~torchrl.envs.GymWrapper` around :func:`make_metaworld_gym_env`
    that reads ``info["success"]`` into ``"success"`` (bool, shape ``[1]``);
    ``seed`` only seeds Meta-World's construction (``gymnasium.make(..., seed=seed)``).

    Examples:
        >>> from torchrl_tawm.envs.metaworld import make_metaworld_base_env
        >>> base = make_metaworld_base_env("reach", seed=0)
        >>> base.reset()["success"]
        tensor([False])
    """
    base = GymWrapper(
        make_metaworld_gym_env(task, seed, action_repeat=action_repeat), device=device
    )
    base.set_info_dict_reader(
        default_info_dict_reader(
            ["success"], spec=Composite(success=Categorical(2, shape=(1,), dtype=torch.bool))
        )
    )
    return base


def make_metaworld_env(
    task: str,
    *,
    seed: int | None = None,
    device: torch.device | str | None = None,
    action_repeat: int = ACTION_REPEAT,
) -> GymWrapper:
    """A Meta-World v3 task as a bare TorchRL environment, ready for the Δt transform.

    The environment is Gymnasium's ``Meta-World/MT1`` for ``task``, with goals
    re-randomized at each reset and two action repeats per decision (see
    :class:`MetaWorldDecisionWrapper`), wrapped by :class:`~torchrl.envs.GymWrapper`.
    As every factory of :mod:`torchrl_tawm.envs`, it returns the simulator alone: no
    ``"dt"``, no :class:`~torchrl.envs.StepCounter`, no episode limit. Wrap it with
    ``VariableDtTransform(sampler, max_steps=EPISODE_DECISIONS)``: its ``adapter="auto"``
    chooses :class:`MetaWorldDtAdapter`, which refuses a sampler that can draw Δt outside
    [0.5 ms, 100 ms] (:data:`DT_RANGE`), and ``max_steps`` ends the episodes after TD-MPC2's
    100 decisions.

    The tensordict holds:

    - ``"observation"``: float32, shape ``[39]``, inside ``env.observation_spec``;
    - ``"success"`` (under ``"next"``): bool ``[1]``, Meta-World's
      ``info["success"]`` after the decision. The episode's success, as TD-MPC2
      reports it, is its value at the last step;
    - ``"reward"``: the sum of the two raw Meta-World rewards.

    Under the transform, ``"dt"`` is the MuJoCo timestep of the episode (float32 ``[1]``,
    seconds); one decision spans ``10·Δt`` of simulated time.

    Args:
        task (str): a Meta-World v3 task, with or without ``-v3``, e.g. ``"assembly"``.

    Keyword Args:
        seed (int, optional): seeds Meta-World's goals and the environment
            (``env.set_seed(seed)``). Defaults to ``None`` (unseeded). Seed the
            transformed environment too (``env.set_seed(seed)``) to seed the Δt sampler.
        device (torch.device, optional): the device of the tensordicts. Defaults to CPU.
        action_repeat (int, optional): raw Meta-World steps per decision. Defaults to 2.

    Raises:
        ValueError: for a task Meta-World does not have (the message lists close matches).

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from torchrl.envs.utils import check_env_specs
        >>> from torchrl_tawm import FixedDt, VariableDtTransform
        >>> from torchrl_tawm.envs.metaworld import EPISODE_DECISIONS, make_metaworld_env
        >>> base = make_metaworld_env("assembly", seed=0)
        >>> "dt" in base.observation_spec.keys()
        False
        >>> env = TransformedEnv(
        ...     base, VariableDtTransform(FixedDt(0.01), max_steps=EPISODE_DECISIONS)
        ... )
        >>> check_env_specs(env)
        >>> td = env.rollout(1000)
        >>> td.shape, td["dt"][0].item(), bool(td["next", "truncated"][-1])
        (torch.Size([100]), 0.009999999776482582, True)
        >>> success = td["next", "success"][-1]  # the episode's success
    """
    task_id = metaworld_task_id(task)
    env = make_metaworld_base_env(task_id, seed=seed, action_repeat=action_repeat, device=device)
    if seed is not None:
        env.set_seed(seed)
    return env


def simulated_time(env: EnvBase) -> float:
    """The MuJoCo clock (``data.time``, seconds) of a :func:`make_metaworld_env` environment.

    ``env`` may be the bare environment or a :class:`~torchrl.envs.TransformedEnv` of it.

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from torchrl_tawm import FixedDt, VariableDtTransform
        >>> from torchrl_tawm.envs.metaworld import make_metaworld_env, simulated_time
        >>> env = TransformedEnv(
        ...     make_metaworld_env("reach", seed=0), VariableDtTransform(FixedDt(0.005))
        ... )
        >>> td = env.reset()
        >>> start = simulated_time(env)
        >>> _ = env.rollout(3, auto_reset=False, tensordict=td)
        >>> round(simulated_time(env) - start, 6)  # 3 decisions of 10 frames of 5 ms
        0.15
    """
    return _FAMILY.simulated_time(env)


class MetaWorldFamily(GymnasiumMuJoCoFamily):
    """Meta-World's v3 tasks as a simulator family (``metaworld``).

    A Gymnasium MuJoCo environment (its checkpoint state and clock are
    :class:`~torchrl_tawm.envs.gym.GymnasiumMuJoCoFamily`'s), with its own adapter and factory:

    - **Recognises** an environment whose simulator is Meta-World's ``SawyerXYZEnv``;
    - **adapter**: :class:`MetaWorldDtAdapter` (Δt is the MuJoCo timestep);
    - **factory**: :func:`make_metaworld_env` of ``settings["task"]`` with
      ``settings["action_repeat"]`` (default :data:`ACTION_REPEAT`);
    - **clock**: :func:`simulated_time`.

    Examples:
        >>> from torchrl_tawm.simulators import family_named, family_of
        >>> env = family_named("metaworld").make_env({"task": "reach"}, seed=0)
        >>> family_of(env).name, family_of(env).adapter(env)
        ('metaworld', MetaWorldDtAdapter(unbound))
    """

    name = "metaworld"
    priority = 20  # above gym-mujoco (10): a Meta-World environment is MuJoCo too
    adapter_class = MetaWorldDtAdapter

    def _make_env(
        self, settings: Mapping[str, Any], seed: int | None, device: DEVICE_TYPING | None, n: int
    ) -> EnvBase:
        repeat = int(settings.get("action_repeat", ACTION_REPEAT))
        return make_metaworld_env(settings["task"], seed=seed, device=device, action_repeat=repeat)


_FAMILY = register_family(MetaWorldFamily())
