"""VariableDtTransform: run any TorchRL environment at a varying time step and say which."""

from __future__ import annotations

import copy

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Categorical, Composite
from torchrl.envs import Transform

from torchrl_tawm.adapters import DtAdapter, check_adapter_name, make_adapter
from torchrl_tawm.clocks import EpisodeClocks
from torchrl_tawm.dt import check_dt, check_positive_int, check_real
from torchrl_tawm.samplers import DtSampler, FixedDt, check_balanced_draws
from torchrl_tawm.timing import (
    JitterDraws,
    Latency,
    LatencyPhases,
    check_initial_action,
    check_jitter,
    check_latency,
)

__all__ = ["VariableDtTransform"]


class _SeedHook:
    """``env.set_seed`` that also seeds a :class:`VariableDtTransform`'s sampler."""

    def __init__(self, set_seed, transform: VariableDtTransform) -> None:
        self.set_seed = set_seed
        self.transform = transform

    def __call__(self, seed: int | None = None, static_seed: bool = False) -> int | None:
        if seed is not None:
            self.transform.sampler.set_seed(seed)
            self.transform._jitter_seed = seed
            self.transform._jitter_rng = None
            if self.transform.latency is not None:  # apart from the Δt and jitter streams
                self.transform.latency.sampler.set_seed((seed * 2654435761 + 2) % 2**63)
        return self.set_seed(seed, static_seed=static_seed)


class VariableDtTransform(EpisodeClocks, JitterDraws, LatencyPhases, Transform):
    """Draws a time step Δt per episode, applies it to the simulator, and writes ``"dt"``.

    On every reset, *before* the base environment resets, a Δt is drawn from
    ``sampler`` and applied through ``adapter``, so that the reset itself runs at
    the new Δt. The transform writes ``"dt"`` (float32, shape ``[*batch, 1]``,
    seconds) at the root of the reset output and under ``"next"`` at every step:
    the time between an observation and the next decision's observation. With
    ``segment_steps`` or ``segment_time`` a new Δt is drawn within the episode too:
    it is applied to the simulator at the step that ends a segment and written
    under ``"next"`` there, so each transition's ``"dt"`` is the span it ran.

    A :class:`~torchrl_tawm.TransitionBalancedDt` sampler balances what each draw
    lasts: its episode limits must be the transform's (per-episode draws) or its
    ``max_time`` the ``segment_time`` (segment draws).

    With ``jitter`` the sampler's Δt is the *nominal* one, the rate the controller
    asks for, and each decision runs for a realized Δt around it, as a control loop
    that jitters does: ``Δt = nominal × (1 + jitter × ε)``, ``ε`` a standard normal
    truncated to ``[-jitter_bound, jitter_bound]``, drawn per decision and per batch
    element. The realized Δt is applied to the simulator (the episode and segment
    clocks count it) and written to ``dt_key``, the nominal one to
    ``nominal_dt_key``. Each interval is drawn when the one before it ends, so a
    policy that reads ``dt_key`` knows the interval about to run, which a real
    controller does not: deploy the planner with ``control_dt_key=nominal_dt_key``, and
    train on ``dt_key`` (each transition's span).

    With ``latency`` each decision's command arrives ``ℓ`` seconds late: the
    simulator runs the previous action for ``ℓ``, then the new one for ``Δt - ℓ``
    (two steps of the base environment, each through the adapter, so the interval
    is exactly Δt on every simulator). The transition's reward is the
    time-weighted mean ``(ℓ r₁ + (Δt - ℓ) r₂) / Δt`` of the two phases' rewards;
    an episode that ends in the first phase ends there (its clock counts ``ℓ``).
    ``latency_key`` holds the ``ℓ`` of the interval about to run and
    ``prev_action_key`` the action in force when it starts (the previous
    decision's; ``initial_action`` at a reset), both at the root after a reset and
    under ``"next"`` after a step, in the units of the action at this transform's
    place in the chain (place action transforms such as ``ActionScaling`` before
    it, so that they are the policy's). Step-count limits of the base environment
    count both phases: end episodes with ``max_time`` / ``max_steps`` instead.

    With ``policy_dt=True`` the policy chooses how long each decision lasts. ``dt_key``
    keeps its meaning, the span of the interval about to run from an observation, and
    becomes an input too (it joins the state spec, so batched environments carry it): the
    transform writes the Δt in force there, a policy may overwrite it next to the action,
    and the step runs the decision for the Δt it finds. The sampler draws the Δt of an
    episode's first decision at each reset; after a step ``("next", dt_key)`` holds the
    span just run, the Δt in force until the policy changes it. So the data a collector
    stores are what the loss reads unchanged: each transition's ``dt_key`` is its span.
    A Δt outside the sampler's range or the adapter's is refused with a ``ValueError``,
    never clamped: the sampler's range is what the policy may choose from.

    Args:
        sampler (DtSampler): where Δt comes from, e.g. ``LogUniformDt(0.01, 0.2)``.

    Keyword Args:
        adapter (str or DtAdapter, optional): how Δt reaches the simulator:
            ``"auto"`` (the default) picks one from the base environment; see
            :mod:`torchrl_tawm.adapters`.
        per_step (bool, optional): draw a new Δt at every step (irregular
            sampling) instead of once per episode: ``segment_steps=1``. Defaults to
            ``False``.
        segment_steps (int, optional): draw a new Δt every ``segment_steps``
            decisions within an episode (Δt piecewise constant, redrawn at each
            reset too). Defaults to ``None`` (one Δt per episode).
        segment_time (float, optional): draw a new Δt once a segment has lasted
            ``segment_time`` seconds (its first decision whose elapsed time reaches
            it, as ``max_time`` ends an episode). Defaults to ``None``. At most one
            of ``per_step``, ``segment_steps`` and ``segment_time``.
        max_time (float, optional): an episode limit in physical time, in seconds:
            the episode is truncated at the first step where the elapsed time
            reaches ``max_time``, so episodes at different Δt cover the same span
            of the world. Defaults to ``None`` (no limit).
        min_steps (int, optional): with ``max_time``, no episode is truncated before
            this many decisions. Defaults to ``None``.
        max_steps (int, optional): truncate every episode after this many decisions,
            whatever the time. With ``max_time`` and ``min_steps`` an episode lasts
            ``clip(ceil(max_time / Δt), min_steps, max_steps)`` decisions (the TAWM PDE
            episodes). Defaults to ``None``.
        jitter (float, optional): the relative spread of each decision's Δt around
            the nominal one, ``0 <= jitter`` and ``jitter × jitter_bound < 1``.
            Defaults to ``None`` (every decision runs the nominal Δt, and
            ``nominal_dt_key`` is not written).
        jitter_bound (float, optional): where the normal draws are truncated, in
            standard deviations. Defaults to ``2.0``.
        latency (Latency or float, optional): how late each command arrives
            (:class:`~torchrl_tawm.Latency`; a number is a fixed ``ℓ`` in seconds),
            below every Δt the transform can run. Defaults to ``None`` (none).
        initial_action (torch.Tensor or float, optional): with ``latency``, the action
            in force at the start of an episode. Defaults to the action spec's zero.
        latency_key (NestedKey, optional): with ``latency``, the key of ``ℓ``.
            Defaults to ``"latency"``.
        prev_action_key (NestedKey, optional): with ``latency``, the key of the action
            in force when an interval starts. Defaults to ``"prev_action"``.
        dt_key (NestedKey, optional): the key written. Defaults to ``"dt"``.
        nominal_dt_key (NestedKey, optional): with ``jitter``, the key of the
            nominal Δt. Defaults to ``"dt_nominal"``.
        truncated_key (str, optional): the key ``max_time`` sets. Defaults to ``"truncated"``.
        track_progress (bool, optional): tell the sampler, at each reset, how many
            steps this transform has run (for a ``schedule`` that widens Δt with
            training). In a batched environment each worker counts its own
            steps. Defaults to ``True``.
        policy_dt (bool, optional): run each decision for the Δt the policy leaves
            under ``dt_key`` (the sampler gives each episode's first). Not with
            ``jitter``, ``latency`` or redraws within episodes, which decide the
            interval themselves. Defaults to ``False``.

    Examples:
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from torchrl_tawm import LogUniformDt, VariableDtTransform
        >>> env = TransformedEnv(GymEnv("Pendulum-v1"), VariableDtTransform(LogUniformDt(0.01, 0.2)))
        >>> _ = env.set_seed(0)  # seeds the simulator and the sampler
        >>> td = env.rollout(5)
        >>> td["dt"].shape, td["next", "dt"].dtype
        (torch.Size([5, 1]), torch.float32)
        >>> bool((td["dt"] == td["dt"][0]).all())  # constant within the episode
        True
        >>> env = TransformedEnv(
        ...     GymEnv("Pendulum-v1"), VariableDtTransform(LogUniformDt(0.01, 0.2), segment_steps=2)
        ... )
        >>> dt = env.rollout(6)["dt"].flatten()
        >>> bool((dt[0::2] == dt[1::2]).all() and dt[1] != dt[2])  # a new Δt every 2 decisions
        True
        >>> env = TransformedEnv(GymEnv("Pendulum-v1"), VariableDtTransform(FixedDt(0.05), jitter=0.1))
        >>> _ = env.set_seed(0)
        >>> td = env.rollout(4)
        >>> td["dt_nominal"].flatten().tolist()
        [0.05000000074505806, 0.05000000074505806, 0.05000000074505806, 0.05000000074505806]
        >>> bool(((td["dt"] - 0.05).abs() <= 0.05 * 0.1 * 2 + 1e-7).all() and td["dt"].std() > 0)
        True
        >>> env = TransformedEnv(GymEnv("Pendulum-v1"), VariableDtTransform(FixedDt(0.05), latency=0.02))
        >>> td = env.rollout(3)
        >>> td["latency"].flatten().tolist()
        [0.019999999552965164, 0.019999999552965164, 0.019999999552965164]
        >>> bool((td["prev_action"][1:] == td["action"][:-1]).all() and (td["prev_action"][0] == 0).all())
        True
        >>> env = TransformedEnv(
        ...     GymEnv("Pendulum-v1"), VariableDtTransform(LogUniformDt(0.01, 0.2), policy_dt=True)
        ... )
        >>> td = env.reset()
        >>> td["dt"] = torch.tensor([0.15])  # the policy's choice, next to its action
        >>> td = env.step(env.rand_action(td))
        >>> td["next", "dt"].item(), env.transform.dt.item()  # the span run, in force until changed
        (0.15000000596046448, 0.15000000596046448)
    """

    def __init__(
        self,
        sampler: DtSampler,
        *,
        adapter: str | DtAdapter = "auto",
        per_step: bool = False,
        segment_steps: int | None = None,
        segment_time: float | None = None,
        max_time: float | None = None,
        min_steps: int | None = None,
        max_steps: int | None = None,
        jitter: float | None = None,
        jitter_bound: float = 2.0,
        latency: Latency | float | None = None,
        initial_action: torch.Tensor | float | None = None,
        dt_key: str = "dt",
        nominal_dt_key: str = "dt_nominal",
        latency_key: str = "latency",
        prev_action_key: str = "prev_action",
        truncated_key: str = "truncated",
        track_progress: bool = True,
        policy_dt: bool = False,
    ) -> None:
        if not isinstance(sampler, DtSampler):
            raise TypeError(
                f"sampler must be a DtSampler (LogUniformDt, UniformDt, FixedDt, ChoiceDt), "
                f"got {type(sampler).__name__}."
            )
        if max_time is not None:
            max_time = check_real("max_time", max_time, "an episode's length in seconds")
            max_time = float(check_dt(max_time, "max_time"))
        for name, value in (("min_steps", min_steps), ("max_steps", max_steps)):
            if value is not None:
                check_positive_int(name, value)
        if min_steps is not None and max_time is None:
            raise ValueError("min_steps only applies with max_time: pass max_time too.")
        if min_steps is not None and max_steps is not None and min_steps > max_steps:
            raise ValueError(f"min_steps={min_steps} must not exceed max_steps={max_steps}.")
        if sum((bool(per_step), segment_steps is not None, segment_time is not None)) > 1:
            raise ValueError(
                "Pass at most one of per_step, segment_steps and segment_time: each says when "
                f"a new Δt is drawn (got per_step={per_step}, segment_steps={segment_steps}, "
                f"segment_time={segment_time}); per_step=True is segment_steps=1."
            )
        if segment_steps is not None:
            check_positive_int("segment_steps", segment_steps)
        if segment_time is not None:
            segment_time = check_real("segment_time", segment_time, "a segment's length in seconds")
            segment_time = float(check_dt(segment_time, "segment_time"))
        if policy_dt:
            deciders = {
                "jitter": jitter,
                "latency": latency,
                "per_step": per_step or None,
                "segment_steps": segment_steps,
                "segment_time": segment_time,
            }
            given = [f"{name}={value!r}" for name, value in deciders.items() if value is not None]
            if given:
                raise ValueError(
                    f"policy_dt=True lets the policy decide how long each decision lasts; "
                    f"{', '.join(given)} would decide it too. Pass one or the other (a policy "
                    "that wants irregular intervals chooses them itself)."
                )
        jitter, jitter_bound = check_jitter(jitter, jitter_bound, dt_key, nominal_dt_key)
        latency = check_latency(
            latency, initial_action, dt_key, nominal_dt_key, latency_key, prev_action_key
        )
        out_keys = [dt_key] if jitter is None else [dt_key, nominal_dt_key]
        if latency is not None:
            out_keys += [latency_key, prev_action_key]
        super().__init__(in_keys=[], out_keys=out_keys)
        self._adapter_arg = adapter
        self.adapter: DtAdapter | None = adapter if isinstance(adapter, DtAdapter) else None
        self.per_step = bool(per_step)
        self.segment_steps = 1 if per_step else segment_steps
        self.segment_time = segment_time
        self.max_time = max_time
        self.min_steps = min_steps
        self.max_steps = max_steps
        self._steps: torch.Tensor | None = None
        self.dt_key = dt_key
        self.jitter = jitter
        self.jitter_bound = float(jitter_bound)
        self.nominal_dt_key = nominal_dt_key
        self._jitter_seed: int | None = None
        self._jitter_rng: torch.Generator | None = None
        self._nominal: torch.Tensor | None = None
        self.truncated_key = truncated_key
        self.track_progress = bool(track_progress)
        self.policy_dt = bool(policy_dt)
        self.num_steps = 0
        self._dt: torch.Tensor | None = None
        self._elapsed: torch.Tensor | None = None
        # the decisions and seconds of the segment in progress (segment redraws only)
        self._segment: tuple[torch.Tensor, torch.Tensor] | None = None
        self.latency = latency
        self.initial_action = check_initial_action(initial_action)
        self.latency_key = latency_key
        self.prev_action_key = prev_action_key
        # the latency's draws, ℓ in seconds, the action in force, and the step's input
        # that holds the new action (with latency only)
        self._latency_draw: torch.Tensor | None = None
        self._latency: torch.Tensor | None = None
        self._prev_action: torch.Tensor | None = None
        self._phase_input: TensorDictBase | None = None
        self._check_balanced(sampler)
        self.sampler = sampler
        self._check_latency()
        if isinstance(adapter, str):
            # validate the name now; the adapter itself is resolved once a parent exists.
            check_adapter_name(adapter)

    # ------------------------------------------------------------------ TorchRL's contract
    # Upstream's clone copies attributes shallowly: the adapter would keep driving the first
    # simulator and the sampler (and its generator) would be shared.
    #: The state of the episodes in progress: the Δt in force, the clocks, the latency's draws.
    _EPISODE = (
        "_nominal",
        "_dt",
        "_elapsed",
        "_steps",
        "_segment",
        "_latency_draw",
        "_latency",
        "_prev_action",
    )

    def clone(self) -> VariableDtTransform:
        """A copy for another environment: its own sampler, an unbound adapter, no episode state.

        The copy's sampler is a deep copy (same state, its own generator); an adapter given
        by name is chosen anew for the copy's environment, an adapter instance is copied
        unbound. The Δt in force and the episode clocks are not copied.
        """
        clone = super().clone()
        clone.sampler = copy.deepcopy(self.sampler)
        clone.adapter = None if self.adapter is None else self.adapter.unbound_copy()
        if isinstance(self._adapter_arg, DtAdapter):
            clone._adapter_arg = clone.adapter
        for name in (*self._EPISODE, "_phase_input"):
            setattr(clone, name, None)
        clone.latency = copy.deepcopy(self.latency)
        clone._jitter_rng = None if self._jitter_rng is None else self._jitter_generator_copy()
        return clone

    def get_extra_state(self) -> dict:
        """The sampler's state, the step count, the jitter's and latency's generators, and the episodes in progress.

        ``"episode"`` (after the first reset) holds the Δt in force, the episode clocks and
        the latency's draws, so that a copy of the simulator's state plus this resumes the
        episodes where they were (the recipe's checkpoints, docs/reliability.md).
        """
        state = {"sampler": self.sampler.state_dict(), "num_steps": self.num_steps}
        if self.jitter is not None:
            state["jitter"] = {"seed": self._jitter_seed, "rng": self._jitter().get_state()}
        if self.latency is not None:
            state["latency"] = self.latency.sampler.state_dict()
        if self._dt is not None:
            state["episode"] = copy.deepcopy({name: getattr(self, name) for name in self._EPISODE})
        return state

    def set_extra_state(self, state: dict) -> None:
        """Restore what :meth:`get_extra_state` saved; the Δt in force reaches the simulator at once."""
        self.sampler.load_state_dict(state["sampler"])
        self.num_steps = int(state["num_steps"])
        if self.jitter is not None and "jitter" in state:
            self._jitter_seed = state["jitter"]["seed"]
            self._jitter_rng = torch.Generator()
            self._jitter_rng.set_state(state["jitter"]["rng"])
        if self.latency is not None and "latency" in state:
            self.latency.sampler.load_state_dict(state["latency"])
        if "episode" in state:
            for name, value in copy.deepcopy(state["episode"]).items():
                setattr(self, name, value)
            if self.adapter is not None and self.adapter.bound:
                self.adapter.apply(self._dt, None)

    # ------------------------------------------------------------------ helpers
    @property
    def dt(self) -> torch.Tensor | None:
        """The Δt in force, shape ``[*batch, 1]`` (``None`` before the first reset)."""
        return self._dt

    @property
    def nominal_dt(self) -> torch.Tensor | None:
        """The sampler's Δt in force, around which ``jitter`` draws (:attr:`dt` without it)."""
        return self._nominal

    def _dt_bounds(self, jittered: bool = True) -> tuple[float, float]:
        """The least and the largest Δt the transform can run (the sampler's, widened by jitter)."""
        low, high = self.sampler.low, max(self._sampler_max(), self.sampler.low)
        if self.jitter is None or not jittered:
            return low, high
        spread = self.jitter * self.jitter_bound
        return low * (1 - spread), high * (1 + spread)

    def set_dt(self, dt: float) -> None:
        """Hold Δt fixed at ``dt`` from the next reset on (for evaluation)."""
        self.set_sampler(FixedDt(dt))

    def set_sampler(self, sampler: DtSampler) -> None:
        """Draw Δt from ``sampler`` from the next reset on."""
        if not isinstance(sampler, DtSampler):
            raise TypeError(f"sampler must be a DtSampler, got {type(sampler).__name__}.")
        self._check_balanced(sampler)
        previous, self.sampler = self.sampler, sampler
        try:
            self._check_latency()
        except ValueError:
            self.sampler = previous
            raise
        if self.parent is not None:
            self._bound_adapter()
            self._check_sampler_range()
        # The "dt" spec's bounds follow the sampler: drop the specs the env cached.
        container = self.container
        while isinstance(container, Transform):
            container = container.container
        if container is not None:
            container.empty_cache()

    @property
    def redraws(self) -> bool:
        """Whether Δt is redrawn within episodes (``per_step``, ``segment_steps``, ``segment_time``)."""
        return self.segment_steps is not None or self.segment_time is not None

    def _check_latency(self) -> None:
        if self.latency is not None:
            self.latency.check_against(self._dt_bounds()[0])

    def _check_balanced(self, sampler: DtSampler) -> None:
        check_balanced_draws(
            sampler,
            segment_steps=self.segment_steps,
            segment_time=self.segment_time,
            episode_limits={
                "max_time": self.max_time,
                "min_steps": self.min_steps,
                "max_steps": self.max_steps,
            },
        )

    def _base_env(self):
        parent = self.parent
        if parent is None:
            raise RuntimeError(
                "VariableDtTransform must be appended to a TransformedEnv: it drives the "
                "simulator, e.g. TransformedEnv(GymEnv('Pendulum-v1'), VariableDtTransform(s))."
            )
        return parent.base_env

    def _bound_adapter(self) -> DtAdapter:
        if self.adapter is None or not self.adapter.bound:
            env = self._base_env()
            self._check_alone()
            self.adapter = make_adapter(
                self.adapter if self.adapter is not None else self._adapter_arg, env
            )
            self.adapter.bind(env)
            self._check_sampler_range()
        return self.adapter

    def _check_alone(self) -> None:
        """Refuse a second VariableDtTransform on the same simulator: they would disagree on Δt."""
        top = self.container
        while isinstance(top, Transform):
            top = top.container
        transform = getattr(top, "transform", None)
        transforms = getattr(transform, "transforms", [transform])
        others = [t for t in transforms if isinstance(t, VariableDtTransform) and t is not self]
        if others:
            raise ValueError(
                f"This environment already has a VariableDtTransform ({others[0]!r}): two would "
                "each apply their own Δt to one simulator, and the data would say one while the "
                "simulator runs the other. Use one transform (set_sampler / set_dt change its Δt)."
            )

    def _check_sampler_range(self) -> None:
        adapter = self.adapter
        low, high = self._dt_bounds()
        for name, value in (("low", low), ("dt_max", high)):
            try:
                adapter.check_range(torch.tensor(value))
            except ValueError as err:
                # an adapter with its own wording (Meta-World's milliseconds) says it too
                own = type(adapter).range_message is not DtAdapter.range_message
                jittered = "" if self.jitter is None else f" with jitter={self.jitter}"
                raise ValueError(
                    f"The sampler {self.sampler!r}{jittered} can draw Δt={value!r} s ({name}), outside the "
                    f"range [{adapter.low!r}, {adapter.high!r}] s that {type(adapter).__name__} "
                    "honours for this environment."
                    + (f" {adapter.range_message(value)}" if own else "")
                ) from err

    def _sampler_max(self) -> float:
        return float(getattr(self.sampler, "dt_max", self.sampler.high))

    def _draw(self, batch_size: torch.Size, device: torch.device | None) -> torch.Tensor:
        dt = self.sampler.sample((*batch_size, 1))
        check_dt(dt, "the sampled dt")
        self.adapter.check_range(dt)
        return dt.to(device) if device is not None else dt

    # ------------------------------------------------------------------ env hooks
    def set_container(self, container) -> None:
        super().set_container(container)
        self._install_seed_hook()

    def _install_seed_hook(self) -> None:
        # TransformedEnv.set_seed seeds only the base env; transforms get no seed. The hook
        # makes env.set_seed(seed) seed the sampler too, so each batched worker (seeded
        # seed, seed+1, ...) draws its own reproducible Δt.
        try:
            env = self.container
        except ValueError:
            # Inside a Compose not yet attached to an environment (torchrl raises there);
            # attaching the Compose sets the container again and installs the hook.
            return
        while isinstance(env, Transform):
            env = env.container
        if env is None or isinstance(env.__dict__.get("set_seed"), _SeedHook):
            return
        env.__dict__["set_seed"] = _SeedHook(env.set_seed, self)

    def _reset_env_preprocess(self, tensordict: TensorDictBase | None) -> TensorDictBase | None:
        self._install_seed_hook()
        adapter = self._bound_adapter()
        env = self._base_env()
        if self.track_progress:
            self.sampler.set_progress(self.num_steps)
        batch_size = env.batch_size
        mask = None
        if tensordict is not None:
            reset = tensordict.get("_reset", None)
            if reset is not None:
                mask = reset.reshape(*batch_size, -1).any(-1, keepdim=True)
        new_dt = self._draw(batch_size, env.device)
        if self._dt is None or mask is None:
            self._nominal = new_dt
            self._dt = self._realize(new_dt)
            mask = None
        else:
            self._nominal = torch.where(mask, new_dt, self._nominal)
            self._dt = torch.where(mask, self._realize(self._nominal), self._dt)
        self._start_clocks(mask)
        if self.latency is not None:
            self._reset_latency(mask)
        adapter.apply(self._dt, mask)
        if tensordict is not None and self.dt_key in tensordict.keys():
            # A stale "dt" in the reset input must not override the Δt just applied.
            tensordict = tensordict.exclude(self.dt_key)
        return super()._reset_env_preprocess(tensordict)

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        if self._dt is None:  # called without _reset_env_preprocess: no parent env drove it
            self._base_env()
        tensordict_reset.set(self.dt_key, self._dt.clone())
        if self.jitter is not None:
            tensordict_reset.set(self.nominal_dt_key, self._nominal.clone())
        if self.latency is not None:
            tensordict_reset.set(self.latency_key, self._latency.clone())
            tensordict_reset.set(self.prev_action_key, self._prev_action.clone())
        return tensordict_reset

    # The inverse pass runs before the base environment steps: the policy's Δt reaches the
    # simulator there, so the decision runs for it.
    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        if self.policy_dt and self._dt is not None:
            self._apply_policy_dt(tensordict.get(self.dt_key, None))
        return super()._inv_call(tensordict)

    def _apply_policy_dt(self, dt: torch.Tensor | None) -> None:
        """Make the Δt the policy chose the one in force: checked, never clamped."""
        if dt is None:
            raise KeyError(
                f"VariableDtTransform(policy_dt=True) runs each decision for the Δt under "
                f"{self.dt_key!r} in the step's input, which lacks it: the policy writes it next "
                "to the action, or keeps the one the environment wrote."
            )
        if tuple(dt.shape) != tuple(self._dt.shape):
            raise ValueError(
                f"The policy's {self.dt_key!r} must have the shape of the environment's, "
                f"{list(self._dt.shape)}, got {list(dt.shape)}."
            )
        dt = check_dt(dt, name=f"the policy's {self.dt_key!r}").to(self._dt)
        bounds = self._dt_bounds()
        low, high = (torch.tensor(bound, dtype=dt.dtype) for bound in bounds)
        outside = (dt < low) | (dt > high)
        if outside.any():
            raise ValueError(
                f"The policy chose Δt={[round(v, 9) for v in dt[outside].tolist()]} s, outside "
                f"[{bounds[0]!r}, {bounds[1]!r}] s, the range of the sampler {self.sampler!r}, which bounds "
                "what a policy may choose under policy_dt=True: widen the sampler (Δt is not "
                "clamped)."
            )
        self.adapter.check_range(dt)
        changed = dt != self._dt
        if changed.any():
            self._dt = torch.where(changed, dt, self._dt)
            self._nominal = self._dt
            self.adapter.apply(self._dt, None if bool(changed.all()) else changed)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self._dt is None:
            self._base_env()  # without a parent env: the error that says where the transform goes
            raise RuntimeError("VariableDtTransform stepped before its environment was reset.")
        next_tensordict = self.adapter.step(tensordict, next_tensordict)
        span = self._dt
        if self.latency is not None:
            next_tensordict, span = self._second_phase(next_tensordict)
        self.num_steps += 1
        self._end_episodes(next_tensordict, span)
        if self.redraws:
            self._redraw(span)
        if self.jitter is not None:  # the next decision's interval, drawn as this one ends
            self._dt = self._realize(self._nominal)
            self.adapter.apply(self._dt, None)
            next_tensordict.set(self.nominal_dt_key, self._nominal.clone())
        next_tensordict.set(self.dt_key, self._dt.clone())
        if self.latency is not None:  # the next interval's ℓ and the action in force then
            if self.latency.per_step:
                self._latency_draw = self.latency.draw(self._dt.shape)
            self._latency = self.latency.seconds(self._latency_draw, self._dt)
            next_tensordict.set(self.latency_key, self._latency.clone())
            next_tensordict.set(self.prev_action_key, self._prev_action.clone())
        return next_tensordict

    # ------------------------------------------------------------------ specs
    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        parent = self.parent
        batch_size = parent.batch_size if parent is not None else torch.Size([])
        low, high = self._dt_bounds()
        keys = {self.dt_key: (low, high)}
        if self.jitter is not None:
            keys[self.nominal_dt_key] = self._dt_bounds(jittered=False)
        if self.latency is not None:
            keys[self.latency_key] = (0.0, self.latency.high(high))
            if parent is not None:
                observation_spec[self.prev_action_key] = self._action_spec().clone()
        for key, (low, high) in keys.items():
            observation_spec[key] = Bounded(
                low=low,
                high=high,
                shape=(*batch_size, 1),
                dtype=torch.float32,
                device=observation_spec.device,
            )
        return observation_spec

    def transform_state_spec(self, state_spec: Composite) -> Composite:
        if self.policy_dt:  # an input too: the step reads the policy's Δt there
            parent = self.parent
            batch_size = parent.batch_size if parent is not None else torch.Size([])
            low, high = self._dt_bounds()
            state_spec[self.dt_key] = Bounded(
                low=low, high=high, shape=(*batch_size, 1), dtype=torch.float32,
                device=state_spec.device,
            )  # fmt: skip
        return state_spec

    def transform_output_spec(self, output_spec: Composite) -> Composite:
        # Specs are computed once the transform sits in its final env: hook set_seed there.
        self._install_seed_hook()
        output_spec = super().transform_output_spec(output_spec)
        if self.max_time is not None or self.max_steps is not None:
            done_spec = output_spec["full_done_spec"]
            if self.truncated_key not in done_spec.keys():
                done_spec[self.truncated_key] = Categorical(
                    2,
                    shape=done_spec["done"].shape,
                    dtype=torch.bool,
                    device=done_spec.device,
                )
        return output_spec

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise RuntimeError(
            "VariableDtTransform drives a simulator and can only be used inside a "
            "TransformedEnv, not on a tensordict or in a replay buffer."
        )

    def __repr__(self) -> str:
        if self.per_step:
            extra = ", per_step=True"
        elif self.segment_steps is not None:
            extra = f", segment_steps={self.segment_steps}"
        elif self.segment_time is not None:
            extra = f", segment_time={self.segment_time}"
        else:
            extra = ""
        extra += f", jitter={self.jitter}" if self.jitter is not None else ""
        extra += f", latency={self.latency!r}" if self.latency is not None else ""
        extra += f", max_time={self.max_time}" if self.max_time is not None else ""
        extra += ", policy_dt=True" if self.policy_dt else ""
        return f"{type(self).__name__}(sampler={self.sampler!r}, adapter={self.adapter!r}{extra})"
