"""DeepMind Control Suite tasks through TorchRL's ``DMControlEnv``, ready for the Δt transform.

**Δt is the control interval**: the simulated time between two decisions, in seconds. A
task of the suite ships a physics timestep ``h`` (``physics.model.opt.timestep``: 10 ms for
cartpole, 2.5 ms for walker) and a control timestep (``control_timestep``: 10 ms for
cartpole, 25 ms for walker), which is the Δt of every published DMC result (times the
action repeat; TD-MPC2 repeats each action twice, :data:`ACTION_REPEAT`).

How a Δt reaches the simulator (:class:`DMControlDtAdapter`): one decision of dm_control's
``Environment.step`` sets the action once, then integrates ``n = floor(Δt / h)`` physics
steps at ``h`` and, if the remainder ``Δt - n·h`` exceeds ``DT_RTOL·h``, one more step at the
remainder. The decision spans exactly Δt, no step is longer than ``h`` (the timestep the
task's authors found stable), and the observation and reward of the decision are the ones
after the whole Δt. At the default Δt this is dm_control's own step, bit for bit.

- **Range**: ``[h / 10, 20 × control_timestep]`` by default (1 ms to 200 ms for cartpole);
  a sampler that can draw outside it is refused at the first reset, naming the range.
- **Time limit lifted**: dm_control ends an episode after a number of *control steps*
  (1000 for every suite task); at another Δt that number means another span of time, so the
  limit is lifted and episodes are ended in physical time by
  ``VariableDtTransform(sampler, max_time=default_episode_time(domain, task))``.
- **Resets run at** ``h``, whatever Δt: episodes at every Δt start from the same state
  distribution.

:func:`make_dmc_env` builds the bare environment of the package's contract (see
:mod:`torchrl_tawm.envs`): a :class:`FlatDMControlEnv` (TorchRL's ``DMControlEnv`` with the
task's observations in one ``"observation"`` vector and actions in [-1, 1]), no ``"dt"``, no
step counter, no episode limit. The module registers the ``dmc`` simulator family
(:class:`DMControlFamily`): ``adapter="auto"`` chooses :class:`DMControlDtAdapter` (the
registry imports this module when it meets a dm_control simulator, :mod:`torchrl_tawm.envs`
on first use of one of its names), and the recipe's ``env.kind=dmc`` builds
:func:`make_dmc_env`.

Only the suite's ``dm_control.rl.control.Environment`` tasks are covered; ``composer``
environments (locomotion, manipulation) step their physics another way.
"""

from __future__ import annotations

import difflib
import functools
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import torch
from dm_control import suite
from dm_control.mujoco import Physics as MjPhysics
from dm_control.rl import control
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.data.utils import DEVICE_TYPING, numpy_to_torch_dtype_dict
from torchrl.envs import DMControlEnv, EnvBase
from torchrl.envs.batched_envs import BatchedEnvBase

from torchrl_tawm.adapters import DtAdapter
from torchrl_tawm.dt import DT_RTOL, check_positive_int
from torchrl_tawm.mujoco_state import load_mujoco_integration_state, mujoco_integration_state
from torchrl_tawm.simulators import SimulatorFamily, register_family

__all__ = [
    "ACTION_REPEAT",
    "TRAIN_DT_FACTORS",
    "EVAL_DT_FACTORS",
    "DMControlDtAdapter",
    "DMControlFamily",
    "FlatDMControlEnv",
    "make_dmc_env",
    "physics_timestep",
    "default_control_timestep",
    "default_episode_time",
    "recipe_dts",
    "simulated_time",
]

#: TD-MPC2's action repeat on DMC: the baseline's Δt is ``ACTION_REPEAT × control_timestep``.
ACTION_REPEAT: int = 2
#: The TAWM training range, as multiples of the baseline's Δt (0.5× to 8×).
TRAIN_DT_FACTORS: tuple[float, float] = (0.5, 8.0)
#: The evaluation grid, as multiples of the baseline's Δt (octaves across the training range).
EVAL_DT_FACTORS: tuple[float, ...] = (0.5, 1.0, 2.0, 4.0, 8.0)

_INF = float("inf")


def _check_task(domain: str, task: str) -> None:
    """Raise a ``ValueError`` unless dm_control's suite has ``domain``/``task``."""
    if (domain, task) in suite.ALL_TASKS:
        return
    domains = sorted({name for name, _ in suite.ALL_TASKS})
    if domain in domains:
        tasks = sorted(name for dom, name in suite.ALL_TASKS if dom == domain)
        raise ValueError(
            f"dm_control's {domain!r} domain has no task {task!r}; its tasks are: "
            f"{', '.join(tasks)}."
        )
    close = difflib.get_close_matches(str(domain), domains, n=3, cutoff=0.5)
    hint = f"Close matches: {', '.join(close)}." if close else f"The domains: {', '.join(domains)}."
    raise ValueError(f"dm_control's suite has no domain {domain!r}. {hint}")


@functools.cache
def _task_timing(domain: str, task: str) -> tuple[float, float, float]:
    """``(physics timestep, control timestep, time limit)`` of a task as dm_control ships it."""
    _check_task(domain, task)
    env = suite.load(domain, task)
    h = float(env.physics.model.opt.timestep)
    control_dt = float(env.control_timestep())
    return h, control_dt, float(env._step_limit * control_dt)


def physics_timestep(domain: str, task: str) -> float:
    """The task's physics timestep ``h`` (``physics.model.opt.timestep``), in seconds.

    Examples:
        >>> from torchrl_tawm.envs.dmc import physics_timestep
        >>> physics_timestep("walker", "walk")
        0.0025
    """
    return _task_timing(domain, task)[0]


def default_control_timestep(domain: str, task: str) -> float:
    """The task's control timestep (dm_control's ``control_timestep()``), in seconds.

    Times the action repeat (:data:`ACTION_REPEAT` for TD-MPC2), it is the baseline's Δt.

    Examples:
        >>> from torchrl_tawm.envs.dmc import default_control_timestep
        >>> default_control_timestep("cartpole", "swingup"), default_control_timestep("walker", "walk")
        (0.01, 0.025)
    """
    return _task_timing(domain, task)[1]


def default_episode_time(domain: str, task: str) -> float:
    """dm_control's episode length for the task, in seconds (its step limit × control timestep).

    Pass it as ``VariableDtTransform(sampler, max_time=...)``: episodes then cover the same span
    of simulated time at every Δt.

    Examples:
        >>> from torchrl_tawm.envs.dmc import default_episode_time
        >>> default_episode_time("cartpole", "swingup"), default_episode_time("walker", "walk")
        (10.0, 25.0)
    """
    return _task_timing(domain, task)[2]


def _round(value: float) -> float:
    return float(f"{value:.12g}")  # 8 × 0.02 is 0.16, not 0.16000000000000003


def recipe_dts(domain: str, task: str, *, action_repeat: int = ACTION_REPEAT) -> dict[str, Any]:
    """The Δt of a study on a task: the baseline's, the TAWM training range and the evaluation grid.

    ``default_dt`` is the control timestep times ``action_repeat``; the range is
    :data:`TRAIN_DT_FACTORS` and the grid :data:`EVAL_DT_FACTORS` times it (see ``docs/dmc.md``).

    Examples:
        >>> from torchrl_tawm.envs.dmc import recipe_dts
        >>> recipe_dts("cartpole", "swingup")
        {'default_dt': 0.02, 'dt_min': 0.01, 'dt_max': 0.16, 'eval_dts': [0.01, 0.02, 0.04, 0.08, 0.16]}
    """
    check_positive_int("action_repeat", action_repeat)
    default = default_control_timestep(domain, task) * action_repeat
    return {
        "default_dt": _round(default),
        "dt_min": _round(TRAIN_DT_FACTORS[0] * default),
        "dt_max": _round(TRAIN_DT_FACTORS[1] * default),
        "eval_dts": [_round(factor * default) for factor in EVAL_DT_FACTORS],
    }


def _dm_environment(env: EnvBase) -> control.Environment | None:
    """The dm_control ``Environment`` inside a TorchRL environment, or ``None``."""
    if isinstance(env, BatchedEnvBase):
        return None
    inner = env.__dict__.get("_env")
    # a pixels.Wrapper (from_pixels=True) keeps the control.Environment in its own _env
    for _ in range(4):
        if isinstance(inner, control.Environment):
            return inner if isinstance(inner.physics, MjPhysics) else None
        inner = getattr(inner, "_env", None)
    return None


def _lift_time_limit(dm_env: control.Environment) -> None:
    # dm_control counts control steps of its default control timestep (1000 for the suite);
    # episodes are ended in physical time by VariableDtTransform(max_time=...) instead.
    dm_env._step_limit = _INF


class DMControlDtAdapter(DtAdapter):
    """Makes one decision of a dm_control task span Δt, at the task's own physics timestep.

    With the task's physics timestep ``h``, a decision of Δt runs ``n = floor(Δt / h)`` physics
    steps at ``h`` and, when the remainder ``r = Δt - n·h`` exceeds ``DT_RTOL·h``
    (:data:`~torchrl_tawm.dt.DT_RTOL`, the float32 rounding of Δt), one more at ``r``: the decision
    spans exactly Δt and no step is longer than ``h``. A Δt below ``h`` is one step at Δt.

    The sub-steps happen inside dm_control's ``Environment.step``: the adapter replaces, on the
    bound instances only, the environment's ``step`` (to mark the decision) and its physics'
    ``step`` (to run the decision's steps instead of the default ``n_sub_steps``). The action is
    set once per decision and held; the task's ``after_step``, reward and observation come after
    the whole Δt. Each step is MuJoCo's step at its own timestep: around the remainder step the
    adapter recomputes MuJoCo's position and velocity stage (``mj_step1``), which
    dm_control's legacy stepping otherwise carries over from the previous step, so that the
    constraint parameters that depend on the timestep follow it. Between decisions the model is at
    ``h``, so resets, and any physics step a task takes outside a decision, run at ``h``.

    Binding lifts dm_control's time limit (a count of control steps): end episodes with
    ``VariableDtTransform(sampler, max_time=default_episode_time(domain, task))``.

    Args:
        low (float, optional): the smallest Δt accepted, in seconds. Defaults to ``h / 10``.
        high (float, optional): the largest Δt accepted, in seconds. Defaults to 20 times the
            task's control timestep.

    Examples:
        >>> import torch
        >>> from torchrl.envs import TransformedEnv
        >>> from torchrl_tawm import FixedDt, VariableDtTransform
        >>> from torchrl_tawm.envs.dmc import make_dmc_env, simulated_time
        >>> env = TransformedEnv(
        ...     make_dmc_env("cartpole", "swingup", seed=0), VariableDtTransform(FixedDt(0.025))
        ... )
        >>> td = env.rollout(4)
        >>> env.transform.adapter  # chosen by adapter="auto"; h = 10 ms, control timestep 10 ms
        DMControlDtAdapter(low=0.001, high=0.2)
        >>> env.transform.adapter.substep_timesteps(0.025)
        [0.01, 0.01, 0.005000000000000001]
        >>> round(simulated_time(env), 6)  # 4 decisions of 25 ms (float32)
        0.1
    """

    name = "dm-control"

    #: The default ``low`` as a fraction of the physics timestep.
    low_fraction: ClassVar[float] = 0.1
    #: The default ``high`` as a multiple of the control timestep.
    high_multiple: ClassVar[float] = 20.0

    def __init__(self, low: float | None = None, high: float | None = None) -> None:
        super().__init__()
        for label, value in (("low", low), ("high", high)):
            if value is not None and (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value <= 0
            ):
                raise ValueError(f"{label} must be a positive number of seconds, got {value!r}.")
        if low is not None and high is not None and low > high:
            raise ValueError(f"expected low <= high, got low={low!r}, high={high!r}.")
        self._low_arg = None if low is None else float(low)
        self._high_arg = None if high is None else float(high)
        self._reset_binding()

    def _reset_binding(self) -> None:
        self.dm_env: control.Environment | None = None
        self.physics: MjPhysics | None = None
        self.physics_timestep: float | None = None
        self.control_timestep: float | None = None
        self._plan: tuple[int, float] = (1, 0.0)
        self._in_decision = False
        self._env_step = None
        self._physics_step = None

    @classmethod
    def detect(cls, env: EnvBase) -> bool:
        return _dm_environment(env) is not None

    def unbound_copy(self) -> DMControlDtAdapter:
        clone = super().unbound_copy()
        clone._reset_binding()
        return clone

    # ------------------------------------------------------------------ range
    def _require_bound(self) -> None:
        if self.physics_timestep is None:
            raise RuntimeError(
                "DMControlDtAdapter's default range follows the task's timesteps: bind it to an "
                "environment first (VariableDtTransform does it at the first reset)."
            )

    @property
    def low(self) -> float:
        if self._low_arg is not None:
            return self._low_arg
        self._require_bound()
        return _round(self.physics_timestep * self.low_fraction)

    @property
    def high(self) -> float:
        if self._high_arg is not None:
            return self._high_arg
        self._require_bound()
        return _round(self.control_timestep * self.high_multiple)

    def range_message(self, value: float) -> str:
        """The range error in dm_control's terms: the task, its timesteps, and where the bounds come from."""
        env = self.env
        task = (
            f"{env.env_name}-{env.task_name}"
            if hasattr(env, "env_name") and hasattr(env, "task_name")
            else "this dm_control task"
        )
        low = f"{self.low:g} s" + (
            f" (a tenth of the physics timestep {self.physics_timestep:g} s)"
            if self._low_arg is None
            else ""
        )
        high = f"{self.high:g} s" + (
            f" (20 times the control timestep {self.control_timestep:g} s)"
            if self._high_arg is None
            else ""
        )
        return (
            f"{task} takes Δt (the control interval) from {low} to {high}, got {value:g} s. "
            "Draw Δt inside that range, or pass DMControlDtAdapter(low=..., high=...)."
        )

    # ------------------------------------------------------------------ binding
    def bind(self, env: EnvBase) -> None:
        dm_env = _dm_environment(env)
        if dm_env is None:
            raise TypeError(
                f"DMControlDtAdapter drives a dm_control suite task (a TorchRL DMControlEnv or "
                f"DMControlWrapper of a dm_control.rl.control.Environment), got "
                f"{type(env).__name__}; build one with make_dmc_env(domain, task)."
            )
        previous = dm_env.__dict__.get("_tawm_dt_adapter")
        if previous is not None and previous is not self:
            raise RuntimeError(
                "This dm_control environment is already driven by another DMControlDtAdapter; "
                "use one VariableDtTransform per environment."
            )
        super().bind(env)
        if previous is self:
            return
        physics = dm_env.physics
        self.dm_env = dm_env
        self.physics = physics
        # The timesteps the task ships with: its authors' stable h and its control interval.
        self.physics_timestep = float(physics.model.opt.timestep)
        self.control_timestep = float(dm_env.control_timestep())
        self._plan = (int(dm_env._n_sub_steps), 0.0)
        self._env_step = dm_env.step
        self._physics_step = physics.step
        dm_env.__dict__["_tawm_dt_adapter"] = self
        dm_env.__dict__["step"] = self._decision
        physics.__dict__["step"] = self._step_physics
        _lift_time_limit(dm_env)

    # ------------------------------------------------------------------ Δt
    def substep_timesteps(self, dt: float) -> list[float]:
        """The physics timesteps that make up one decision of ``dt`` seconds.

        Examples:
            >>> from torchrl_tawm.envs.dmc import make_dmc_env
            >>> adapter = DMControlDtAdapter()
            >>> adapter.bind(make_dmc_env("walker", "walk"))
            >>> adapter.substep_timesteps(0.005), adapter.substep_timesteps(0.001)
            ([0.0025, 0.0025], [0.001])
        """
        n, remainder = self._split(dt)
        return [self.physics_timestep] * n + ([remainder] if remainder else [])

    def _split(self, dt: float) -> tuple[int, float]:
        self._require_bound()
        h = self.physics_timestep
        # Δt arrives as float32: the slack keeps 0.03 s at three steps of 10 ms, not two and a
        # remainder of 10 ms less a rounding error.
        n = math.floor(dt / h * (1 + DT_RTOL))
        remainder = dt - n * h
        if remainder <= DT_RTOL * h:
            remainder = 0.0
        if n == 0 and remainder == 0.0:  # a Δt below DT_RTOL·h (only with a low set by hand)
            remainder = dt
        return n, remainder

    def apply(self, dt: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        value = self._scalar(dt, mask)
        if value is not None:
            self._plan = self._split(value)

    # ------------------------------------------------------------------ what replaces dm_control's steps
    def _decision(self, action: Any):
        # dm_control's Environment.step; the physics step it makes is the decision's.
        if self.dm_env._reset_next_step:  # dm_control resets instead of stepping
            return self._env_step(action)
        self._in_decision = True
        try:
            return self._env_step(action)
        finally:
            self._in_decision = False

    def _step_physics(self, nstep: int = 1) -> None:
        if not self._in_decision:  # a reset's or a task's own step: as dm_control asks, at h
            return self._physics_step(nstep)
        self._in_decision = False  # physics steps a task makes later in the decision run as asked
        n, remainder = self._plan
        h = self.physics_timestep
        try:
            if n:
                self._physics_step(n)
            if remainder:
                self._set_timestep(remainder)
                self._physics_step(1)
                self._set_timestep(h)
        finally:
            self.physics.model.opt.timestep = h  # also if MuJoCo raised mid-decision

    def _set_timestep(self, timestep: float) -> None:
        physics = self.physics
        physics.model.opt.timestep = timestep
        # dm_control's legacy step finishes the previous step's mj_step1 with mj_step2: redo the
        # position/velocity stage at the new timestep (RK4's mj_step recomputes it itself).
        # Checked as dm_control checks its own steps: a diverged state raises PhysicsError.
        if physics.legacy_step and physics.model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
            with physics.check_invalid_state():
                mujoco.mj_step1(physics.model.ptr, physics.data.ptr)


class FlatDMControlEnv(DMControlEnv):
    """TorchRL's :class:`~torchrl.envs.DMControlEnv` with one observation vector and actions in [-1, 1].

    - ``"observation"``: the task's observations concatenated in dm_control's order (as its
      ``flat_observation`` does), float64 like dm_control's; the recipe's ``DoubleToFloat``
      casts it.
    - ``"action"``: in [-1, 1]; a task whose bounds differ (quadruped, lqr) gets the action
      mapped affinely onto its bounds (as dm_control's ``action_scale.Wrapper``).

    Everything else is ``DMControlEnv``'s (same arguments; use :func:`make_dmc_env`).

    Examples:
        >>> from torchrl_tawm.envs.dmc import FlatDMControlEnv
        >>> env = FlatDMControlEnv("walker", "walk")
        >>> env.observation_spec["observation"].shape  # orientations 14, height 1, velocity 9
        torch.Size([24])
    """

    def _build_env(self, env_name: str, task_name: str, _seed: int | None = None, **kwargs):
        if kwargs.get("from_pixels"):
            raise ValueError(
                "FlatDMControlEnv flattens state observations; for pixels use TorchRL's "
                "DMControlEnv(domain, task, from_pixels=True)."
            )
        return super()._build_env(env_name, task_name, _seed=_seed, **kwargs)

    def simulator_state(self) -> dict[str, Any]:
        """What the next decisions depend on: MuJoCo's integration state and dm_control's counters.

        :meth:`load_simulator_state` of a copy of the same task continues the episode in
        progress bit for bit (the recipe's checkpoints keep it); the physics timestep is the
        adapter's, which applies the Δt in force again.
        """
        dm_env = _dm_environment(self)
        physics = dm_env.physics
        return {
            "physics": mujoco_integration_state(physics.model.ptr, physics.data.ptr),
            "step_count": dm_env._step_count,
            "reset_next_step": dm_env._reset_next_step,
            "task_random": dm_env.task.random.get_state(),
        }

    def load_simulator_state(self, state: dict[str, Any]) -> None:
        """Continue from what :meth:`simulator_state` returned."""
        dm_env = _dm_environment(self)
        physics = dm_env.physics
        load_mujoco_integration_state(physics.model.ptr, physics.data.ptr, state["physics"])
        # dm_control steps leave the position- and velocity-derived quantities up to date
        physics.forward()
        dm_env._step_count = state["step_count"]
        dm_env._reset_next_step = state["reset_next_step"]
        dm_env.task.random.set_state(state["task_random"])

    def _make_specs(self, env: Any) -> None:
        super()._make_specs(env)
        specs = env.observation_spec()
        size = sum(math.prod(spec.shape) for spec in specs.values())
        dtype = np.result_type(*(spec.dtype for spec in specs.values()))
        self.observation_spec = Composite(
            observation=Unbounded(
                shape=(size,), dtype=numpy_to_torch_dtype_dict[dtype], device=self.device
            ),
            device=self.device,
        )
        action = env.action_spec()
        low = np.broadcast_to(np.asarray(action.minimum, np.float64), action.shape)
        high = np.broadcast_to(np.asarray(action.maximum, np.float64), action.shape)
        self._action_bounds = None if (low == -1).all() and (high == 1).all() else (low, high)
        if self._action_bounds is not None:
            self.action_spec = Bounded(
                low=-1.0,
                high=1.0,
                shape=self.action_spec.shape,
                dtype=self.action_spec.dtype,
                device=self.device,
            )

    def read_obs(self, observations: dict[str, Any]) -> dict[str, Any]:
        flat = np.concatenate([np.asarray(value).ravel() for value in observations.values()])
        return super().read_obs({"observation": flat})

    def read_action(self, action: torch.Tensor) -> np.ndarray:
        action = super().read_action(action)
        if self._action_bounds is not None:
            low, high = self._action_bounds
            action = low + (np.asarray(action, np.float64) + 1.0) * 0.5 * (high - low)
        return action


def make_dmc_env(
    domain: str,
    task: str,
    *,
    seed: int | None = None,
    device: torch.device | str | None = None,
) -> FlatDMControlEnv:
    """A dm_control suite task as a bare TorchRL environment, ready for the Δt transform.

    As every factory of :mod:`torchrl_tawm.envs`, it returns the simulator alone: no ``"dt"``,
    no :class:`~torchrl.envs.StepCounter`, no episode limit (dm_control's own time limit, a
    count of control steps, is lifted). The environment is a :class:`FlatDMControlEnv`: TorchRL's
    ``DMControlEnv`` with the observations in one ``"observation"`` vector (the model and the
    planner read one vector; doing it in the env keeps it one level under
    ``VariableDtTransform`` instead of nesting a ``TransformedEnv`` of ``CatTensors``) and
    actions in [-1, 1]. Wrap it with
    ``VariableDtTransform(sampler, max_time=default_episode_time(domain, task))``: its
    ``adapter="auto"`` chooses :class:`DMControlDtAdapter`.

    The tensordict holds ``"observation"`` (float64, the task's observations concatenated),
    ``"action"`` (float64, in [-1, 1]) and ``"reward"`` (float64, dm_control's reward after the
    decision, in [0, 1] for the suite).

    Args:
        domain (str): a dm_control suite domain, e.g. ``"cartpole"``.
        task (str): one of its tasks, e.g. ``"swingup"``.

    Keyword Args:
        seed (int, optional): seeds the task's random state (``env.set_seed(seed)``). Defaults to
            ``None`` (unseeded). Seed the transformed environment too (``env.set_seed(seed)``) to
            seed the Δt sampler.
        device (torch.device, optional): the device of the tensordicts. Defaults to CPU.

    Raises:
        ValueError: for a domain or task the suite does not have (the message lists the options).

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from torchrl.envs.utils import check_env_specs
        >>> from torchrl_tawm import LogUniformDt, VariableDtTransform
        >>> from torchrl_tawm.envs.dmc import default_episode_time, make_dmc_env
        >>> base = make_dmc_env("cartpole", "swingup", seed=0)
        >>> base.observation_spec["observation"].shape, "dt" in base.observation_spec.keys()
        (torch.Size([5]), False)
        >>> env = TransformedEnv(
        ...     base,
        ...     VariableDtTransform(
        ...         LogUniformDt(0.01, 0.16), max_time=default_episode_time("cartpole", "swingup")
        ...     ),
        ... )
        >>> check_env_specs(env)
        >>> env.transform.set_dt(0.1)
        >>> td = env.rollout(1000)  # one 10 s episode at Δt = 0.1 s
        >>> td.shape, bool(td["next", "truncated"][-1])
        (torch.Size([100]), True)
    """
    _check_task(domain, task)
    env = FlatDMControlEnv(domain, task, device=device)
    _lift_time_limit(_dm_environment(env))
    if seed is not None:
        env.set_seed(seed)
    return env


def simulated_time(env: EnvBase) -> float:
    """The physics clock (``physics.data.time``, seconds) of a :func:`make_dmc_env` environment.

    ``env`` may be the bare environment or a :class:`~torchrl.envs.TransformedEnv` of it.

    Examples:
        >>> from torchrl.envs import TransformedEnv
        >>> from torchrl_tawm import FixedDt, VariableDtTransform
        >>> from torchrl_tawm.envs.dmc import make_dmc_env, simulated_time
        >>> env = TransformedEnv(
        ...     make_dmc_env("cartpole", "swingup", seed=0), VariableDtTransform(FixedDt(0.033))
        ... )
        >>> td = env.reset()
        >>> start = simulated_time(env)
        >>> _ = env.rollout(3, auto_reset=False, tensordict=td)
        >>> round(simulated_time(env) - start, 6)  # 3 decisions of 33 ms
        0.099
    """
    dm_env = _dm_environment(getattr(env, "base_env", env))
    if dm_env is None:
        raise TypeError(f"{type(env).__name__} holds no dm_control environment.")
    return float(dm_env.physics.data.time)


class DMControlFamily(SimulatorFamily):
    """The dm_control suite's tasks as a simulator family (``dmc``).

    - **Recognises** a TorchRL environment of a dm_control ``rl.control.Environment``
      (:class:`FlatDMControlEnv`, TorchRL's ``DMControlEnv`` or ``DMControlWrapper``);
    - **adapter**: :class:`DMControlDtAdapter`;
    - **factory**: :func:`make_dmc_env` of ``settings["domain"]``, ``settings["task"]``;
    - **state**: :meth:`FlatDMControlEnv.simulator_state` (``{"own": ...}``);
    - **clock**: :func:`simulated_time`.

    Examples:
        >>> from torchrl_tawm.simulators import family_named, family_of
        >>> env = family_named("dmc").make_env({"domain": "cartpole", "task": "swingup"}, seed=0)
        >>> family_of(env).name, family_of(env).adapter(env)
        ('dmc', DMControlDtAdapter(unbound))
    """

    name = "dmc"
    priority = 15  # above gym-mujoco (10): dm_control runs MuJoCo too
    adapter_class = DMControlDtAdapter

    def _make_env(
        self, settings: Mapping[str, Any], seed: int | None, device: DEVICE_TYPING | None, n: int
    ) -> EnvBase:
        return make_dmc_env(settings["domain"], settings["task"], seed=seed, device=device)

    def simulated_time(self, env: EnvBase) -> float:
        return simulated_time(env)


register_family(DMControlFamily())
