"""Time-step (Δt) samplers: seeded sources of Δt for :class:`~torchrl_tawm.VariableDtTransform`.

Per-range (:class:`LogUniformDt`, :class:`UniformDt`), fixed (:class:`FixedDt`), finite
(:class:`ChoiceDt`), balanced over transitions (:class:`TransitionBalancedDt`), with an
optional :class:`PiecewiseConstantSchedule` for the upper bound. Built on
:mod:`torchrl_tawm.dt` only.
"""

from __future__ import annotations

import abc
import math
import os
from collections.abc import Callable, Mapping, Sequence

import torch

from torchrl_tawm.dt import check_positive_int, check_seconds, episode_steps

__all__ = [
    "DtSampler",
    "LogUniformDt",
    "UniformDt",
    "FixedDt",
    "ChoiceDt",
    "TransitionBalancedDt",
    "PiecewiseConstantSchedule",
    "check_balanced_draws",
]


class PiecewiseConstantSchedule:
    """A schedule for ``dt_max``: a constant value on each interval of training progress.

    Args:
        milestones (mapping of int to float): ``{progress: dt_max}``; the value of
            the largest milestone not above the current progress applies. A
            milestone at ``0`` is required.

    Examples:
        >>> from torchrl_tawm import PiecewiseConstantSchedule
        >>> schedule = PiecewiseConstantSchedule({0: 0.02, 100_000: 0.03, 200_000: 0.05})
        >>> schedule(0), schedule(150_000), schedule(10**6)
        (0.02, 0.03, 0.05)
    """

    def __init__(self, milestones: Mapping[int, float]) -> None:
        if not milestones:
            raise ValueError("milestones must not be empty.")
        items = sorted(
            (int(k), check_seconds(f"milestones[{k}]", v)) for k, v in milestones.items()
        )
        if items[0][0] != 0:
            raise ValueError(
                f"milestones must start at progress 0, got first milestone {items[0][0]}."
            )
        self.milestones = items

    def __call__(self, progress: int) -> float:
        value = self.milestones[0][1]
        for start, dt_max in self.milestones:
            if progress >= start:
                value = dt_max
        return value

    def __repr__(self) -> str:
        return f"{type(self).__name__}({dict(self.milestones)})"


class DtSampler(abc.ABC):
    """Base class of the Δt samplers: a seeded source of time steps in seconds.

    Each sampler owns a :class:`torch.Generator`. With ``seed=None`` it is seeded
    from fresh entropy the first time it is used in a process, so that copies
    sent to :class:`~torchrl.envs.ParallelEnv` workers differ;
    :meth:`set_seed` (called by :meth:`~torchrl.envs.EnvBase.set_seed` through
    :class:`~torchrl_tawm.VariableDtTransform`) makes draws reproducible.

    Subclasses implement :meth:`_sample` and :attr:`low` / :attr:`high`.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.samplers import DtSampler
        >>> class HalvingDt(DtSampler):  # 0.2, 0.1 or 0.05 s, with equal probability
        ...     low, high = 0.05, 0.2
        ...     def _sample(self, shape):
        ...         k = torch.randint(0, 3, shape, generator=self.generator)
        ...         return 0.2 / 2.0**k
        >>> sampler = HalvingDt(seed=0)
        >>> sorted(set(sampler.sample((100,)).tolist()))
        [0.05000000074505806, 0.10000000149011612, 0.20000000298023224]
    """

    def __init__(self, seed: int | None = None) -> None:
        self._seed = seed
        self._generator: torch.Generator | None = None
        self._pid: int | None = None
        self.progress = 0

    # -- randomness ---------------------------------------------------------------
    @property
    def generator(self) -> torch.Generator:
        if self._generator is None or (self._seed is None and self._pid != os.getpid()):
            self._generator = torch.Generator()
            seed = self._seed
            if seed is None:
                seed = int.from_bytes(os.urandom(8), "little") >> 1
            self._generator.manual_seed(seed)
            self._pid = os.getpid()
        return self._generator

    def set_seed(self, seed: int) -> None:
        """Re-seed the sampler's generator."""
        self._seed = int(seed)
        self._generator = None

    def state_dict(self) -> dict:
        """The generator's state and the training progress, for checkpoints."""
        return {"rng_state": self.generator.get_state(), "progress": self.progress}

    def load_state_dict(self, state_dict: dict) -> None:
        self.generator.set_state(state_dict["rng_state"])
        self.set_progress(state_dict["progress"])

    def _uniform(self, shape: torch.Size) -> torch.Tensor:
        return torch.rand(shape, generator=self.generator, dtype=torch.float64)

    # -- range and progress -------------------------------------------------------
    @property
    @abc.abstractmethod
    def low(self) -> float:
        """The smallest Δt the sampler can draw."""

    @property
    @abc.abstractmethod
    def high(self) -> float:
        """The largest Δt the sampler can draw (at the current progress)."""

    def set_progress(self, progress: int) -> None:
        """Tell the sampler how far training has gone (environment steps)."""
        if progress < 0:
            raise ValueError(f"progress must be non-negative, got {progress}.")
        self.progress = int(progress)

    # -- sampling -----------------------------------------------------------------
    def sample(self, shape: Sequence[int] | torch.Size = ()) -> torch.Tensor:
        """Draw time steps.

        Args:
            shape (sequence of int, optional): the shape of the draw. Defaults to ``()``.

        Returns:
            A float32 tensor of Δt in seconds of the given shape.
        """
        return self._sample(torch.Size(shape)).to(torch.float32)

    @abc.abstractmethod
    def _sample(self, shape: torch.Size) -> torch.Tensor:
        """Draw float64 time steps of ``shape``."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(low={self.low}, high={self.high})"


class _RangeDt(DtSampler):
    def __init__(
        self,
        dt_min: float,
        dt_max: float,
        *,
        seed: int | None = None,
        schedule: Callable[[int], float] | None = None,
    ) -> None:
        super().__init__(seed)
        self.dt_min = check_seconds("dt_min", dt_min)
        self.dt_max = check_seconds("dt_max", dt_max)
        if self.dt_min > self.dt_max:
            raise ValueError(
                f"dt_min must not exceed dt_max, got dt_min={self.dt_min!r} > dt_max={self.dt_max!r}."
            )
        self.schedule = schedule
        if schedule is not None:
            self._scheduled_high(0)

    def _scheduled_high(self, progress: int) -> float:
        if self.schedule is None:
            return self.dt_max
        high = check_seconds("schedule(progress)", self.schedule(progress))
        if high < self.dt_min:
            raise ValueError(
                f"schedule({progress}) returned dt_max={high!r}, below dt_min={self.dt_min!r}."
            )
        if high > self.dt_max:
            raise ValueError(
                f"schedule({progress}) returned dt_max={high!r}, above the sampler's "
                f"dt_max={self.dt_max!r}; widen dt_max to the schedule's largest value."
            )
        return high

    @property
    def low(self) -> float:
        return self.dt_min

    @property
    def high(self) -> float:
        return self._scheduled_high(self.progress)


class LogUniformDt(_RangeDt):
    """Δt drawn log-uniformly in ``[dt_min, dt_max]`` (the paper's default).

    Args:
        dt_min (float): the smallest time step, in seconds; positive.
        dt_max (float): the largest time step, in seconds; not below ``dt_min``.

    Keyword Args:
        seed (int, optional): seeds the sampler's own generator.
        schedule (callable, optional): maps training progress (environment
            steps, see :meth:`~DtSampler.set_progress`) to the current upper
            bound, which must lie in ``[dt_min, dt_max]``; for example a
            :class:`PiecewiseConstantSchedule`.

    Examples:
        >>> from torchrl_tawm import LogUniformDt
        >>> sampler = LogUniformDt(0.01, 0.2, seed=0)
        >>> dt = sampler.sample((1000,))
        >>> bool(dt.min() >= 0.01 and dt.max() <= 0.2)
        True
    """

    def _sample(self, shape: torch.Size) -> torch.Tensor:
        log_low, log_high = math.log(self.low), math.log(self.high)
        return torch.exp(log_low + (log_high - log_low) * self._uniform(shape)).clamp(
            self.low, self.high
        )


class UniformDt(_RangeDt):
    """Δt drawn uniformly in ``[dt_min, dt_max]``.

    Takes the same arguments as :class:`LogUniformDt`.

    Examples:
        >>> from torchrl_tawm import UniformDt
        >>> UniformDt(0.01, 0.2, seed=0).sample((2,)).shape
        torch.Size([2])
    """

    def _sample(self, shape: torch.Size) -> torch.Tensor:
        return self.low + (self.high - self.low) * self._uniform(shape)


class FixedDt(DtSampler):
    """Always the same Δt: for evaluation and for fixed-rate baselines.

    Examples:
        >>> from torchrl_tawm import FixedDt
        >>> FixedDt(0.05).sample((3,))
        tensor([0.0500, 0.0500, 0.0500])
    """

    def __init__(self, dt: float) -> None:
        super().__init__(seed=0)
        self.dt = check_seconds("dt", dt)

    @property
    def low(self) -> float:
        return self.dt

    @property
    def high(self) -> float:
        return self.dt

    def _sample(self, shape: torch.Size) -> torch.Tensor:
        return torch.full(shape, self.dt, dtype=torch.float64)

    def __repr__(self) -> str:
        return f"FixedDt({self.dt})"


class ChoiceDt(DtSampler):
    """Δt drawn from a finite set of values, uniformly or with given probabilities.

    Args:
        values (sequence of float): the time steps, in seconds.
        probs (sequence of float, optional): their probabilities; uniform if omitted.

    Keyword Args:
        seed (int, optional): seeds the sampler's own generator.

    Examples:
        >>> import torch
        >>> from torchrl_tawm import ChoiceDt
        >>> sampler = ChoiceDt([0.01, 0.05, 0.1], seed=0)
        >>> torch.isin(sampler.sample((100,)), torch.tensor([0.01, 0.05, 0.1])).all()
        tensor(True)
    """

    def __init__(
        self,
        values: Sequence[float],
        probs: Sequence[float] | None = None,
        *,
        seed: int | None = None,
    ) -> None:
        super().__init__(seed)
        values = list(values)
        if not values:
            raise ValueError("values must hold at least one time step, got an empty sequence.")
        self.values = torch.tensor(
            [check_seconds(f"values[{i}]", v) for i, v in enumerate(values)], dtype=torch.float64
        )
        if probs is None:
            self.probs = torch.full((len(values),), 1.0 / len(values), dtype=torch.float64)
        else:
            probs = torch.as_tensor(list(probs), dtype=torch.float64)
            if probs.shape != self.values.shape:
                raise ValueError(
                    f"probs must have one entry per value ({len(values)}), got {probs.numel()}."
                )
            if not torch.isfinite(probs).all() or (probs < 0).any() or probs.sum() <= 0:
                raise ValueError(
                    f"probs must be finite, non-negative and not all zero, got {probs.tolist()}."
                )
            self.probs = probs / probs.sum()

    @property
    def low(self) -> float:
        return float(self.values[self.probs > 0].min())

    @property
    def high(self) -> float:
        return float(self.values[self.probs > 0].max())

    def _sample(self, shape: torch.Size) -> torch.Tensor:
        n = max(shape.numel(), 1)
        index = torch.multinomial(self.probs, n, replacement=True, generator=self.generator)
        return self.values[index[: shape.numel()]].reshape(shape)

    def __repr__(self) -> str:
        return f"ChoiceDt({self.values.tolist()})"


class TransitionBalancedDt(DtSampler):
    """Per-episode Δt drawn so that the *transitions*, not the episodes, follow ``target``.

    An episode of ``max_time`` seconds at Δt holds ``n(Δt) = clip(ceil(T / Δt), min, max)``
    decisions (:func:`episode_steps`), so drawing the episodes' Δt from ``target`` leaves
    large Δt rare among the transitions a replay buffer holds. This sampler draws an
    episode's Δt with density proportional to ``target(Δt) / n(Δt)``: over many
    episodes, the transitions at each Δt are then in the proportions of ``target``. With
    ``n = T / Δt`` a log-uniform target gives uniform episodes.

    Draws are exact (rejection from ``target``, accepting Δt with probability
    ``n(Δt_max) / n(Δt)``) and use ``target``'s generator, so seeding, ``state_dict``,
    the range and a ``schedule`` are the target's.

    Args:
        target (DtSampler): the distribution the transitions should follow, e.g.
            ``LogUniformDt(0.01, 0.16)``.

    Keyword Args:
        max_time (float): the episode's duration in seconds (the
            :class:`~torchrl_tawm.VariableDtTransform`'s ``max_time``, which must
            match).
        min_steps (int, optional): the least decisions of an episode. Defaults to ``None``.
        max_steps (int, optional): the most decisions of an episode. Defaults to ``None``.

    Examples:
        >>> import torch
        >>> from torchrl_tawm import LogUniformDt, TransitionBalancedDt
        >>> from torchrl_tawm.dt import episode_steps
        >>> sampler = TransitionBalancedDt(LogUniformDt(0.01, 0.16, seed=0), max_time=10.0)
        >>> dt = sampler.sample((4000,))
        >>> steps = torch.tensor([episode_steps(d, 10.0) for d in dt.tolist()])
        >>> at_top = steps[dt >= 0.08].sum() / steps.sum()  # log-uniform: 1/4 of transitions
        >>> abs(at_top.item() - 0.25) < 0.02
        True
    """

    def __init__(
        self,
        target: DtSampler,
        *,
        max_time: float,
        min_steps: int | None = None,
        max_steps: int | None = None,
    ) -> None:
        if not isinstance(target, DtSampler):
            raise TypeError(f"target must be a DtSampler, got {type(target).__name__}.")
        if isinstance(target, TransitionBalancedDt):
            raise ValueError("target is already a TransitionBalancedDt: balance it once.")
        super().__init__(seed=None)
        self.target = target
        self.max_time = check_seconds("max_time", max_time)
        for name, value in (("min_steps", min_steps), ("max_steps", max_steps)):
            if value is not None:
                check_positive_int(name, value)
        if min_steps is not None and max_steps is not None and min_steps > max_steps:
            raise ValueError(f"min_steps={min_steps} must not exceed max_steps={max_steps}.")
        self.min_steps = min_steps
        self.max_steps = max_steps

    @property
    def limits(self) -> dict:
        """The episode-length rule, as ``VariableDtTransform`` takes it."""
        return {"max_time": self.max_time, "min_steps": self.min_steps, "max_steps": self.max_steps}

    # The target owns the randomness and the progress: one generator, one state.
    @property
    def generator(self) -> torch.Generator:
        return self.target.generator

    def set_seed(self, seed: int) -> None:
        self.target.set_seed(seed)

    def state_dict(self) -> dict:
        return self.target.state_dict()

    def load_state_dict(self, state_dict: dict) -> None:
        self.target.load_state_dict(state_dict)

    def set_progress(self, progress: int) -> None:
        self.target.set_progress(progress)

    @property
    def progress(self) -> int:
        return self.target.progress

    @progress.setter
    def progress(self, value: int) -> None:
        # DtSampler.__init__ sets it before the target is attached.
        if "target" in self.__dict__:
            self.target.progress = value

    @property
    def low(self) -> float:
        return self.target.low

    @property
    def high(self) -> float:
        return self.target.high

    @property
    def dt_max(self) -> float:
        """The largest Δt over the whole schedule (the target's)."""
        return float(getattr(self.target, "dt_max", self.target.high))

    def _steps(self, dt: torch.Tensor) -> torch.Tensor:
        """Each draw's decisions, counted at the float32 Δt the transform applies."""
        values = dt.to(torch.float32).reshape(-1).tolist()
        return torch.tensor([episode_steps(v, **self.limits) for v in values], dtype=torch.float64)

    def _sample(self, shape: torch.Size) -> torch.Tensor:
        n = shape.numel()
        fewest = self._steps(torch.tensor([self.high]))
        out = torch.empty(0, dtype=torch.float64)
        while out.numel() < n:
            candidates = self.target._sample(torch.Size([max(n - out.numel(), 1)]))
            steps = self._steps(candidates)
            accept = self._uniform(candidates.shape) * steps < fewest
            out = torch.cat([out, candidates[accept]])
        return out[:n].reshape(shape)

    def __repr__(self) -> str:
        limits = "".join(
            f", {k}={v}" for k, v in self.limits.items() if v is not None and k != "max_time"
        )
        return f"{type(self).__name__}({self.target!r}, max_time={self.max_time}{limits})"


def check_balanced_draws(
    sampler: DtSampler,
    *,
    segment_steps: int | None,
    segment_time: float | None,
    episode_limits: dict,
) -> None:
    """Refuse a :class:`TransitionBalancedDt` that counts a draw's decisions otherwise than a
    :class:`~torchrl_tawm.VariableDtTransform` with these settings runs them."""
    if not isinstance(sampler, TransitionBalancedDt):
        return
    if segment_steps is not None:
        raise ValueError(
            f"{sampler!r} balances draws that last a span of time, but this transform "
            f"redraws Δt every {segment_steps} decision(s): every draw already holds "
            "the same number of transitions. Pass its target sampler instead."
        )
    if segment_time is not None:
        expected = {"max_time": segment_time, "min_steps": None, "max_steps": None}
        what = f"segment_time={segment_time}"
    else:
        expected = dict(episode_limits)
        what = "the episode limits " + ", ".join(f"{k}={v}" for k, v in expected.items())
    if sampler.limits != expected:
        raise ValueError(
            f"{sampler!r} counts each draw's decisions with {sampler.limits}, but this "
            f"transform runs {what}: build it with those, so that the transitions it "
            "balances are the ones collected."
        )
