"""TAWMLoss: TorchRL's TD-MPC2 objective with the time step passed to every call."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Literal

import torch
from tensordict import NestedKey, TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase, dispatch
from torchrl.modules.models.tdmpc2 import TdMpc2QEnsemble
from torchrl.objectives import TdMpc2Loss

from torchrl_tawm._dispatch import call_module, call_world_model, missing_dt_error, with_dt
from torchrl_tawm._upstream import next_key, q_templates
from torchrl_tawm.dt import check_dt, check_positive_int, check_seconds, is_vmapped

__all__ = ["TAWMLoss", "resolve_discount", "tdmpc2_discount"]


def tdmpc2_discount(episode_length: int) -> float:
    """TD-MPC2's discount heuristic: ``clip((L/5 - 1) / (L/5), 0.95, 0.995)``.

    Examples:
        >>> from torchrl_tawm.loss import tdmpc2_discount
        >>> tdmpc2_discount(100), tdmpc2_discount(200), tdmpc2_discount(1000)
        (0.95, 0.975, 0.995)
    """
    check_positive_int("episode_length", episode_length)
    frac = episode_length / 5
    return float(min(max((frac - 1) / frac, 0.95), 0.995))


def resolve_discount(discount: float | None, episode_length: int | None) -> float:
    """The discount a loss and its planner use: ``discount``, else TD-MPC2's heuristic of
    ``episode_length`` (:func:`tdmpc2_discount`), else TorchRL's default 0.99.

    Examples:
        >>> from torchrl_tawm.loss import resolve_discount
        >>> resolve_discount(None, 200), resolve_discount(0.9, None), resolve_discount(None, None)
        (0.975, 0.9, 0.99)
    """
    if discount is None:
        return 0.99 if episode_length is None else tdmpc2_discount(episode_length)
    if episode_length is not None:
        raise ValueError("Pass either discount or episode_length, not both.")
    return discount


def _extra_key(keys: list, index: int) -> NestedKey | None:
    return keys[index] if len(keys) > index else None


class TAWMLoss(TdMpc2Loss):
    """TD-MPC2's consistency, reward, value and policy losses, with Δt in every call.

    The sample is TD-MPC2's: batch-major sequences ``[B, horizon]`` with the
    observation, action, ``("next", observation)``, ``("next", reward)``,
    ``("next", terminated)`` and, for time-aware modules, the time step
    ``"dt"`` and the next states' ``("next", "dt")`` (``[B, horizon, 1]``,
    seconds, as :class:`~torchrl_tawm.VariableDtTransform` writes them; a
    missing one is a ``KeyError`` that names it). Transition ``t`` is predicted
    with Δt of step ``t``; the TD target's policy and target Qs at the next state
    read the next Δt, which differs where Δt is redrawn within an episode. With
    ``discount_dt_ref`` and modules that do not read Δt, only ``"dt"`` is read;
    with neither, the loss equals :class:`~torchrl.objectives.TdMpc2Loss`.

    ``model_loss`` / ``actor_loss_from_latents`` keep upstream's contract, so
    :class:`~torchrl.trainers.algorithms.TdMpc2OptimizationStepper` and
    :class:`~torchrl.trainers.algorithms.TdMpc2Trainer` work unchanged; for
    time-aware modules the ``"actor_latents"`` passed between them carry the
    Δt of each latent as one extra last channel.

    Args:
        world_model, policy_prior, q_ensemble: as :class:`~torchrl.objectives.TdMpc2Loss`.

    Keyword Args:
        discount (float, optional): the discount of one transition (or of one
            ``discount_dt_ref`` of time). Defaults to
            :func:`tdmpc2_discount` of ``episode_length`` when that is given, else
            upstream's ``0.99``.
        episode_length (int, optional): the default episode length for TD-MPC2's
            discount heuristic (the paper's choice).
        discount_dt_ref (float, optional): when set, the discount of a
            transition of ``dt`` seconds is ``discount ** (dt / discount_dt_ref)``,
            a rate in physical time (not in the paper). Pass the same value to
            the planner.
        dt_key (NestedKey, optional): the sample's time-step key. Defaults to
            ``"dt"``; also settable with :meth:`set_keys` (``dt=...``).
        latency (bool, optional): the sample comes from an environment whose
            commands arrive late (:class:`~torchrl_tawm.VariableDtTransform`
            ``latency=``): transition ``t`` is the dynamics applied twice, the
            action in force (``"prev_action"``) for ``ℓ`` (``"latency"``), then
            the action for ``Δt - ℓ``; the reward is predicted at that second call
            and the value targets and Q predictions stay at the transition's
            start, with its full Δt. Needs dynamics that read Δt. Keys settable
            with :meth:`set_keys` (``latency=...``, ``prev_action=...``).
            Defaults to ``False``.
        **kwargs: the other keyword arguments of :class:`~torchrl.objectives.TdMpc2Loss`.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_tawm import TAWMLoss, TAWMWorldModel, make_policy_prior, make_q_ensemble
        >>> wm = TAWMWorldModel(3, 1, 16, encoder_dim=32, mlp_dim=32)
        >>> loss = TAWMLoss(wm, make_policy_prior(16, 1, mlp_dim=32), make_q_ensemble(16, 1, mlp_dim=32, num_q=2))
        >>> B, H = 4, 3
        >>> dt = torch.full((B, H, 1), 0.05)
        >>> sample = TensorDict({
        ...     "observation": torch.randn(B, H, 3), "action": torch.rand(B, H, 1), "dt": dt,
        ...     "next": {"observation": torch.randn(B, H, 3), "reward": torch.randn(B, H, 1),
        ...              "terminated": torch.zeros(B, H, 1, dtype=torch.bool), "dt": dt},
        ... }, batch_size=[B, H])
        >>> sorted(loss(sample).keys())
        ['loss_consistency', 'loss_pi', 'loss_reward', 'loss_value']
    """

    @dataclass
    class _AcceptedKeys(TdMpc2Loss._AcceptedKeys):
        """TensorDict entries consumed by the TAWM objective."""

        dt: NestedKey = "dt"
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
        discount: float | None = None,
        episode_length: int | None = None,
        discount_dt_ref: float | None = None,
        dt_key: NestedKey = "dt",
        latency: bool = False,
        **kwargs,
    ) -> None:
        discount = resolve_discount(discount, episode_length)
        if discount_dt_ref is not None:
            discount_dt_ref = check_seconds("discount_dt_ref", discount_dt_ref)
        super().__init__(world_model, policy_prior, q_ensemble, discount=discount, **kwargs)
        self.discount_dt_ref = discount_dt_ref
        if dt_key != "dt":
            self.set_keys(dt=dt_key)
        # the key under which each module reads Δt (None: it does not)
        self._dynamics_dt = _extra_key(list(world_model.dynamics.in_keys), 2)
        self._reward_dt = _extra_key(list(world_model.reward_head.in_keys), 2)
        self._policy_dt = _extra_key(list(policy_prior.in_keys), 1)
        self._q_dt = _extra_key(list(q_ensemble.in_keys), 2)
        self.time_aware = any(
            key is not None
            for key in (self._dynamics_dt, self._reward_dt, self._policy_dt, self._q_dt)
        )
        self.reads_dt = self.time_aware or discount_dt_ref is not None
        if latency and self._dynamics_dt is None:
            raise ValueError(
                "latency=True splits each transition into the action in force for ℓ and the "
                "new action for Δt - ℓ, two dynamics steps of other lengths: it needs dynamics "
                "that read Δt (a fixed-Δt model knows one step only)."
            )
        self.latency = bool(latency)
        self._sample_latency: tuple[torch.Tensor, torch.Tensor] | None = None
        self._sample_dt: tuple[torch.Tensor, torch.Tensor] | None = None
        self._call_dt: torch.Tensor | None = None

    @property
    def in_keys(self) -> list[NestedKey]:
        """The transition keys, with the time step when it is read."""
        keys = super().in_keys
        if self.reads_dt:
            keys.append(self.tensor_keys.dt)
        if self.latency:
            keys += [self.tensor_keys.latency, self.tensor_keys.prev_action]
        return keys

    @property
    def out_keys(self) -> list[NestedKey]:
        """The loss keys written by ``forward``."""
        return [*super().out_keys, "loss_pi"]

    # TdMpc2OptimizationStepper calls .train() twice per update, each a recursive walk of every
    # module (about 1.3 ms at the cpu preset): skip the walk when no flag would change.
    def train(self, mode: bool = True) -> TAWMLoss:
        """As :meth:`torch.nn.Module.train`; a no-op when every module already has that mode."""
        cache = self.__dict__.get("_train_flags")
        if cache is not None and cache[0] == mode:
            if all(module.training == flag for module, flag in cache[1]):
                return self
        super().train(mode)
        modules = list(self.modules())
        # the Q ensemble's templates are not submodules; its train() sets them
        for template in q_templates(self.q_ensemble):
            modules.extend(template.modules())
        self.__dict__["_train_flags"] = (mode, [(module, module.training) for module in modules])
        return self

    def _check_finite(self, sample: TensorDictBase) -> None:
        """Refuse a sample whose observations or rewards hold NaN or inf (one kernel each).

        Upstream's two-hot encoding turns a NaN reward into an index out of bounds.
        """
        keys = self.tensor_keys
        for key in (keys.observation, keys.reward):
            for candidate in (key, next_key(key)):
                value = sample.get(candidate, None)
                if value is None or is_vmapped(value):  # StackedTAWM checks before vmap
                    continue
                if not torch.isfinite(value).all():
                    raise ValueError(
                        f"The sample's {candidate!r} holds non-finite values (NaN or inf): "
                        f"{int((~torch.isfinite(value)).sum())} of {value.numel()}. Check the "
                        "environment's outputs before they reach the replay buffer."
                    )

    # -- Δt of the sample ---------------------------------------------------------------
    def _missing_dt(self, sample: TensorDictBase, key: NestedKey, role: str) -> KeyError:
        """The error for a sample without ``key``: what it is, the keys present, the fix."""
        present = sorted(sample.keys(True, True), key=str)
        return KeyError(
            f"{type(self).__name__} needs {key!r} in the sample ({role}; float32 "
            f"[*batch, horizon, 1], seconds), but the sample has none; its keys are {present}. "
            "VariableDtTransform writes the time step at the root and under 'next' at every "
            "step, so a replay buffer filled from it holds both; if the sample stores it under "
            f"another name, point the loss at it: loss.set_keys(dt=...) (now {self.tensor_keys.dt!r})."
        )

    def _read_dt(self, sample: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor] | None:
        """The sample's Δt ``[B, H, 1]`` and the next states' Δt (``("next", dt)`` or the same)."""
        if not self.reads_dt:
            return None
        key = self.tensor_keys.dt
        dt = sample.get(key, None)
        if dt is None:
            raise self._missing_dt(sample, key, "the span of each transition")
        next_dt = sample.get(next_key(key), None)
        # The next states' Δt differs from the transition's where Δt is redrawn within an
        # episode: standing in for it with "dt" would bootstrap at the wrong Δt there.
        if next_dt is None and self.time_aware:
            raise self._missing_dt(
                sample,
                next_key(key),
                "the Δt at each next state, read by the TD target's policy and Q",
            )
        expected = (*sample.batch_size, 1)
        for name, value in ((key, dt), (next_key(key), next_dt)):
            if value is None:
                continue
            if value.ndim == sample.ndim:
                raise ValueError(
                    f"{name!r} must have a trailing singleton dimension, shape {list(expected)}, "
                    f"got {list(value.shape)}."
                )
            if tuple(value.shape) != expected:
                raise ValueError(
                    f"{name!r} must have shape [*batch, horizon, 1] = {list(expected)}, "
                    f"got {list(value.shape)}."
                )
            check_dt(value, name=str(name))
        # a floating Δt of another dtype (float64) is cast to the observations' dtype
        dtype = sample.get(self.tensor_keys.observation).dtype
        dt = dt.to(dtype)
        return dt, dt if next_dt is None else next_dt.to(dtype)

    def _read_latency(
        self, sample: TensorDictBase, dt: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor] | None:
        """The sample's latency ``[B, H, 1]``, checked to lie in ``(0, Δt)``, and the actions in force."""
        if not self.latency:
            return None
        keys = self.tensor_keys
        values = [sample.get(key, None) for key in (keys.latency, keys.prev_action)]
        for key, value in zip((keys.latency, keys.prev_action), values, strict=True):
            if value is None:
                raise KeyError(
                    f"TAWMLoss(latency=True) needs {key!r} in the sample: collect it with "
                    "VariableDtTransform(latency=...), which writes it at every step."
                )
        latency, prev_action = values
        if tuple(latency.shape) != tuple(dt.shape):
            raise ValueError(
                f"{keys.latency!r} must have the shape of {keys.dt!r}, {list(dt.shape)}, "
                f"got {list(latency.shape)}."
            )
        latency = latency.to(dt.dtype)
        if not is_vmapped(latency) and not ((latency > 0) & (latency < dt)).all():
            raise ValueError(
                f"{keys.latency!r} must lie in (0, Δt) for every transition: the action in force "
                "runs for part of the interval, the new action for the rest."
            )
        return latency, prev_action

    @contextmanager
    def _using_dt(self, dt: torch.Tensor | None) -> Iterator[None]:
        """Δt for the policy / Q calls made by upstream code inside the block."""
        previous, self._call_dt = self._call_dt, dt
        try:
            yield
        finally:
            self._call_dt = previous

    def _entries(self, entries: list, key: NestedKey | None, dt: torch.Tensor | None, latent):
        if key is not None:
            dt = self._call_dt if dt is None else dt
            if dt is None:
                raise missing_dt_error(self.tensor_keys.dt, type(self).__name__)
            with_dt(entries, key, dt, latent)
        return entries

    # -- module calls (upstream's, with Δt) ----------------------------------------------
    # TensorDicts cost as much as the cpu preset's networks: plain modules are called on tensors.
    def _encode(self, observation: torch.Tensor) -> torch.Tensor:
        entries = [(self.world_model_observation_key, observation)]
        encoded = call_world_model(self.world_model, "encode", entries, observation.shape[:-1])
        return encoded.get(self.latent_key)

    def _policy(self, latent: torch.Tensor, dt: torch.Tensor | None = None) -> TensorDictBase:
        entries = self._entries([(self.policy_latent_key, latent)], self._policy_dt, dt, latent)
        return call_module(self.policy_prior, entries, latent.shape[:-1])

    def _q_td(self, latent, action, dt) -> TensorDict:
        entries = [(self.q_ensemble.in_keys[0], latent), (self.q_ensemble.in_keys[1], action)]
        entries = self._entries(entries, self._q_dt, dt, latent)
        return self._make_td(torch.Size(latent.shape[:-1]), entries)

    def _q_logits(
        self,
        latent: torch.Tensor,
        action: torch.Tensor,
        *,
        source: Literal["online", "detached", "target"],
        dt: torch.Tensor | None = None,
    ) -> torch.Tensor:
        return self.q_ensemble(self._q_td(latent, action, dt), source=source).get(self.q_logits_key)

    def _q_value(
        self,
        latent: torch.Tensor,
        action: torch.Tensor,
        *,
        reduction: Literal["min", "avg"],
        source: Literal["online", "detached", "target"],
        dt: torch.Tensor | None = None,
    ) -> torch.Tensor:
        td = self.q_ensemble.reduce(
            self._q_td(latent, action, dt), reduction=reduction, source=source
        )
        return td.get(self.q_ensemble.q_value_key)

    def _transition_discount(self, dt: torch.Tensor | None) -> torch.Tensor:
        if self.discount_dt_ref is None:
            return self.discount
        return self.discount.to(dt.dtype) ** (dt / self.discount_dt_ref)

    # Upstream's targets use a scalar discount and no Δt: pass the next Δt, discount per transition.
    @torch.no_grad()
    def _td_targets(
        self, next_latent: torch.Tensor, reward: torch.Tensor, terminated: torch.Tensor
    ) -> torch.Tensor:
        dt, next_dt = self._sample_dt if self._sample_dt is not None else (None, None)
        next_action = self._policy(next_latent, next_dt).get(self.policy_action_key)
        next_value = self._q_value(
            next_latent, next_action, reduction="min", source="target", dt=next_dt
        )
        discount = self._transition_discount(dt)
        target = reward + discount * (1 - terminated.to(reward.dtype)) * next_value
        # under vmap StackedTAWM checks each seed's losses instead
        if not is_vmapped(target) and not torch.isfinite(target).all():
            raise FloatingPointError(
                "The value targets hold NaN or inf although the sample is finite: the target Q "
                "or the policy prior produce non-finite values, so their weights do (a damaged "
                "checkpoint, or a diverged run). Restore a checkpoint from before."
            )
        return target

    # Upstream's rollout steps the model without Δt: pass Δt of each transition.
    def _rollout(
        self, observation: torch.Tensor, action: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        dt = None if self._sample_dt is None else self._sample_dt[0]
        z = self._encode(observation.select(-2, 0))
        zs, reward_predictions = [z], []
        step_dt_key = self._dynamics_dt or self._reward_dt
        for index in range(self.horizon):
            step_dt = None if dt is None else dt.select(-2, index)
            if self._sample_latency is not None:
                z, step_dt = self._latency_phase(z, index, step_dt)
            entries = [
                (self.latent_key, z),
                (self.world_model_action_key, action.select(-2, index)),
            ]
            entries = self._entries(entries, step_dt_key, step_dt, z)
            step_td = call_world_model(self.world_model, "step", entries, z.shape[:-1])
            z = step_td.get(self.next_latent_key)
            zs.append(z)
            reward_predictions.append(step_td.get(self.next_reward_logits_key))
        latent_sequence = torch.stack(zs, dim=-2)
        reward_predictions = torch.stack(reward_predictions, dim=-2)
        q_predictions = self._q_logits(latent_sequence[..., :-1, :], action, source="online", dt=dt)
        return latent_sequence, reward_predictions, q_predictions

    def _latency_phase(
        self, z: torch.Tensor, index: int, dt: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The latent after the action in force for ``ℓ``, and the new action's span ``Δt - ℓ``."""
        latency, prev_action = (value.select(-2, index) for value in self._sample_latency)
        entries = [(self.latent_key, z), (self.world_model_action_key, prev_action.to(z.dtype))]
        entries = self._entries(entries, self._dynamics_dt, latency, z)
        z = call_module(self.world_model.dynamics, entries, z.shape[:-1]).get(self.next_latent_key)
        return z, dt - latency

    # Read the sample's Δt for the rollout and targets; hand it to the actor phase in the latents.
    def _model_loss_components(self, sample: TensorDictBase) -> tuple[torch.Tensor, TensorDictBase]:
        self._check_finite(sample)
        self._sample_dt = self._read_dt(sample)
        if self.latency:
            self._sample_latency = self._read_latency(sample, self._sample_dt[0])
        try:
            total_loss, metadata = super()._model_loss_components(sample)
        finally:
            sample_dt, self._sample_dt, self._sample_latency = self._sample_dt, None, None
        if self.time_aware:
            dt, next_dt = sample_dt
            dt_sequence = torch.cat([dt, next_dt[..., -1:, :]], dim=-2)
            latents = metadata.get("actor_latents")
            metadata.set("actor_latents", torch.cat([latents, dt_sequence.to(latents.dtype)], -1))
        return total_loss, metadata

    def actor_loss_from_latents(
        self, latent_sequence: torch.Tensor
    ) -> tuple[torch.Tensor, TensorDictBase]:
        """Compute the actor objective from detached imagined latents.

        For time-aware modules, the last channel of ``latent_sequence`` is Δt
        (as written by :meth:`model_loss` under ``"actor_latents"``).
        """
        latent_sequence = latent_sequence.detach()
        if not self.time_aware:
            return self._actor_loss_from_latents(latent_sequence)
        latents, dt = latent_sequence[..., :-1], latent_sequence[..., -1:]
        with self._using_dt(dt):
            return self._actor_loss_from_latents(latents)

    # Upstream's forward returns the model losses only: add the policy loss.
    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Return the weighted consistency, reward and value losses and the policy loss.

        The policy loss is computed on this sample's detached latents (before
        any model update) and updates the running Q scale, as in training.
        """
        _, metadata = self._model_loss_components(tensordict)
        loss_pi, _ = self.actor_loss_from_latents(metadata.get("actor_latents"))
        return TensorDict(
            {
                "loss_consistency": self.consistency_coef * metadata.get("loss_consistency"),
                "loss_reward": self.reward_coef * metadata.get("loss_reward"),
                "loss_value": self.value_coef * metadata.get("loss_value"),
                "loss_pi": loss_pi,
            },
            batch_size=[],
        )
