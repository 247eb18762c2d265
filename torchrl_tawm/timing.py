"""Deployment timing: a control loop that jitters, and commands that arrive late.

Jitter: each decision's interval is drawn around the nominal Δt
(:class:`~torchrl_tawm.VariableDtTransform` ``jitter=``; :class:`JitterDraws`).

Latency: a command computed from an observation reaches the actuators ``ℓ`` seconds
late: for the first ``ℓ`` of the interval the previous action is still in
force, for the remaining ``Δt - ℓ`` the new one. :class:`Latency` says how
``ℓ`` is drawn; :class:`~torchrl_tawm.VariableDtTransform` (``latency=``) runs
the two phases on the simulator, and :class:`~torchrl_tawm.TAWMLoss` and
:class:`~torchrl_tawm.TAWMPlanner` (``latency=True``) model them as two
dynamics steps.
"""

from __future__ import annotations

import math
from numbers import Real

import torch
from tensordict import TensorDictBase

from torchrl_tawm._upstream import base_step, transform_step
from torchrl_tawm.dt import DT_RTOL, check_dt, check_real, check_seconds
from torchrl_tawm.samplers import DtSampler, FixedDt

__all__ = [
    "Latency",
    "LatencyPhases",
    "JitterDraws",
    "check_jitter",
    "check_initial_action",
    "check_latency",
]


def check_jitter(
    jitter: float | None, jitter_bound: float, dt_key, nominal_dt_key
) -> tuple[float | None, float]:
    """``jitter`` and ``jitter_bound`` as floats, refused where Δt could reach zero."""
    jitter_bound = check_real(
        "jitter_bound",
        jitter_bound,
        "where the jitter's normal draws are truncated, in standard deviations",
    )
    if jitter is None:
        return None, jitter_bound
    jitter = check_real("jitter", jitter, "the relative spread of each decision's Δt, e.g. 0.1")
    if not (math.isfinite(jitter) and jitter >= 0):
        raise ValueError(f"jitter must be a finite spread >= 0, got {jitter}.")
    if not (math.isfinite(jitter_bound) and jitter_bound > 0):
        raise ValueError(f"jitter_bound must be positive and finite, got {jitter_bound}.")
    if jitter * jitter_bound >= 1:
        raise ValueError(
            f"jitter={jitter} with jitter_bound={jitter_bound} can draw Δt = nominal × "
            f"(1 - {jitter * jitter_bound:g}), which is not positive: keep "
            "jitter × jitter_bound below 1."
        )
    if nominal_dt_key == dt_key:
        raise ValueError(
            f"nominal_dt_key and dt_key are both {dt_key!r}: the nominal and the "
            "realized Δt need two keys."
        )
    return jitter, jitter_bound


def check_initial_action(initial_action: torch.Tensor | float | None) -> torch.Tensor | None:
    """``initial_action`` as a tensor: numbers, or a tensor (or sequence) of them.

    A ``bool`` (or a boolean tensor) is refused rather than run as ``1.0``; its shape is
    checked against the action spec at the first reset, where the spec is known.
    """
    if initial_action is None:
        return None
    expected = "a number or a tensor of the action's shape, e.g. torch.zeros(action_dim)"
    if isinstance(initial_action, (bool, str)):
        raise TypeError(f"initial_action must be {expected}, got {initial_action!r}.")
    try:
        action = torch.as_tensor(initial_action)
    except (TypeError, ValueError, RuntimeError) as err:
        raise TypeError(
            f"initial_action must be {expected}, got {initial_action!r} "
            f"({type(initial_action).__name__})."
        ) from err
    if action.dtype == torch.bool or action.is_complex():
        raise TypeError(f"initial_action must be {expected}, got a tensor of {action.dtype}.")
    return action


def check_latency(latency, initial_action, *keys) -> Latency | None:
    """``latency`` as a :class:`Latency` (a number is a fixed ℓ in seconds), its keys distinct."""
    if latency is None:
        if initial_action is not None:
            raise ValueError(
                "initial_action is the action in force under latency: pass latency too."
            )
        return None
    if len(set(keys)) < len(keys):
        names = "dt_key, nominal_dt_key, latency_key and prev_action_key"
        raise ValueError(f"{names} must differ, got {', '.join(map(repr, keys))}.")
    return latency if isinstance(latency, Latency) else Latency(latency)


def _truncated_normal(shape: torch.Size, bound: float, generator: torch.Generator) -> torch.Tensor:
    """Standard normal draws truncated to ``[-bound, bound]`` (by redrawing those outside)."""
    out = torch.randn(shape, generator=generator, dtype=torch.float64)
    outside = out.abs() > bound
    while outside.any():
        out[outside] = torch.randn(int(outside.sum()), generator=generator, dtype=torch.float64)
        outside = out.abs() > bound
    return out


class JitterDraws:
    """The jitter half of :class:`~torchrl_tawm.VariableDtTransform`: each decision's realized Δt.

    A mixin: it reads the transform's ``jitter``, ``jitter_bound`` and adapter.
    """

    def _jitter_generator_copy(self) -> torch.Generator:
        generator = torch.Generator()
        generator.set_state(self._jitter_rng.get_state())
        return generator

    def _jitter(self) -> torch.Generator:
        if self._jitter_rng is None:
            self._jitter_rng = torch.Generator()
            if self._jitter_seed is None:
                self._jitter_rng.seed()  # fresh entropy, as a sampler with seed=None
            else:  # apart from the sampler's stream of the same seed
                self._jitter_rng.manual_seed((self._jitter_seed * 2654435761 + 1) % 2**63)
        return self._jitter_rng

    def _realize(self, nominal: torch.Tensor) -> torch.Tensor:
        """The Δt each element runs for its next decision: ``nominal`` itself without jitter."""
        if self.jitter is None:
            return nominal
        eps = _truncated_normal(nominal.shape, self.jitter_bound, self._jitter())
        dt = (nominal.double().cpu() * (1 + self.jitter * eps)).to(nominal)
        self.adapter.check_range(dt)
        return dt


class Latency:
    """How the latency ``ℓ`` of each decision is drawn.

    Args:
        latency (float or DtSampler): ``ℓ`` in seconds (a number, or a sampler
            drawing it), or, with ``relative=True``, as a fraction of each
            interval, in ``(0, 1)``.

    Keyword Args:
        relative (bool, optional): ``ℓ = latency × Δt`` of the interval it delays.
            Defaults to ``False`` (seconds).
        per_step (bool, optional): draw ``ℓ`` at every decision instead of once per
            episode. Defaults to ``False``.

    Examples:
        >>> from torchrl_tawm import Latency, UniformDt
        >>> Latency(0.02)
        Latency(FixedDt(0.02))
        >>> Latency(UniformDt(0.25, 0.75), relative=True, per_step=True)
        Latency(UniformDt(low=0.25, high=0.75), relative=True, per_step=True)
        >>> Latency(1.0, relative=True)
        Traceback (most recent call last):
            ...
        ValueError: A relative latency is a fraction of the interval in (0, 1): the sampler FixedDt(1.0) can draw 1.0.
    """

    def __init__(
        self, latency: float | DtSampler, *, relative: bool = False, per_step: bool = False
    ) -> None:
        if isinstance(latency, DtSampler):
            sampler = latency
        elif isinstance(latency, Real) and not isinstance(latency, bool):
            sampler = FixedDt(check_seconds("latency", float(latency)))
        else:
            raise TypeError(
                "latency must be a number of seconds or a DtSampler, got "
                f"{latency!r} ({type(latency).__name__})."
            )
        if relative and not sampler.high < 1:
            raise ValueError(
                "A relative latency is a fraction of the interval in (0, 1): the sampler "
                f"{sampler!r} can draw {sampler.high}."
            )
        self.sampler = sampler
        self.relative = bool(relative)
        self.per_step = bool(per_step)

    def check_against(self, dt_low: float) -> None:
        """Refuse a latency in seconds that can reach the least Δt ``dt_low`` of the transform."""
        if not self.relative and self.sampler.high >= dt_low * (1 - DT_RTOL):
            raise ValueError(
                f"The latency {self.sampler!r} can draw ℓ = {self.sampler.high} s, and the "
                f"transform can run intervals as short as Δt = {dt_low} s: ℓ must stay below "
                "every Δt (the new action must act for some of the interval). Draw a smaller "
                "latency, or pass it relative to Δt (Latency(fraction, relative=True))."
            )

    def high(self, dt_high: float) -> float:
        """The largest ``ℓ`` in seconds, at intervals up to ``dt_high``."""
        return self.sampler.high * dt_high if self.relative else self.sampler.high

    def draw(self, shape: torch.Size) -> torch.Tensor:
        """Draw the sampler's values (seconds, or fractions with ``relative``), float64."""
        return check_dt(self.sampler.sample(shape), "the drawn latency").double()

    def seconds(self, draw: torch.Tensor, dt: torch.Tensor) -> torch.Tensor:
        """``ℓ`` in seconds for intervals ``dt`` (float32), checked to lie in ``(0, Δt)``."""
        value = (draw * dt.double().cpu().to(draw.device)) if self.relative else draw
        value = value.to(dt)
        if (value >= dt).any():
            raise ValueError(
                f"The latency ℓ = {value[value >= dt].flatten()[0].item()} s reaches the "
                f"interval Δt = {dt[value >= dt].flatten()[0].item()} s it delays: ℓ must stay "
                "below Δt."
            )
        return value

    def __repr__(self) -> str:
        flags = "".join(
            f", {name}=True" for name in ("relative", "per_step") if getattr(self, name)
        )
        return f"{type(self).__name__}({self.sampler!r}{flags})"


class LatencyPhases:
    """The latency half of :class:`~torchrl_tawm.VariableDtTransform`: the two phases of a step.

    A mixin: it reads the transform's Δt in force, adapter and keys.
    """

    def _action_spec(self):
        parent = self.parent
        return parent.full_action_spec[parent.action_key]

    def _initial_action(self):
        spec = self._action_spec()
        if self.initial_action is None:
            return spec.zero()
        given = self.initial_action.shape
        try:
            fits = torch.broadcast_shapes(given, spec.shape) == spec.shape
        except RuntimeError:
            fits = False
        if not fits:
            shapes = f"{list(spec.shape)}"
            if spec.ndim > 1:  # a batched environment: one action for all, or one each
                shapes = f"{list(spec.shape[-1:])} (the same for every batch element) or {shapes}"
            raise ValueError(
                f"initial_action has shape {list(given)}, which does not broadcast to the action "
                f"spec's shape {list(spec.shape)}: pass one number or a tensor of shape {shapes}."
            )
        action = self.initial_action.to(spec.dtype).expand(spec.shape).clone()
        if not spec.is_in(action):
            raise ValueError(
                f"initial_action={self.initial_action.tolist()} lies outside the action spec "
                f"{spec}: the action in force at a reset must be one the simulator takes."
            )
        return action

    def _reset_latency(self, mask: torch.Tensor | None) -> None:
        draw = self.latency.draw(self._dt.shape)
        initial = self._initial_action()
        if self._latency_draw is None or mask is None:
            self._latency_draw, self._prev_action = draw, initial
        else:
            self._latency_draw = torch.where(mask.to(draw.device), draw, self._latency_draw)
            where = mask.reshape(*mask.shape[:-1], *[1] * (initial.ndim - mask.ndim + 1))
            self._prev_action = torch.where(where.to(initial.device), initial, self._prev_action)
        self._latency = self.latency.seconds(self._latency_draw, self._dt)

    # The base step that TransformedEnv makes is the latency phase: the previous action for ℓ.
    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        if self.latency is None:
            return tensordict
        if self._latency is None:
            raise RuntimeError("VariableDtTransform stepped before its environment was reset.")
        self._phase_input = tensordict
        tensordict = tensordict.clone(False)
        tensordict.set(self.parent.action_key, self._prev_action.clone())
        self.adapter.apply(self._latency, None)
        return tensordict

    def _second_phase(self, next_tensordict: TensorDictBase) -> tuple[TensorDictBase, torch.Tensor]:
        """Run the new action for ``Δt - ℓ`` after the latency phase; the step's result and span."""
        env, parent = self._base_env(), self.parent
        done = next_tensordict.get("done").reshape(*env.batch_size, -1).any(-1, keepdim=True)
        if not env.batch_size and bool(done.any()):  # the episode ended within ℓ
            return next_tensordict, self._latency.clone()
        inner = parent.transform
        tensordict_in = inner.inv(self._phase_input)
        self.adapter.apply(self._dt - self._latency, None)
        second = base_step(env, tensordict_in)
        second = transform_step(inner, tensordict_in, second)
        second = self.adapter.step(tensordict_in, second)
        reward_key = parent.reward_key
        first_reward, reward = next_tensordict.get(reward_key), second.get(reward_key)
        share = (self._latency / self._dt).to(reward.dtype).reshape(*env.batch_size, 1)
        share = share.reshape(share.shape + (1,) * (reward.ndim - share.ndim))
        second.set(reward_key, share * first_reward + (1 - share) * reward)
        span = self._dt
        if done.any():  # batched: the elements that ended within ℓ keep the first phase
            span = torch.where(done, self._latency, self._dt)
            flat = done.reshape(env.batch_size)

            def keep_first(first: torch.Tensor, later: torch.Tensor) -> torch.Tensor:
                where = flat.reshape(*flat.shape, *[1] * (first.ndim - flat.ndim))
                return torch.where(where.to(first.device), first, later)

            second = next_tensordict.apply(
                keep_first, second.select(*next_tensordict.keys(True, True))
            )
        self._prev_action = self._phase_input.get(parent.action_key).clone()
        return second, span
