"""TAWMPlanner: TorchRL's TD-MPC2 MPPI planner at the Δt the environment runs at."""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, fields

import torch
from tensordict import NestedKey, TensorDictBase, unravel_key
from tensordict.nn import TensorDictModuleBase
from torchrl.data import Unbounded
from torchrl.envs import TensorDictPrimer
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import TdMpc2Planner
from torchrl.modules.models.tdmpc2 import TdMpc2QEnsemble, symlog_two_hot_decode

from torchrl_tawm._dispatch import (
    call_module,
    call_world_model,
    make_tensordict,
    missing_dt_error,
    with_dt,
)
from torchrl_tawm._upstream import next_key, q_templates
from torchrl_tawm.dt import (
    DT_RTOL,
    LOG_TIME_OFFSET,
    check_dt,
    check_positive_int,
    check_seconds,
    is_vmapped,
)
from torchrl_tawm.durations import DurationSearch

__all__ = ["TAWMPlanner"]

#: The span below which the log-time map is zero (``log_time(1e-5) = 0``): a step that short
#: does not move a TAWM latent.
_NO_TIME = 10.0**-LOG_TIME_OFFSET

#: The keyword arguments of upstream's constructor that name keys: :meth:`TAWMPlanner.set_keys`
#: takes them, so that the planner's keys have one place.
_UPSTREAM_KEYS = {
    "observation_key": "observation",
    "action_key": "action",
    "is_init_key": "is_init",
    "prev_mean_key": "prev_mean",
}


def _check_key(name: str, key: NestedKey) -> None:
    """Refuse a value of :meth:`TAWMPlanner.set_keys` that is not a TensorDict key."""
    try:
        valid = unravel_key(key) not in ((), "")
    except RuntimeError:
        valid = False
    if not valid:
        raise TypeError(
            f"The planner's {name} key must be a TensorDict key (a string or a tuple of "
            f"strings), got {key!r}."
        )


def _key_view(name: str, doc: str) -> property:
    """A ``<name>_key`` attribute of upstream's planner, as a view of ``tensor_keys.<name>``."""
    return property(
        lambda self: getattr(self.tensor_keys, name),
        lambda self, key: self.set_keys(**{name: key}),
        doc=f"{doc} (``tensor_keys.{name}``; :meth:`TAWMPlanner.set_keys`).",
    )


@contextmanager
def _two_q_input_keys(q_ensemble: TdMpc2QEnsemble) -> Iterator[None]:
    """Show upstream's constructor the (latent, action) keys it unpacks from a 3-key ensemble."""
    in_keys = q_ensemble.in_keys
    q_ensemble.in_keys = list(in_keys[:2])
    try:
        yield
    finally:
        q_ensemble.in_keys = in_keys


class TAWMPlanner(TdMpc2Planner):
    """TD-MPC2's MPPI planner with Δt, batched over environments.

    The planner reads the observation, the time step ``"dt"``, ``"is_init"``
    and its warm-start mean, and writes the action and
    ``("next", "_tdmpc2_prev_mean")`` (keys set with :meth:`set_keys`, as a
    TorchRL loss's), like
    :class:`~torchrl.modules.TdMpc2Planner`, whose search it keeps: policy-prior
    trajectories, Gaussian samples, elites, temperature, std clamp, warm start
    from the shifted previous mean, reset on ``is_init``, Gumbel choice among
    the elites and exploration noise under
    :attr:`~torchrl.envs.utils.ExplorationType.RANDOM`. Differences:

    - each environment's Δt is broadcast to every dynamics, reward, Q and
      policy call over the horizon (when those modules read ``dt_key``);
    - the batch of E environments is planned in one pass with batched tensors
      (upstream loops over environments in Python). The two Q functions drawn
      by the ensemble's ``reduce`` are shared by the environments of a call;
    - ``model_steps_per_action=k`` applies the model ``k`` times per planning
      step, each sub-step with its reward and discount ``γ^(1/k)`` (the paper's
      "adjusted" fixed-Δt baseline);
    - ``mpc=False`` acts from the policy prior alone: its mean under
      deterministic exploration, a sample otherwise;
    - ``discount_dt_ref`` makes the discount of one decision ``γ^(Δt/Δt_ref)``;
    - ``plan_dt`` plans with model steps of ``max(Δt, plan_dt)``: at a control
      rate faster than ``1/plan_dt`` the search looks ``horizon · plan_dt``
      ahead instead of ``horizon · Δt``, the first action is applied for one
      control step of Δt and the plan is made again; the warm start then moves
      on by ``Δt / max(Δt, plan_dt)`` of a plan step (linear interpolation of
      the previous mean) instead of one. A fixed-rate model cannot do this: it
      knows one model step only;
    - ``durations`` (a :class:`~torchrl_tawm.DurationSearch`) searches over how
      long each step lasts as well as its action, and writes the first step's
      duration under ``dt_key`` next to the action: run it on an environment
      with :class:`~torchrl_tawm.VariableDtTransform` ``policy_dt=True``, which
      runs the decision for it. Train the model on irregular Δt (``per_step``
      draws over the search's range): it must predict any sequence of steps.

    Actions are expected in ``[-1, 1]``.

    A Δt that is not finite and positive is refused (``ValueError``): no model
    has a step of it. A valid Δt outside ``train_dt_range``, when that is
    given, is planned with and warned about (:class:`UserWarning`, once per
    distinct value): the model's predictions there are extrapolation, which an
    evaluation may mean to measure (the Δt sweeps do).

    Args:
        world_model, policy_prior, q_ensemble: as :class:`~torchrl.modules.TdMpc2Planner`;
            time-aware ones read ``dt_key`` (see :func:`~torchrl_tawm.make_tawm`).

    Keyword Args:
        dt_key (NestedKey, optional): the time step key: the one the modules read
            Δt under, and the one read from the input unless ``control_dt_key`` or
            :meth:`set_keys` (``dt=...``) say otherwise. Defaults to ``"dt"``.
        control_dt_key (NestedKey, optional): the key the planner reads the control
            Δt from, the one it plans with; its modules still get it under
            ``dt_key`` (:meth:`set_keys` ``control_dt=...``). With a loop that jitters
            (:class:`~torchrl_tawm.VariableDtTransform` ``jitter``), the transform's
            ``nominal_dt_key``: ``dt_key`` there holds the interval about to run,
            which a real controller does not know. Defaults to ``dt_key``.
        model_steps_per_action (int, optional): model steps per planning step.
            Defaults to ``1``.
        mpc (bool, optional): plan (``True``, default) or act from the prior.
        discount_dt_ref (float, optional): reference Δt of ``discount``; when
            set, the discount of a decision is ``discount ** (dt / discount_dt_ref)``.
        plan_dt (float, optional): the shortest model step the search takes, in
            seconds; a Δt below it is planned at ``plan_dt``. Needs a model that
            reads Δt and should lie in its training range. Defaults to ``None``
            (plan at the control Δt).
        train_dt_range (tuple of float, optional): the ``(low, high)`` Δt range the
            model was trained on, in seconds: the Δt the search plans with (after
            ``plan_dt``) is warned about outside it. Needs a model that reads Δt.
            Defaults to ``None`` (not checked).
        latency (bool, optional): the commands arrive ``ℓ`` late
            (:class:`~torchrl_tawm.VariableDtTransform` ``latency=``): the search
            starts from the model's prediction of the state after ``ℓ`` under the
            action in force (``prev_action_key``), its first step spans
            ``Δt - ℓ`` (with its reward and discount), the later ones the control
            Δt. A ``ℓ`` at or beyond the control Δt (possible under jitter, where
            that is the nominal Δt) leaves the first step ``1e-5`` s, a span the
            model does not move over. Needs dynamics that read Δt. Defaults to ``False``.
        latency_key, prev_action_key (NestedKey, optional): where ``ℓ`` and the
            action in force are read. Default to ``"latency"`` and ``"prev_action"``.
        durations (DurationSearch, optional): choose each decision's duration too
            (its range or grid, the Δt of one decision's discount, the cost of a
            decision). Needs dynamics and a reward that read Δt, one model step per
            action, and neither ``plan_dt`` nor ``latency``; its ``ref`` must be
            ``discount_dt_ref`` when that is set. Defaults to ``None`` (the control
            Δt, read from the input).
        **kwargs: the keyword arguments of :class:`~torchrl.modules.TdMpc2Planner`
            (``horizon``, ``discount``, ``num_samples``, ``num_elites``,
            ``num_pi_trajs``, ``iterations``, ``min_std``, ``max_std``,
            ``temperature``, ``action_dim``) and its keys (``observation_key``,
            ``action_key``, ``is_init_key``, ``prev_mean_key``), which go to
            :meth:`set_keys`; unlike upstream, ``observation_key`` may differ from
            the encoder's input key (the observation is handed to it under its own).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_tawm import TAWMPlanner, TAWMWorldModel, make_policy_prior, make_q_ensemble
        >>> wm = TAWMWorldModel(3, 1, 16, encoder_dim=32, mlp_dim=32)
        >>> planner = TAWMPlanner(
        ...     wm, make_policy_prior(16, 1, mlp_dim=32), make_q_ensemble(16, 1, mlp_dim=32, num_q=2),
        ...     num_samples=32, num_elites=4, num_pi_trajs=4, iterations=2,
        ... )
        >>> td = TensorDict({"observation": torch.randn(5, 3), "dt": torch.full((5, 1), 0.05)}, [5])
        >>> planner(td)["action"].shape
        torch.Size([5, 1])
        >>> planner.set_keys(observation="state", dt="tau", action="command")  # as a loss's
        >>> planner.in_keys, planner.out_keys
        (['state', 'tau', 'is_init', '_tdmpc2_prev_mean'], ['command', ('next', '_tdmpc2_prev_mean')])
        >>> td = TensorDict({"state": torch.randn(2, 3), "tau": torch.full((2, 1), 0.05)}, [2])
        >>> planner(td)["command"].shape
        torch.Size([2, 1])
    """

    @dataclass
    class _AcceptedKeys:
        """The TensorDict entries the planner reads and writes; see :meth:`TAWMPlanner.set_keys`.

        ``control_dt`` ``None`` reads the control Δt from ``dt``.
        """

        observation: NestedKey = "observation"
        action: NestedKey = "action"
        dt: NestedKey = "dt"
        control_dt: NestedKey | None = None
        is_init: NestedKey = "is_init"
        prev_mean: NestedKey = "_tdmpc2_prev_mean"
        latency: NestedKey = "latency"
        prev_action: NestedKey = "prev_action"

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys

    def __init__(
        self,
        world_model: TensorDictModuleBase,
        policy_prior: TensorDictModuleBase,
        q_ensemble: TdMpc2QEnsemble,
        *,
        dt_key: NestedKey = "dt",
        control_dt_key: NestedKey | None = None,
        model_steps_per_action: int = 1,
        mpc: bool = True,
        discount_dt_ref: float | None = None,
        plan_dt: float | None = None,
        train_dt_range: tuple[float, float] | None = None,
        latency: bool = False,
        latency_key: NestedKey = "latency",
        prev_action_key: NestedKey = "prev_action",
        durations: DurationSearch | None = None,
        **kwargs,
    ) -> None:
        # upstream refuses an observation key other than the encoder's; this planner reads the
        # observation under its own key and hands it to the encoder under the encoder's
        keys = {name: kwargs.pop(arg) for arg, name in _UPSTREAM_KEYS.items() if arg in kwargs}
        with _two_q_input_keys(q_ensemble):
            super().__init__(world_model, policy_prior, q_ensemble, **kwargs)
        check_positive_int("model_steps_per_action", model_steps_per_action)
        if discount_dt_ref is not None:
            discount_dt_ref = check_seconds("discount_dt_ref", discount_dt_ref)
        self.model_steps_per_action = model_steps_per_action
        self.mpc = bool(mpc)
        self.discount_dt_ref = discount_dt_ref
        # the key the modules read Δt under is theirs: set_keys(dt=...) renames the input only
        self._module_dt_key = dt_key
        self._dynamics_dt = dt_key in world_model.dynamics.in_keys
        self._reward_dt = dt_key in world_model.reward_head.in_keys
        self._policy_dt = dt_key in policy_prior.in_keys
        self._q_dt = dt_key in q_ensemble.in_keys
        self.reads_dt = discount_dt_ref is not None or any(
            (self._dynamics_dt, self._reward_dt, self._policy_dt, self._q_dt)
        )
        self.set_keys(
            **keys,
            dt=dt_key,
            control_dt=control_dt_key,
            latency=latency_key,
            prev_action=prev_action_key,
        )
        self.latency = latency  # sets in_keys
        self.plan_dt = plan_dt
        self.train_dt_range = train_dt_range
        self.durations = durations

    # -- keys -------------------------------------------------------------------------
    @property
    def tensor_keys(self) -> _AcceptedKeys:
        """The planner's keys (:meth:`set_keys` changes them)."""
        keys = self.__dict__.get("_tensor_keys")
        if keys is None:  # upstream's constructor sets its keys before ours runs
            keys = self.__dict__["_tensor_keys"] = self._AcceptedKeys()
        return keys

    def set_keys(self, **kwargs: NestedKey | None) -> None:
        """Set the keys the planner reads and writes, as a TorchRL loss's ``set_keys``.

        Keyword Args:
            observation: the observation read (handed to the encoder under its own key).
            action: the action written.
            dt: the time step; read as the control Δt unless ``control_dt`` is set.
            control_dt: the key the control Δt is read from when it is not ``dt`` (the
                nominal Δt under jitter); ``None`` reads ``dt``.
            is_init: the reset flag read.
            prev_mean: the warm-start mean read, written under ``("next", prev_mean)``;
                private (its last name starts with ``_``), as upstream requires.
            latency, prev_action: with ``latency=True``, ``ℓ`` and the action in force.

        The modules keep reading Δt under their own key (``dt_key`` at construction). A
        value ``None`` restores the default (``TAWMPlanner._AcceptedKeys``).

        Raises:
            ValueError: for a name that is not one of the keys above, or a ``prev_mean``
                that is not private.
            TypeError: for a value that is not a TensorDict key.

        The class's example ends with a re-keyed planner.
        """
        accepted = [field.name for field in fields(self._AcceptedKeys)]
        unknown = [name for name in kwargs if name not in accepted]
        if unknown:
            raise ValueError(
                f"{type(self).__name__}.set_keys got {unknown}, which the planner does not read "
                f"or write; its keys are {accepted}."
            )
        defaults = self._AcceptedKeys()
        values = {}
        for name, value in kwargs.items():
            if value is None:
                value = getattr(defaults, name)
            if value is not None:
                _check_key(name, value)
            values[name] = value
        prev_mean = values.get("prev_mean")
        if prev_mean is not None:
            leaf = unravel_key(prev_mean)
            leaf = leaf[-1] if isinstance(leaf, tuple) else leaf
            if not leaf.startswith("_"):
                raise ValueError(
                    "prev_mean must be private (its last name starts with '_'), as upstream's "
                    f"planner requires: the collector carries it, the replay buffer need not; got "
                    f"{prev_mean!r}."
                )
        for name, value in values.items():
            setattr(self.tensor_keys, name, value)
        self._set_in_keys()

    # Upstream's code reads and sets these names; they are views of tensor_keys.
    observation_key = _key_view("observation", "The observation read.")
    action_key = _key_view("action", "The action written.")
    is_init_key = _key_view("is_init", "The reset flag read.")
    prev_mean_key = _key_view("prev_mean", "The warm-start mean read.")
    dt_key = _key_view("dt", "The time-step key.")
    latency_key = _key_view("latency", "The latency ``ℓ``, read with ``latency=True``.")
    prev_action_key = _key_view("prev_action", "The action in force, read with ``latency=True``.")

    @property
    def next_prev_mean_key(self) -> NestedKey:
        """Where the fitted mean is written: ``("next", prev_mean_key)``."""
        return next_key(self.tensor_keys.prev_mean)

    @next_prev_mean_key.setter
    def next_prev_mean_key(self, key: NestedKey) -> None:
        # upstream's constructor sets it from prev_mean_key; it follows prev_mean_key here
        if unravel_key(key) != unravel_key(self.next_prev_mean_key):
            raise AttributeError(
                f"next_prev_mean_key is ('next', prev_mean_key) = {self.next_prev_mean_key!r}; "
                f"set prev_mean_key (set_keys(prev_mean=...)) instead of writing {key!r}."
            )

    # The control Δt key and latency can change at deployment (evaluate under other timing).
    @property
    def control_dt_key(self) -> NestedKey:
        """The key the planner reads the control Δt from (``tensor_keys.control_dt``, else ``dt``)."""
        keys = self.tensor_keys
        return keys.dt if keys.control_dt is None else keys.control_dt

    @control_dt_key.setter
    def control_dt_key(self, key: NestedKey | None) -> None:
        self.set_keys(control_dt=key)

    @property
    def latency(self) -> bool:
        """Whether the search starts after the latency ``ℓ`` under the action in force."""
        return self.__dict__.get("_latency", False)

    @latency.setter
    def latency(self, latency: bool) -> None:
        if latency and not self._dynamics_dt:
            raise ValueError(
                "latency=True steps the model for ℓ under the action in force, then for Δt - ℓ: "
                "it needs dynamics that read Δt (a fixed-Δt model knows one step only)."
            )
        if latency and self.durations is not None:
            raise ValueError(
                "latency=True with a duration search: the search chooses how long each step "
                "lasts, latency splits it; plan one or the other."
            )
        if latency and self.model_steps_per_action != 1:
            raise ValueError(
                f"latency=True with model_steps_per_action={self.model_steps_per_action}: the "
                "first step's sub-steps would each span Δt - ℓ. Plan a time-aware model with "
                "one model step per action."
            )
        self.__dict__["_latency"] = bool(latency)
        self._set_in_keys()

    def _set_in_keys(self) -> None:
        if "_latency" not in self.__dict__:
            return  # still in __init__
        keys = self.tensor_keys
        in_keys = [keys.observation]
        if self.reads_dt:
            in_keys.append(self.control_dt_key)
        in_keys += [keys.is_init, keys.prev_mean]
        if self.latency:
            in_keys += [keys.latency, keys.prev_action]
        self.in_keys = in_keys
        self.out_keys = [keys.action, self.next_prev_mean_key]
        if self.durations is not None:
            self.out_keys.append(keys.dt)

    @property
    def plan_dt(self) -> float | None:
        """The shortest model step of the search, in seconds (``None``: the control Δt)."""
        return self.__dict__.get("_plan_dt")

    @plan_dt.setter
    def plan_dt(self, plan_dt: float | None) -> None:
        if plan_dt is not None:
            plan_dt = check_seconds("plan_dt", plan_dt)
            if not self.reads_dt:
                raise ValueError(
                    f"plan_dt={plan_dt} plans with another model step than the control Δt, "
                    "which needs a model that reads Δt; this one reads none (a fixed-Δt "
                    "TD-MPC2 takes model_steps_per_action instead)."
                )
            if self.durations is not None:
                raise ValueError(
                    f"plan_dt={plan_dt} with a duration search: the search chooses each model "
                    "step's duration; set the shortest with the search's low instead."
                )
        self.__dict__["_plan_dt"] = plan_dt

    @property
    def durations(self) -> DurationSearch | None:
        """The search over each step's duration (``None``: every step spans the control Δt)."""
        return self.__dict__.get("_durations")

    @durations.setter
    def durations(self, durations: DurationSearch | None) -> None:
        if durations is not None:
            if not isinstance(durations, DurationSearch):
                raise TypeError(
                    f"durations must be a DurationSearch, got {type(durations).__name__}."
                )
            needs = {
                "dynamics that read Δt": self._dynamics_dt,
                "a reward that reads Δt": self._reward_dt,
                "one model step per action": self.model_steps_per_action == 1,
                "no plan_dt": self.plan_dt is None,
                "no latency": not self.latency,
                "mpc=True": self.mpc,
            }
            lacking = [need for need, met in needs.items() if not met]
            if lacking:
                raise ValueError(
                    f"A duration search predicts steps of any length: it needs "
                    f"{', '.join(needs)}; this planner lacks {', '.join(lacking)}."
                )
            ref = self.discount_dt_ref
            if ref is not None and abs(ref - durations.ref) > DT_RTOL * ref:
                raise ValueError(
                    f"The duration search's ref={durations.ref!r} s must be the planner's "
                    f"discount_dt_ref={ref!r} s: both say at which Δt the discount is one "
                    "decision's."
                )
        self.__dict__["_durations"] = durations
        self._set_in_keys()

    def make_tensordict_primer(self) -> TensorDictPrimer:
        """The primer that carries the warm-start mean (upstream's, one step as wide as the search)."""
        # a duration search's warm start carries each step's duration coordinate too
        return TensorDictPrimer(
            {self.prev_mean_key: Unbounded(shape=(self.horizon, self._search_dim))},
            expand_specs=True,
        )

    @property
    def _search_dim(self) -> int:
        """The width of one step of the search: the action, and its duration when searched."""
        return self.action_dim + (self.durations is not None)

    @property
    def train_dt_range(self) -> tuple[float, float] | None:
        """The Δt range the model was trained on, in seconds (``None``: not known)."""
        return self.__dict__.get("_train_dt_range")

    @train_dt_range.setter
    def train_dt_range(self, dt_range: tuple[float, float] | None) -> None:
        if dt_range is not None:
            if isinstance(dt_range, (str, bytes)) or len(dt_range) != 2:
                raise ValueError(
                    f"train_dt_range must be a pair (low, high) of seconds, got {dt_range!r}."
                )
            low = check_seconds("train_dt_range[0]", dt_range[0])
            high = check_seconds("train_dt_range[1]", dt_range[1])
            if low > high:
                raise ValueError(f"train_dt_range must have low <= high, got {dt_range!r}.")
            if not self.reads_dt:
                raise ValueError(
                    f"train_dt_range={dt_range!r} is checked against the Δt the planner reads; "
                    "this planner's modules read none (a fixed-Δt TD-MPC2 is trained at one Δt)."
                )
            dt_range = (low, high)
        self.__dict__["_train_dt_range"] = dt_range
        self.__dict__["_extrapolated"] = set()  # the Δt values already warned about

    def _warn_outside_training(self, dt: torch.Tensor) -> None:
        """Warn, once per value, of a Δt the model is run at outside ``train_dt_range``."""
        low, high = self.train_dt_range
        outside = (dt < low * (1 - DT_RTOL)) | (dt > high * (1 + DT_RTOL))
        if not bool(outside.any()):
            return
        warned = self.__dict__["_extrapolated"]
        new = sorted(set(dt[outside].tolist()) - warned)
        if not new:
            return
        warned.update(new)
        shown = ", ".join(f"{value:g}" for value in new[:5])
        if len(new) > 5:
            shown += f" and {len(new) - 5} more"
        warnings.warn(
            f"{type(self).__name__} plans at Δt = {shown} s, outside the model's training range "
            f"train_dt_range = [{low:g}, {high:g}] s: its predictions there are extrapolation. "
            "Each such Δt is reported once.",
            UserWarning,
            stacklevel=2,
        )

    # Upstream calls .train() recursively twice per plan (milliseconds at small sizes): flip flags.
    @contextmanager
    def _inference_components(self) -> Iterator[None]:
        modules = self.__dict__.get("_flat_modules")
        if modules is None:
            seen, modules = set(), []
            # the Q ensemble's templates are not submodules; their dropout must be switched too
            roots = [self.world_model, self.policy_prior, self.q_ensemble]
            roots += q_templates(self.q_ensemble)
            for root in roots:
                for module in root.modules():
                    if id(module) not in seen:
                        seen.add(id(module))
                        modules.append(module)
            self.__dict__["_flat_modules"] = modules
        training = [module.training for module in modules]
        try:
            for module in modules:
                module.training = False
            yield
        finally:
            for module, was_training in zip(modules, training, strict=True):
                module.training = was_training

    # -- model calls (upstream's, with Δt) ------------------------------------------
    @staticmethod
    def _call(
        module: TensorDictModuleBase,
        entries: Sequence[tuple[NestedKey, torch.Tensor]],
        reference: torch.Tensor,
    ) -> TensorDictBase:
        return call_module(module, entries, reference.shape[:-1], reference.device)

    def _with_dt(
        self, entries: list, reads: bool, dt: torch.Tensor | None, latent: torch.Tensor
    ) -> list:
        return with_dt(entries, self._module_dt_key, dt, latent) if reads else entries

    def _policy_outputs(self, latent: torch.Tensor, dt: torch.Tensor | None) -> TensorDictBase:
        entries = self._with_dt([(self.policy_latent_key, latent)], self._policy_dt, dt, latent)
        return self._call(self.policy_prior, entries, latent)

    def _policy_action(self, latent: torch.Tensor, dt: torch.Tensor | None = None) -> torch.Tensor:
        return self._policy_outputs(latent, dt).get(self.policy_action_key)

    def _step(
        self, latent: torch.Tensor, action: torch.Tensor, dt: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        entries = [(self.latent_key, latent), (self.world_model_action_key, action)]
        entries = self._with_dt(entries, self._dynamics_dt or self._reward_dt, dt, latent)
        out = call_world_model(self.world_model, "step", entries, latent.shape[:-1], latent.device)
        return out.get(self.next_latent_key), out.get(next_key(self.reward_logits_key))

    def _next_latent(
        self, latent: torch.Tensor, action: torch.Tensor, dt: torch.Tensor | None = None
    ) -> torch.Tensor:
        entries = [(self.latent_key, latent), (self.world_model_action_key, action)]
        entries = self._with_dt(entries, self._dynamics_dt, dt, latent)
        return self._call(self.world_model.dynamics, entries, latent).get(self.next_latent_key)

    def _q_value(
        self, latent: torch.Tensor, action: torch.Tensor, dt: torch.Tensor | None = None
    ) -> torch.Tensor:
        entries = [(self.q_latent_key, latent), (self.q_action_key, action)]
        entries = self._with_dt(entries, self._q_dt, dt, latent)
        td = make_tensordict(entries, latent.shape[:-1], latent.device)
        self.q_ensemble.reduce(td, reduction="avg", source="online")
        return td.get(self.q_ensemble.q_value_key)

    def _step_discount(self, dt: torch.Tensor | None) -> torch.Tensor | float:
        """The discount of one model step: ``γ^(1/k)``, or ``γ^(dt/(k·dt_ref))``."""
        k = self.model_steps_per_action
        if self.discount_dt_ref is None:
            return self.discount if k == 1 else self.discount ** (1.0 / k)
        return torch.as_tensor(self.discount, dtype=dt.dtype) ** (dt / (k * self.discount_dt_ref))

    def _rollout(
        self,
        latent: torch.Tensor,
        actions: torch.Tensor,
        dt: torch.Tensor | None = None,
        first_dt: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The model's discounted reward over the horizon, the last latent, the discount left."""
        # actions: [E, horizon, N, action_dim]; latent: [E, N, latent_dim]; dt: [E, 1, 1];
        # first_dt: the first step's span when it differs (latency)
        rewards = latent.new_zeros((*latent.shape[:-1], 1))
        discount = latent.new_ones(())
        for index in range(self.horizon):
            step_dt = first_dt if index == 0 and first_dt is not None else dt
            step_discount = self._step_discount(step_dt)
            for _ in range(self.model_steps_per_action):
                latent, reward_logits = self._step(latent, actions[:, index], step_dt)
                reward = symlog_two_hot_decode(
                    reward_logits,
                    self.q_ensemble.vmin,
                    self.q_ensemble.vmax,
                    self.q_ensemble.num_bins,
                )
                rewards = rewards + discount * reward
                discount = discount * step_discount
        return rewards, latent, discount

    def _terminal_value(self, latent: torch.Tensor, dt: torch.Tensor | None) -> torch.Tensor:
        """The Q of the policy prior's action at the horizon's last latent."""
        return self._q_value(latent, self._policy_action(latent, dt), dt)

    def _value_in_time(self, latent: torch.Tensor, samples: torch.Tensor) -> torch.Tensor:
        """A duration search's objective: the return in time, less the decisions' cost.

        ``samples`` ``[E, horizon, N, action_dim + 1]`` hold each step's action and the
        coordinate of its duration; see :class:`~torchrl_tawm.DurationSearch`.
        """
        search, action_dim = self.durations, self.action_dim
        spans = search.dt(samples[..., action_dim:])  # [E, horizon, N, 1]
        gamma = torch.as_tensor(self.discount, dtype=latent.dtype)
        value = latent.new_zeros((*latent.shape[:-1], 1))
        discount = latent.new_ones(())
        for index in range(self.horizon):
            span = spans[:, index]
            latent, reward_logits = self._step(latent, samples[:, index, :, :action_dim], span)
            reward = symlog_two_hot_decode(
                reward_logits, self.q_ensemble.vmin, self.q_ensemble.vmax, self.q_ensemble.num_bins
            )
            value = value + discount * (reward * (span / search.ref) - search.decision_cost)
            discount = discount * gamma ** (span / search.ref)
        ref = latent.new_full((*latent.shape[:-1], 1), search.ref)
        after = self._terminal_value(latent, ref) - search.decision_cost / (1 - gamma)
        return value + discount * after

    def _estimate_value(
        self,
        latent: torch.Tensor,
        actions: torch.Tensor,
        dt: torch.Tensor | None = None,
        first_dt: torch.Tensor | None = None,
    ) -> torch.Tensor:
        rewards, latent, discount = self._rollout(latent, actions, dt, first_dt)
        return rewards + discount * self._terminal_value(latent, dt)

    # -- random draws (one place, so a test can replay them) ------------------------
    def _randn(self, shape: Sequence[int], like: torch.Tensor) -> torch.Tensor:
        """Standard normal draws; the leading dimension is the environment."""
        return torch.randn(shape, device=like.device, dtype=like.dtype)

    def _gumbel(self, shape: Sequence[int], like: torch.Tensor) -> torch.Tensor:
        """Standard Gumbel draws; the leading dimension is the environment."""
        return -torch.empty(shape, device=like.device, dtype=like.dtype).exponential_().log()

    # -- the search -----------------------------------------------------------------
    def _plan(
        self,
        latent: torch.Tensor,
        dt: torch.Tensor | None,
        previous_mean: torch.Tensor | None,
        is_init: torch.Tensor,
        first_dt: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Plan for E environments at once.

        Args:
            latent: ``[E, latent_dim]``; dt: ``[E, 1]`` or ``None``;
            previous_mean: ``[E, horizon, action_dim]`` or ``None``; is_init: ``[E]``;
            first_dt: ``[E, 1]``, the first step's span when it is not ``dt`` (latency).

        Returns:
            The actions ``[E, action_dim]`` and fitted means ``[E, horizon, action_dim]``
            (with a duration search, each holds the duration's coordinate ``u`` last).
        """
        num_envs = latent.shape[0]
        horizon, action_dim, width = self.horizon, self.action_dim, self._search_dim
        num_pi, num_samples, num_elites = self.num_pi_trajs, self.num_samples, self.num_elites
        dt = None if dt is None else dt.reshape(num_envs, 1, 1)
        advance = None  # the fraction of a plan step that one decision spans, when not 1
        if self.plan_dt is not None:
            control_dt, dt = dt, dt.clamp_min(self.plan_dt)
            advance = control_dt / dt
        if first_dt is not None:
            first_dt = first_dt.reshape(num_envs, 1, 1)
        mean = self._warm_start(latent, previous_mean, is_init, advance)
        std = latent.new_full((num_envs, horizon, width), self.max_std)

        actions = latent.new_empty(num_envs, horizon, num_samples, width)
        if num_pi:
            if self.durations is not None:  # the prior's plans keep the Δt in force
                u = self.durations.u(dt)
                dt = self.durations.dt(u)
                actions[:, :, :num_pi, action_dim:] = u.unsqueeze(-1)
            policy_latent = latent.unsqueeze(1).expand(num_envs, num_pi, latent.shape[-1])
            for index in range(horizon - 1):
                step_dt = first_dt if index == 0 and first_dt is not None else dt
                step = self._policy_action(policy_latent, dt)
                actions[:, index, :num_pi, :action_dim] = step
                for _ in range(self.model_steps_per_action):
                    policy_latent = self._next_latent(policy_latent, step, step_dt)
            actions[:, -1, :num_pi, :action_dim] = self._policy_action(policy_latent, dt)
        candidate_latent = latent.unsqueeze(1).expand(num_envs, num_samples, latent.shape[-1])

        for _ in range(self.iterations):
            noise = self._randn((num_envs, horizon, num_samples - num_pi, width), latent)
            actions[:, :, num_pi:] = (mean.unsqueeze(2) + std.unsqueeze(2) * noise).clamp(-1, 1)

            if self.durations is None:
                value = self._estimate_value(candidate_latent, actions, dt, first_dt)
            else:
                value = self._value_in_time(candidate_latent, actions)
            value = value.nan_to_num(0)
            elite_indices = torch.topk(value.squeeze(-1), num_elites, dim=1).indices
            elite_value = value.gather(1, elite_indices.unsqueeze(-1))
            elite_actions = actions.gather(
                2, elite_indices[:, None, :, None].expand(num_envs, horizon, num_elites, width)
            )
            max_value = elite_value.max(1, keepdim=True).values
            score = torch.exp(self.temperature * (elite_value - max_value))
            score = score / score.sum(1, keepdim=True)
            weight = score.unsqueeze(1)  # [E, 1, K, 1]
            normalizer = score.sum(1, keepdim=True) + 1e-9  # [E, 1, 1]
            mean = (weight * elite_actions).sum(2) / normalizer
            std = ((weight * (elite_actions - mean.unsqueeze(2)).pow(2)).sum(2) / normalizer).sqrt()
            std = std.clamp(self.min_std, self.max_std)

        score = score.squeeze(-1)
        elite_index = (score.log() + self._gumbel(score.shape, score)).argmax(-1)
        selected = elite_actions[torch.arange(num_envs, device=latent.device), :, elite_index]
        action = selected[:, 0]
        if self._use_exploration_noise():
            action = action + std[:, 0] * self._randn((num_envs, width), latent)
        return action.clamp(-1, 1), mean

    def _warm_start(
        self,
        latent: torch.Tensor,
        previous_mean: torch.Tensor | None,
        is_init: torch.Tensor,
        advance: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The search's initial mean ``[E, horizon, action_dim]``: the previous plan moved on.

        Zero at a reset. Otherwise the previous mean shifted by one plan step (the
        last step zero), or, with ``advance`` (``[E, 1, 1]``, in ``(0, 1]``), by
        that fraction of a step: ``(1 - f) · m[t] + f · m[t + 1]`` with ``m[horizon] = 0``.
        """
        num_envs = latent.shape[0]
        mean = latent.new_zeros(num_envs, self.horizon, self._search_dim)
        if previous_mean is None:
            return mean
        keep = (~is_init).reshape(num_envs, 1, 1)
        if advance is None:
            mean[:, :-1] = torch.where(keep, previous_mean[:, 1:], mean[:, :-1])
            return mean
        following = torch.cat([previous_mean[:, 1:], mean[:, :1]], dim=1)
        moved = torch.lerp(previous_mean, following, advance.to(previous_mean.dtype))
        return torch.where(keep, moved, mean)

    def _use_exploration_noise(self) -> bool:
        interaction = exploration_type()
        if interaction is None:
            return self.training
        return interaction is ExplorationType.RANDOM

    def _act_from_prior(self, latent: torch.Tensor, dt: torch.Tensor | None) -> torch.Tensor:
        policy_td = self._policy_outputs(latent, dt)
        if self._use_exploration_noise():
            return policy_td.get(self.policy_action_key)
        return policy_td.get(self.policy_prior.out_keys[1])

    def _read_dt(self, tensordict: TensorDictBase, batch_shape: torch.Size) -> torch.Tensor:
        key = self.control_dt_key
        dt = tensordict.get(key, None)
        if dt is None:
            raise missing_dt_error(key, type(self).__name__)
        if tuple(dt.shape) != (*batch_shape, 1):
            raise ValueError(
                f"{key!r} must have shape [*batch, 1] = {[*batch_shape, 1]}, got {list(dt.shape)}."
            )
        return check_dt(dt, name=str(key))

    def _after_latency(
        self, tensordict: TensorDictBase, latent: torch.Tensor, dt: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The latent after ``ℓ`` under the action in force, and what is left of the interval."""
        num_envs = latent.shape[0]
        values = []
        for key in (self.latency_key, self.prev_action_key):
            value = tensordict.get(key, None)
            if value is None:
                raise KeyError(
                    f"TAWMPlanner(latency=True) reads {key!r}: run it on an environment with "
                    "VariableDtTransform(latency=...), which writes it."
                )
            values.append(value.reshape(num_envs, -1).to(latent.dtype))
        latency, prev_action = values
        if latency.shape[-1] != 1:
            raise ValueError(
                f"{self.latency_key!r} must be one ℓ per environment, shape [*batch, 1], got "
                f"{latency.shape[-1]} values per environment."
            )
        check_dt(latency, name=str(self.latency_key))
        # Under jitter the control Δt is the nominal one and ℓ may exceed it (the interval
        # that runs is longer): the new action then acts for no time the model can resolve.
        rest = (dt - latency).clamp_min(_NO_TIME)
        return self._next_latent(latent, prev_action, latency), rest

    # Upstream loops over environments in Python; plan the whole batch in one pass, with Δt.
    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Plan actions for a TensorDict and write the action and warm-start outputs.

        Args:
            tensordict: holds the observation, ``control_dt_key`` (when the model
                reads Δt), and optionally ``is_init`` and the previous mean.

        Raises:
            KeyError: for an observation or a Δt (when read) that the tensordict lacks.
            ValueError: for a non-finite observation, or a Δt that is not finite and
                positive.

        Warns:
            UserWarning: once per distinct Δt outside ``train_dt_range``.

        Returns:
            The input TensorDict with the action and ``("next", prev_mean_key)``, and with a
            duration search the chosen Δt under ``dt_key``.
        """
        observation = tensordict.get(self.observation_key, None)
        if observation is None:
            raise KeyError(
                f"{type(self).__name__} reads the observation under {self.observation_key!r}, "
                f"which the tensordict lacks; its keys are "
                f"{sorted(tensordict.keys(True, True), key=str)}. Point the planner at the "
                "observation with planner.set_keys(observation=...)."
            )
        # under torch.vmap no value check can run: StackedPlanner checks the stacked inputs first
        if not is_vmapped(observation) and not torch.isfinite(observation).all():
            raise ValueError(
                f"{self.observation_key!r} holds non-finite values (NaN or inf): "
                f"{int((~torch.isfinite(observation)).sum())} of {observation.numel()}. A plan "
                "from it would be meaningless; check the environment (or a transform before "
                "the planner)."
            )
        batch_shape = observation.shape[:-1]
        flat_observation = observation.reshape(-1, observation.shape[-1])
        num_envs = flat_observation.shape[0]
        dt = None
        if self.reads_dt:
            dt = self._read_dt(tensordict, batch_shape).reshape(num_envs, 1).to(observation.dtype)
            if self.train_dt_range is not None and not is_vmapped(dt):
                planned = self.plan_dt is not None and self.mpc
                self._warn_outside_training(dt.clamp_min(self.plan_dt) if planned else dt)
        previous_mean = tensordict.get(self.prev_mean_key, None)
        if previous_mean is not None:
            if previous_mean.shape[-1] != self._search_dim:
                raise ValueError(
                    f"{self.prev_mean_key!r} holds steps of {previous_mean.shape[-1]} values; this "
                    f"planner's search has {self._search_dim} (the action"
                    + (" and its duration" if self.durations is not None else "")
                    + "): carry it with this planner's make_tensordict_primer()."
                )
            previous_mean = previous_mean.reshape(num_envs, self.horizon, self._search_dim)
        is_init = tensordict.get(self.is_init_key, None)
        if is_init is None:
            is_init = torch.zeros(num_envs, dtype=torch.bool, device=observation.device)
        else:
            is_init = is_init.reshape(-1).to(torch.bool)

        entries = [(self.world_model_observation_key, flat_observation)]
        with self._inference_components():
            encoded = call_world_model(
                self.world_model,
                "encode",
                entries,
                flat_observation.shape[:-1],
                flat_observation.device,
            )
            latent = encoded.get(self.latent_key)
            first_dt = None
            if self.latency:
                latent, first_dt = self._after_latency(tensordict, latent, dt)
            if self.mpc:
                action, fitted_mean = self._plan(latent, dt, previous_mean, is_init, first_dt)
            else:
                action = self._act_from_prior(latent, dt)
                fitted_mean = latent.new_zeros(num_envs, self.horizon, self.action_dim)

        if self.durations is not None:  # the first step's duration: the decision's Δt
            action, u = action[:, : self.action_dim], action[:, self.action_dim :]
            chosen = self.durations.dt(u).to(torch.float32)
            if self.train_dt_range is not None and not is_vmapped(chosen):
                self._warn_outside_training(chosen)
            tensordict.set(self.tensor_keys.dt, chosen.reshape(*batch_shape, 1))
        tensordict.set(self.action_key, action.reshape(*batch_shape, self.action_dim))
        tensordict.set(
            self.next_prev_mean_key,
            fitted_mean.reshape(*batch_shape, self.horizon, self._search_dim),
        )
        return tensordict
