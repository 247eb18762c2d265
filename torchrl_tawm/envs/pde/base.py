"""The base of the batched PDE environments: :class:`PDEControlEnv`.

:class:`PDEControlEnv` holds what every task shares (specs, per-element sample times,
sensors, noise, rewards, resets, blow-ups, validation); :class:`SpectralPDEEnv`
(:mod:`torchrl_tawm.envs.pde.spectral`) adds the pseudo-spectral machinery of the
equations integrated by ETDRK4 (:mod:`torchrl_tawm.envs.pde.etdrk4`). The equations build on them
(:mod:`~torchrl_tawm.envs.pde.burgers`, :mod:`~torchrl_tawm.envs.pde.allen_cahn`,
:mod:`~torchrl_tawm.envs.pde.wave`).

The observation is the one after the step and the reward is
``-((x' - x*)ᵀ Q (x' - x*) + aᵀ R a)`` with ``x'`` the state after the step. With
``controlgym_compat=True`` the environment instead returns, like control-gym, the
observation of the state before the step and the cost of the state before the step.
"""

from __future__ import annotations

import abc
import math
from collections import OrderedDict
from collections.abc import Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

__all__ = ["PDEControlEnv"]


class _LRUCache(OrderedDict):
    """A dict keeping the ``maxsize`` most recently used entries.

    Δt drawn from a continuous distribution gives a new key per episode: an unbounded
    cache of Wave propagators (320 kB each) would grow without end.
    """

    def __init__(self, maxsize: int = 256) -> None:
        super().__init__()
        self.maxsize = maxsize

    def get(self, key, default=None):
        if key in self:
            self.move_to_end(key)
            return self[key]
        return default

    def put(self, key, value) -> None:
        self[key] = value
        self.move_to_end(key)
        while len(self) > self.maxsize:
            self.popitem(last=False)


class PDEControlEnv(EnvBase):
    """Base class of the batched PDE control environments.

    Subclasses define the grid, the actuators' support, the initial state
    distribution and :meth:`_advance`, the map from the state before a step to
    the state after it. This class handles specs, sample times, sensors, noise,
    rewards, resets, blow-ups and validation.

    Keyword Args:
        batch_size (int or sequence of int, optional): the batch of independent
            environments. Defaults to ``1`` (i.e. ``[1]``).
        device (torch.device or str, optional): where the physics runs. Defaults to ``"cpu"``.
        sample_time (float, optional): the default Δt of every element, in seconds.
        controlgym_compat (bool, optional): reproduce control-gym's one-step lag (the
            observation returned by a step is that of the state *before* the step) and its
            pre-step reward. Defaults to ``False``.
        sensor_noise (bool, optional): add Gaussian sensor noise of covariance
            ``sensor_noise_cov * I``. Defaults to ``True``.
        sensor_noise_cov (float, optional): defaults to control-gym's 0.25.
        process_noise_cov (float, optional): covariance of a Gaussian disturbance added to
            the state after each step. Defaults to control-gym's 0.0.
        seed (int, optional): seed of the environment's own generator.
        max_steps (int, optional): if given, an episode is truncated after this many steps.
            ``None`` (default) never truncates: recipes truncate with the Δt transform's
            physical-time limit (TAWM's ``clip(ceil(10 / Δt), 100, 500)`` decisions:
            ``VariableDtTransform(sampler, max_time=10, min_steps=100, max_steps=500)``, see
            :func:`~torchrl_tawm.envs.pde.episode_steps`) or a :class:`~torchrl.envs.StepCounter`.
            control-gym's ``n_steps`` is :attr:`controlgym_n_steps`.
        action_limit (float, optional): actions are clipped to ``[-action_limit, action_limit]``
            and the action spec is bounded accordingly. control-gym's default is ``None``
            (unbounded); ours is ``1.0``, the range a TD-MPC2 policy produces. ``None``
            gives an unbounded action spec and no clipping.
        Q_weight (float, optional): state cost weight (``Q = Q_weight * I``). Defaults to 1.
        R_weight (float, optional): action cost weight (``R = R_weight * I``). Defaults to 1.
        target_state (torch.Tensor, optional): the target state ``x*``. Defaults to zeros.
        return_state (bool, optional): also return the full state under ``"state"``
            (float64). Defaults to ``False``.
        write_dt (bool, optional): write the per-element Δt under ``"dt"`` (float32,
            ``[*batch, 1]``) so the environment can be used without the Δt transform.
            Leave it ``False`` under the transform, which writes ``"dt"`` itself.
            Defaults to ``False``.
        read_dt_on_reset (bool, optional): if the tensordict passed to :meth:`reset`
            carries ``"dt"``, use it as the sample time of the elements being reset.
            Defaults to ``True``.
        blowup_reward (float, optional): the reward of a step whose state stopped being
            finite (or whose cost overflows the reward dtype); the observation is then zeros and ``terminated`` and ``"blown_up"``
            are set. Defaults to ``-1e4``.
        dtype (torch.dtype, optional): dtype of observations, actions and rewards.
            Defaults to ``torch.float32``.
        physics_dtype (torch.dtype, optional): dtype of the state and the integration.
            Defaults to ``torch.float64``, which the control-gym parity needs;
            ``torch.float32`` is about 1.7x faster at batch 64 on CPU (more on GPUs with
            slow float64) and drifts from float64 by 1e-6 to 1e-4 (relative) over 10 to 50
            steps (Burgers at h = 1e-4 drifts most).
        dt_range (tuple of float, optional): see :attr:`dt_range`. Defaults to ``(1e-4, 10.0)``.

    Attributes:
        sample_time (torch.Tensor): float64, shape ``batch_size``, on ``device``: the Δt of
            each element, read at every step. It may be written in place
            (``env.sample_time[mask] = dt``); :meth:`set_sample_time` does the same with
            validation. Entries outside :attr:`dt_range` raise at the next step or reset.
        dt_range (tuple of float): the Δt range the environment honours, by default
            ``(1e-4, 10.0)`` s (the paper's [0.01, 1] lies well inside). Every Δt > 0 is
            integrated soundly (ETDRK4 with a partial last step, or Wave's exact
            propagator); the bounds are practical. Below 1e-4 s (control-gym's Burgers step)
            a decision changes the state by far less than the sensor noise and TAWM's
            ``log_time(Δt) = log10(Δt) + 5`` falls to 1 and then 0 (identity dynamics). Above 10 s a
            Burgers decision costs 1e4 ETDRK4 steps, Allen-Cahn has long saturated
            (growth rate V = 5 /s) and a Wave crosses the periodic domain. Pass ``dt_range``
            to change it.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.envs.pde import BurgersEnv, PDEControlEnv, WaveEnv
        >>> issubclass(BurgersEnv, PDEControlEnv), issubclass(WaveEnv, PDEControlEnv)
        (True, True)
        >>> env = WaveEnv(batch_size=2)
        >>> env.set_sample_time(torch.tensor([0.05, 0.2]))
        >>> env.sample_time
        tensor([0.0500, 0.2000], dtype=torch.float64)
        >>> env.rand_step(env.reset())["next", "reward"].shape
        torch.Size([2, 1])
    """

    #: control-gym's episode length for the task.
    controlgym_n_steps: int = 100
    _supports_set_state = True

    def __init__(
        self,
        *,
        batch_size: int | Sequence[int] = 1,
        device: torch.device | str = "cpu",
        sample_time: float,
        n_state: int,
        n_observation: int = 10,
        n_action: int = 8,
        domain_length: float,
        control_sup_width: float = 0.1,
        controlgym_compat: bool = False,
        sensor_noise: bool = True,
        sensor_noise_cov: float = 0.25,
        process_noise_cov: float = 0.0,
        seed: int | None = None,
        max_steps: int | None = None,
        action_limit: float | None = 1.0,
        Q_weight: float = 1.0,
        R_weight: float = 1.0,
        target_state: torch.Tensor | None = None,
        return_state: bool = False,
        write_dt: bool = False,
        read_dt_on_reset: bool = True,
        blowup_reward: float = -1e4,
        dtype: torch.dtype = torch.float32,
        physics_dtype: torch.dtype = torch.float64,
        dt_range: tuple[float, float] = (1e-4, 10.0),
    ) -> None:
        if isinstance(batch_size, int):
            batch_size = [batch_size]
        batch_size = torch.Size(batch_size)
        super().__init__(device=device, batch_size=batch_size)
        if n_state % 2:
            raise ValueError(f"n_state must be even, got {n_state}.")
        if control_sup_width * n_action > 1:
            raise ValueError(
                f"control_sup_width * n_action must be <= 1, got {control_sup_width} * {n_action}."
            )
        if max_steps is not None and max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer or None, got {max_steps}.")
        low, high = float(dt_range[0]), float(dt_range[1])
        if not (0 < low <= high and math.isfinite(high)):
            raise ValueError(f"dt_range must satisfy 0 < low <= high < inf, got {dt_range}.")
        self.dt_range = (low, high)
        self.n_state = n_state
        self.n_observation = n_observation
        self.n_action = n_action
        self.domain_length = float(domain_length)
        self.control_sup_width = control_sup_width
        self.controlgym_compat = controlgym_compat
        self.sensor_noise_cov = float(sensor_noise_cov) if sensor_noise else 0.0
        self.process_noise_cov = float(process_noise_cov)
        self.max_steps = max_steps
        self.action_limit = None if action_limit is None else float(action_limit)
        self.Q_weight = float(Q_weight)
        self.R_weight = float(R_weight)
        self.return_state = return_state
        self.write_dt = write_dt
        self.read_dt_on_reset = read_dt_on_reset
        self.blowup_reward = float(blowup_reward)
        self.obs_dtype = dtype
        if physics_dtype not in (torch.float32, torch.float64):
            raise ValueError(f"physics_dtype must be float32 or float64, got {physics_dtype}.")
        self.physics_dtype = physics_dtype
        self._numel = int(batch_size.numel())

        dev = self.device
        f64, pdt = torch.float64, physics_dtype
        self.target_state = (
            torch.zeros(n_state, dtype=pdt, device=dev)
            if target_state is None
            else torch.as_tensor(target_state, dtype=pdt, device=dev).reshape(n_state)
        )
        # sensors: one grid point each, evenly spaced over the state vector (as control-gym)
        self.sensor_index = torch.arange(n_observation, device=dev) * (n_state // n_observation)
        self.control_sup = self._compute_control_sup().to(dev, pdt)  # [n_state, n_action]

        self.sample_time = torch.full(batch_size, float(sample_time), dtype=f64, device=dev)
        self.set_sample_time(float(sample_time))
        self._plan_dt: torch.Tensor | None = None  # the Δt vector the current plan was made for

        n = self._numel
        self._state = torch.zeros(n, n_state, dtype=pdt, device=dev)
        self._obs = torch.zeros(n, n_observation, dtype=pdt, device=dev)
        self._step_count = torch.zeros(n, dtype=torch.long, device=dev)
        self._blown_up = torch.zeros(n, dtype=torch.bool, device=dev)
        self._make_specs()
        self._set_seed(seed)

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        bs, dev, dtype = self.batch_size, self.device, self.obs_dtype
        obs = {
            "observation": Unbounded(shape=(*bs, self.n_observation), dtype=dtype, device=dev),
            "blown_up": Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=dev),
        }
        if self.return_state:
            obs["state"] = Unbounded(
                shape=(*bs, self.n_state), dtype=self.physics_dtype, device=dev
            )
        if self.write_dt:
            obs["dt"] = Unbounded(shape=(*bs, 1), dtype=torch.float32, device=dev)
        self.observation_spec = Composite(obs, shape=bs, device=dev)
        if self.action_limit is None:
            self.action_spec = Unbounded(shape=(*bs, self.n_action), dtype=dtype, device=dev)
        else:
            self.action_spec = Bounded(
                -self.action_limit,
                self.action_limit,
                shape=(*bs, self.n_action),
                dtype=dtype,
                device=dev,
            )
        self.reward_spec = Unbounded(shape=(*bs, 1), dtype=dtype, device=dev)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=dev),
            terminated=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=dev),
            truncated=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=dev),
            shape=bs,
            device=dev,
        )

    # ------------------------------------------------------------ subclasses
    def _domain_coordinates(self, n_points: int) -> torch.Tensor:
        # control-gym: linspace(0, L - L / n, n)
        return torch.linspace(
            0.0,
            self.domain_length - self.domain_length / n_points,
            n_points,
            dtype=torch.float64,
        )

    def _support_block(self, n_points: int, offset: int = 0) -> torch.Tensor:
        """Indicator supports of the actuators, evenly spaced over ``n_points`` grid points."""
        sup = torch.zeros(self.n_state, self.n_action, dtype=torch.float64)
        width = self.control_sup_width * n_points
        spacing = int(n_points / self.n_action)
        for i in range(self.n_action):
            center = int((0.5 + i) * spacing + offset)
            sup[int(center - 0.5 * width) : int(center + 0.5 * width), i] = 1.0
        return sup

    def _compute_control_sup(self) -> torch.Tensor:
        return self._support_block(self.n_state)

    @abc.abstractmethod
    def _sample_init_state(self, n: int) -> torch.Tensor:
        """``n`` initial states drawn from the task's distribution, float64 ``[n, n_state]``."""

    @abc.abstractmethod
    def _advance(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The states after one step of each element's Δt, float64 ``[N, n_state]``."""

    def _build_plan(self, dt: torch.Tensor) -> None:
        """Precompute what depends on the Δt vector ``dt`` (float64, ``[N]``)."""

    # ------------------------------------------------------------- sample time
    def _check_dt_values(self, dt: torch.Tensor) -> None:
        low, high = self.dt_range
        if dt.numel() == 0:
            return
        bad = ~torch.isfinite(dt) | (dt < low * (1 - 1e-12)) | (dt > high * (1 + 1e-12))
        if bad.any():
            raise ValueError(
                f"{type(self).__name__}: got sample time(s) {dt[bad].tolist()[:5]} s; every Δt "
                f"must be finite and within dt_range={self.dt_range} (Δt <= 0 is never "
                "valid). Pass a Δt in range, or build the environment with a wider dt_range."
            )

    def set_sample_time(self, dt: float | torch.Tensor, mask: torch.Tensor | None = None) -> None:
        """Set the sample time of all elements, or of those selected by ``mask``.

        Args:
            dt (float or torch.Tensor): seconds; a scalar, or one value per selected element.
            mask (torch.Tensor, optional): boolean mask of shape ``batch_size`` (a trailing
                singleton dimension is accepted). Defaults to all elements.

        Raises:
            ValueError: if a Δt is not finite, is <= 0, or lies outside :attr:`dt_range`.

        Examples:
            >>> import torch
            >>> from torchrl_tawm.envs import BurgersEnv
            >>> env = BurgersEnv(batch_size=2)
            >>> env.set_sample_time(0.1, mask=torch.tensor([False, True]))
            >>> env.sample_time
            tensor([0.0500, 0.1000], dtype=torch.float64)
        """
        dt = torch.as_tensor(dt, dtype=torch.float64, device=self.device)
        self._check_dt_values(dt.reshape(-1))
        if mask is None:
            self.sample_time.copy_(dt.expand_as(self.sample_time) if dt.numel() == 1 else dt)
            return
        mask = torch.as_tensor(mask, device=self.device).to(torch.bool)
        if mask.shape != self.sample_time.shape:
            mask = mask.reshape(self.sample_time.shape)
        self.sample_time[mask] = dt.reshape(-1) if dt.numel() > 1 else dt.reshape(())

    def _maybe_rebuild_plan(self) -> None:
        dt = self.sample_time.reshape(-1)
        if self._plan_dt is not None and torch.equal(dt, self._plan_dt):
            return
        self._check_dt_values(dt)
        self._build_plan(dt)
        self._plan_dt = dt.clone()

    # ------------------------------------------------------------------ helpers
    def _observe(self, state: torch.Tensor) -> torch.Tensor:
        obs = state.index_select(-1, self.sensor_index)
        if self.sensor_noise_cov > 0:
            obs = obs + math.sqrt(self.sensor_noise_cov) * torch.randn(
                obs.shape, dtype=obs.dtype, device=obs.device, generator=self._rng
            )
        return obs

    def _uniform(self, n: int, mean: float, width: float) -> torch.Tensor:
        u = torch.rand(n, dtype=torch.float64, device=self.device, generator=self._rng)
        return mean + (u - 0.5) * width

    def _cost(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        err = state - self.target_state
        return self.Q_weight * err.square().sum(-1) + self.R_weight * action.square().sum(-1)

    def _shape_out(self, x: torch.Tensor, dtype: torch.dtype | None = None) -> torch.Tensor:
        x = x.reshape(*self.batch_size, *x.shape[1:])
        return x if dtype is None else x.to(dtype)

    def _fill_out(self, out: dict) -> TensorDict:
        if self.return_state:
            out["state"] = self._shape_out(self._state.clone())
        if self.write_dt:
            out["dt"] = self.sample_time.to(torch.float32).unsqueeze(-1)
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    # ------------------------------------------------------------------- EnvBase
    def _set_seed(self, seed: int | None) -> None:
        self._rng = torch.Generator(device=self.device)
        if seed is None:
            self._rng.seed()
        else:
            self._rng.manual_seed(int(seed))

    def _reset(
        self, tensordict: TensorDictBase | None = None, set_state: bool = False, **kwargs
    ) -> TensorDictBase:
        n = self._numel
        mask = None
        if tensordict is not None:
            mask = tensordict.get("_reset", None)
        if mask is None:
            mask = torch.ones(n, dtype=torch.bool, device=self.device)
        else:
            mask = mask.reshape(n).to(self.device)
        if tensordict is not None and self.read_dt_on_reset:
            dt = tensordict.get("dt", None)
            if dt is not None:
                dt = torch.as_tensor(dt, dtype=torch.float64, device=self.device).reshape(n)
                self.set_sample_time(dt[mask], mask.reshape(self.batch_size))
        self._check_dt_values(self.sample_time.reshape(-1)[mask])

        idx = mask.nonzero().squeeze(-1)
        state = None
        if set_state and tensordict is not None:
            state = tensordict.get("state", None)
            if state is None:
                raise KeyError(
                    f"{type(self).__name__}.reset(set_state=True) needs the initial states under "
                    f'"state" (shape [*batch_size, {self.n_state}]).'
                )
            state = torch.as_tensor(state, dtype=self.physics_dtype, device=self.device)
            if state.shape != (*self.batch_size, self.n_state):
                raise ValueError(
                    f'"state" must have shape {(*self.batch_size, self.n_state)}, got '
                    f"{tuple(state.shape)}."
                )
            state = state.reshape(n, self.n_state).index_select(0, idx)
        else:
            state = self._sample_init_state(idx.numel()).to(self.physics_dtype)
        self._state.index_copy_(0, idx, state)
        self._obs.index_copy_(0, idx, self._observe(state))
        self._step_count.index_fill_(0, idx, 0)
        self._blown_up.index_fill_(0, idx, False)
        zeros = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        out = {
            "observation": self._shape_out(self._obs, self.obs_dtype),
            "blown_up": zeros.clone(),
            "done": zeros.clone(),
            "terminated": zeros.clone(),
            "truncated": zeros,
        }
        return self._fill_out(out)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        expected = (*self.batch_size, self.n_action)
        if action.shape != expected:
            raise ValueError(
                f"{type(self).__name__}: expected an action of shape {expected}, got "
                f"{tuple(action.shape)}."
            )
        # a cast would run an integer or boolean action as its value silently: refuse it
        if not action.is_floating_point():
            raise TypeError(
                f"{type(self).__name__}: the action must be floating point (the action spec's "
                f"dtype is {self.action_spec.dtype}), got {action.dtype}. Cast it first, e.g. "
                f"action.to({self.action_spec.dtype})."
            )
        action = action.to(self.physics_dtype).reshape(self._numel, self.n_action)
        if not bool(torch.isfinite(action).all()):
            raise ValueError(
                f"{type(self).__name__}: the action contains NaN or infinite values: "
                f"{action[~torch.isfinite(action).all(-1)][:2].tolist()}."
            )
        if self.action_limit is not None:
            action = action.clamp(-self.action_limit, self.action_limit)
        self._maybe_rebuild_plan()

        prev = self._state
        with torch.inference_mode():  # skips autograd bookkeeping: ~15% on small batches
            nxt = self._advance(prev, action)
        nxt = nxt.clone()  # a normal tensor again, so that resets may write into it
        if self.process_noise_cov > 0:
            nxt = nxt + math.sqrt(self.process_noise_cov) * torch.randn(
                nxt.shape, dtype=nxt.dtype, device=nxt.device, generator=self._rng
            )
        if self.controlgym_compat:
            obs = self._observe(prev)
            cost = self._cost(prev, action)
        else:
            obs = self._observe(nxt)
            cost = self._cost(nxt, action)
        # blown up: a non-finite state, or a cost beyond the reward dtype's range
        finite = torch.isfinite(nxt).all(-1) & torch.isfinite(cost.to(self.obs_dtype))
        blown = ~finite | self._blown_up
        reward = torch.where(blown, torch.full_like(cost, self.blowup_reward), -cost)
        if not bool(finite.all()):
            obs = torch.where(blown.unsqueeze(-1), torch.zeros_like(obs), obs)
        self._state = nxt
        self._obs = obs
        self._blown_up = blown
        self._step_count += 1
        terminated = blown.unsqueeze(-1)
        if self.max_steps is None:
            truncated = torch.zeros_like(terminated)
        else:
            truncated = (self._step_count >= self.max_steps).unsqueeze(-1)
        out = {
            "observation": self._shape_out(obs, self.obs_dtype),
            "reward": self._shape_out(reward.unsqueeze(-1), self.obs_dtype),
            "blown_up": self._shape_out(terminated.clone()),
            "terminated": self._shape_out(terminated),
            "truncated": self._shape_out(truncated),
            "done": self._shape_out(terminated | truncated),
        }
        return self._fill_out(out)

    def simulator_state(self) -> dict[str, torch.Tensor]:
        """What the next steps depend on: states, observations, counters, sample times, the generator.

        :meth:`load_simulator_state` of a copy built with the same arguments continues the
        episodes in progress bit for bit (the recipe's checkpoints keep it).

        Examples:
            >>> import torch
            >>> from torchrl_tawm.envs import BurgersEnv
            >>> env = BurgersEnv(batch_size=2, seed=0)
            >>> start = env.reset().set("action", torch.full((2, env.n_action), 0.1))
            >>> saved = env.simulator_state()
            >>> first = env.step(start.clone())["next", "observation"]
            >>> other = BurgersEnv(batch_size=2, seed=1)
            >>> _ = other.reset()
            >>> other.load_simulator_state(saved)
            >>> torch.equal(other.step(start.clone())["next", "observation"], first)
            True
        """
        return {
            "state": self._state.clone(),
            "obs": self._obs.clone(),
            "step_count": self._step_count.clone(),
            "blown_up": self._blown_up.clone(),
            "sample_time": self.sample_time.clone(),
            "rng": self._rng.get_state(),
        }

    def load_simulator_state(self, state: dict[str, torch.Tensor]) -> None:
        """Continue from what :meth:`simulator_state` returned (same batch size and state size)."""
        if tuple(state["state"].shape) != tuple(self._state.shape):
            raise ValueError(
                f"{type(self).__name__}: the saved states have shape {tuple(state['state'].shape)}, "
                f"this environment's {tuple(self._state.shape)}: load them into one built with "
                "the same batch_size and n_state."
            )
        self._state = state["state"].clone().to(self.device)
        self._obs = state["obs"].clone().to(self.device)
        self._step_count = state["step_count"].clone().to(self.device)
        self._blown_up = state["blown_up"].clone().to(self.device)
        self.set_sample_time(state["sample_time"])
        self._rng.set_state(state["rng"])

    @property
    def state(self) -> torch.Tensor:
        """The current states (``physics_dtype``), shape ``[*batch_size, n_state]`` (a copy)."""
        return self._shape_out(self._state.clone())
