"""StackedTAWM: the updates of K independent seeds in one vmapped pass over stacked parameters.

K models built by :func:`~torchrl_tawm.make_tawm` with the same settings and different
seeds are stacked (parameters, target Qs, the policy loss's running value scale), and
:meth:`StackedTAWM.update` runs TorchRL's TD-MPC2 update
(:class:`~torchrl.trainers.algorithms.TdMpc2OptimizationStepper`: model and Q, then the
policy prior on the updated model, then the target Qs) for all K in two
:func:`torch.vmap` calls, each seed on its own replay sample. Nothing is shared across
seeds: each has its own losses, gradient-norm clipping, Adam moments (Adam is
elementwise, so one optimizer over stacked tensors is K optimizers), target networks,
value scale and random stream.

Random draws inside the loss (the policy prior's noise, the Q ensemble's dropout, the
two Q functions drawn per value estimate) come from seed ``k``'s own
:class:`torch.Generator`, with the shapes and in the order a solo update draws them from
the global generator: seed ``k``'s update is the solo update of a process whose global
generator is in generator ``k``'s state (docs/batched-seeds.md).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Any

import torch
import torch.nn as nn
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase
from torch.func import functional_call
from torch.overrides import TorchFunctionMode
from torch.profiler import record_function

from torchrl_tawm.builders import TAWMParts, make_tawm
from torchrl_tawm.dt import is_vmapped
from torchrl_tawm.layers import STACKED_LAYERS
from torchrl_tawm.world_model import TAWMQEnsemble

__all__ = ["StackedTAWM"]

# random functions a TD-MPC2 update could call besides the three drawn per seed: under the
# vmapped update they would draw one stream for all seeds, so they are refused
_UNHANDLED_RANDOM = frozenset(
    {
        torch.rand,
        torch.rand_like,
        torch.randn,
        torch.randint,
        torch.randint_like,
        torch.normal,
        torch.bernoulli,
        torch.multinomial,
        torch.poisson,
        torch.Tensor.normal_,
        torch.Tensor.uniform_,
        torch.Tensor.bernoulli_,
        torch.Tensor.random_,
        torch.Tensor.exponential_,
        torch.Tensor.cauchy_,
        torch.Tensor.log_normal_,
        torch.Tensor.geometric_,
        F.dropout1d,
        F.dropout2d,
        F.dropout3d,
        F.alpha_dropout,
        F.feature_alpha_dropout,
    }
)


# in-place ops the loss calls on per-seed tensors (upstream's two-hot encoding, the running
# value scale) that have no vmap batching rule, and their out-of-place forms
_OUT_OF_PLACE: dict[Callable, Callable] = {
    torch.Tensor.scatter_: torch.scatter,
    torch.Tensor.lerp_: torch.lerp,
}


class _SeedDraws(TorchFunctionMode):
    """Inside the vmapped update: each random draw from seed ``k``'s generator, as a solo update.

    ``seed_index`` is the vmapped seed number (a 0-d tensor inside :func:`torch.vmap`);
    a draw makes one tensor per seed from its generator with the per-seed shape and
    picks seed ``k``'s with it. Fresh ``torch.zeros`` (and ``torch.empty``) are made batched
    so that upstream's in-place two-hot encoding (``scatter_`` of per-seed values) and the
    planner's in-place Gumbel draw (``exponential_``) can write into them; the in-place ops
    without a batching rule (:data:`_OUT_OF_PLACE`) run out of place. Also used by
    :class:`~torchrl_tawm.StackedPlanner` (its ``torch.randn`` with a shape, its Gumbel noise).
    """

    def __init__(self, generators: Sequence[torch.Generator], seed_index: torch.Tensor) -> None:
        super().__init__()
        self.generators = generators
        self.seed_index = seed_index

    def _per_seed(self, draw: Callable[[torch.Generator], torch.Tensor]) -> torch.Tensor:
        return torch.stack([draw(generator) for generator in self.generators])[self.seed_index]

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if func is torch.randn_like:
            x = args[0]
            return self._per_seed(
                lambda g: torch.randn(x.shape, dtype=x.dtype, device=x.device, generator=g)
            )
        if func is torch.randn and kwargs.get("generator") is None:
            # the planner's draws with a shape: torch.randn(shape, dtype=..., device=...)
            shape = args[0] if len(args) == 1 else args
            return self._per_seed(lambda g: func(shape, **{**kwargs, "generator": g}))
        if func is torch.Tensor.exponential_ and is_vmapped(args[0]):
            # the planner's Gumbel noise: -torch.empty(shape).exponential_().log()
            x, lambd = args[0], args[1] if len(args) > 1 else kwargs.get("lambd", 1.0)
            fresh = {"dtype": x.dtype, "device": x.device}
            return x.copy_(
                self._per_seed(
                    lambda g: torch.empty(x.shape, **fresh).exponential_(lambd, generator=g)
                )
            )
        if func is torch.randperm:
            n, device = args[0], kwargs.get("device")
            return self._per_seed(lambda g: torch.randperm(n, device=device, generator=g))
        if func is F.dropout:
            return self._dropout(*args, **kwargs)
        if func in (torch.zeros, torch.empty):
            out = func(*args, **kwargs)
            if out.is_floating_point():
                out = out + torch.zeros_like(self.seed_index, dtype=out.dtype)
            return out
        if func in _OUT_OF_PLACE:
            # no batching rule for these in-place ops: vmap would loop over the seeds, so
            # compute out of place (the same kernel, the same bits) and write the result back
            target = args[0]
            return target.copy_(_OUT_OF_PLACE[func](*args, **kwargs))
        if func in _UNHANDLED_RANDOM:
            raise RuntimeError(
                f"StackedTAWM.update met the random function {func.__name__} in the loss, which "
                "it does not draw per seed (randn_like, randn, randperm, exponential_ and dropout "
                "are): under vmap it "
                "would draw one stream for all seeds. Draw it with randn_like / randperm, or "
                "extend _SeedDraws."
            )
        return func(*args, **kwargs)

    def _dropout(
        self, input: torch.Tensor, p: float = 0.5, training: bool = True, inplace: bool = False
    ) -> torch.Tensor:
        if not training or p == 0:
            return input

        # torch's CPU dropout: a Bernoulli(1 - p) mask of the input's shape, divided by 1 - p
        def mask(g: torch.Generator) -> torch.Tensor:
            noise = torch.empty(input.shape, dtype=input.dtype, device=input.device)
            return noise.bernoulli_(1 - p, generator=g).div_(1 - p)

        return input * self._per_seed(mask)


def _seed_generators(
    generators: Sequence[torch.Generator] | None, num_seeds: int, owner: str, what: str
) -> list[torch.Generator]:
    """One generator per seed: those given, or copies of the global generator's state now."""
    if generators is None:
        state = torch.get_rng_state()
        return [torch.Generator().set_state(state) for _ in range(num_seeds)]
    generators = list(generators)
    if len(generators) != num_seeds:
        raise ValueError(
            f"{owner} got {len(generators)} generators for {num_seeds} {what}: pass one per seed."
        )
    return generators


def _stacked_q_logits(ensemble: nn.Module) -> Callable:
    """TAWMQEnsemble's Q logits (stacked matmuls, one dropout draw over all Qs) for ``ensemble``.

    Upstream's ensemble runs its Qs under a nested ``vmap``, whose dropout a per-seed
    draw cannot see whole; the stacked path draws the same ``[num_q, ...]`` mask.
    """

    def q_logits(latent, action, source, index=None):
        return TAWMQEnsemble._q_logits(ensemble, latent, action, source, index)

    return q_logits


class _PerSeedCall:
    """``module`` called for one seed under :func:`torch.vmap`: that seed's tensors, its draws.

    ``tensors`` (by the names ``keys``, the module's own with ``prefix`` dropped) are swapped
    in through :func:`torch.func.functional_call`, except the Q ensemble's stacked
    parameters: they are ``TensorDictParams``, which ``functional_call`` does not swap, so
    they are shadowed by TensorDicts of the seed's tensors. Every random draw comes from
    seed ``k``'s generator (:class:`_SeedDraws`). Where the ensemble is upstream's, its Qs
    run as stacked matmuls (:func:`_stacked_q_logits`). The name split is made once here.
    """

    def __init__(
        self,
        module: nn.Module,
        ensemble: nn.Module,
        keys: Sequence[str],
        generators: Sequence[torch.Generator],
        prefix: str = "",
    ) -> None:
        self.module, self.ensemble, self.generators = module, ensemble, generators
        if not isinstance(ensemble, TAWMQEnsemble):
            template = ensemble._source("online")[1]
            if all(isinstance(layer, STACKED_LAYERS) for layer in template.children()):
                ensemble.__dict__["_q_logits"] = _stacked_q_logits(ensemble)
        where = next(name for name, m in module.named_modules() if m is ensemble) + "."
        self.q_groups: dict[str, dict[tuple[str, ...], str]] = {}
        self.swapped: dict[str, str] = {}
        for key in keys:
            name = prefix + key
            group, dot, leaf = name.removeprefix(where).partition(".")
            if name.startswith(where) and dot and group in ("q_params", "target_q_params"):
                self.q_groups.setdefault(group, {})[tuple(leaf.split("."))] = key
            else:
                self.swapped[name] = key

    def __call__(
        self, tensors: dict[str, torch.Tensor], args: tuple, seed_index: torch.Tensor
    ) -> Any:
        ensemble = self.ensemble
        for group, leaves in self.q_groups.items():
            values = {leaf: tensors[key] for leaf, key in leaves.items()}
            ensemble.__dict__[group] = TensorDict(values, batch_size=[ensemble.num_q])
        try:
            with _SeedDraws(self.generators, seed_index):
                swapped = {name: tensors[key] for name, key in self.swapped.items()}
                return functional_call(self.module, swapped, args, strict=False)
        finally:
            for group in self.q_groups:
                del ensemble.__dict__[group]


class _Phases(nn.Module):
    """The loss's two phases as one module, for :func:`torch.func.functional_call`."""

    def __init__(self, loss: nn.Module) -> None:
        super().__init__()
        self.loss = loss

    def forward(self, phase: str, value: Any) -> tuple[torch.Tensor, TensorDictBase]:
        if phase == "model":
            return self.loss.model_loss(value)
        return self.loss.actor_loss_from_latents(value)


def _same_settings(parts: Sequence[TAWMParts]) -> None:
    first = parts[0].config
    for index, other in enumerate(parts[1:], start=1):
        differ = sorted(
            key for key in set(first) | set(other.config) if first.get(key) != other.config.get(key)
        )
        if differ:
            raise ValueError(
                f"StackedTAWM stacks models built with the same settings, but parts[{index}] "
                f"differs from parts[0] in {differ} "
                f"({ {key: (first.get(key), other.config.get(key)) for key in differ} }). "
                "Build every seed with the same make_tawm arguments."
            )


class StackedTAWM:
    """K TAWM (or TD-MPC2) models whose updates run as one vmapped computation.

    Each seed ``k`` is exactly its own model: :meth:`update` performs, for every seed,
    what :class:`~torchrl.trainers.algorithms.TdMpc2OptimizationStepper` does for one
    (with the recipe's settings: gradient-norm clipping at ``clip_norm``, Adam with the
    encoder's learning rate scaled, Polyak target Qs), on seed ``k``'s own sample.

    Args:
        parts (sequence of TAWMParts): K models built by :func:`~torchrl_tawm.make_tawm`
            with the same settings (their ``config`` must be equal).

    Keyword Args:
        generators (sequence of torch.Generator, optional): seed ``k``'s random stream for
            the draws inside its loss. Defaults to generators in the state of the global
            generator now (all equal): pass them, or build with :meth:`from_seeds`.
        lr, encoder_lr_scale (float, optional): as :meth:`TAWMParts.optimizers`.
            Defaults to ``3e-4`` and ``0.3``.
        target_tau (float, optional): the target Qs' Polyak factor. Defaults to ``0.01``.
        clip_norm (float, optional): each seed's gradient-norm bound, per phase (as the
            recipe's ``optim.grad_clip``); ``None`` does not clip. Defaults to ``20.0``.

    Examples:
        >>> import torch
        >>> from types import SimpleNamespace
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded, Composite, Unbounded
        >>> from torchrl_tawm import StackedTAWM
        >>> observations = Composite(observation=Unbounded(3), dt=Unbounded(1))
        >>> actions = Composite(action=Bounded(-1.0, 1.0, shape=(1,)))
        >>> specs = SimpleNamespace(observation_spec=observations, full_action_spec=actions)
        >>> stack = StackedTAWM.from_seeds(specs, [0, 1], preset="tiny")
        >>> K, B, H = 2, 4, 3
        >>> dt = torch.full((K, B, H, 1), 0.05)
        >>> batch = TensorDict({
        ...     "observation": torch.randn(K, B, H, 3), "action": torch.rand(K, B, H, 1), "dt": dt,
        ...     "next": {"observation": torch.randn(K, B, H, 3), "reward": torch.randn(K, B, H, 1),
        ...              "terminated": torch.zeros(K, B, H, 1, dtype=torch.bool), "dt": dt},
        ... }, batch_size=[K, B, H])
        >>> metrics = stack.update(batch)
        >>> metrics.batch_size, metrics["loss_model"].shape
        (torch.Size([2]), torch.Size([2]))
    """

    def __init__(
        self,
        parts: Sequence[TAWMParts],
        *,
        generators: Sequence[torch.Generator] | None = None,
        lr: float = 3e-4,
        encoder_lr_scale: float = 0.3,
        target_tau: float = 0.01,
        clip_norm: float | None = 20.0,
    ) -> None:
        parts = list(parts)
        if not parts:
            raise ValueError("StackedTAWM needs at least one TAWMParts, got none.")
        _same_settings(parts)
        self.num_seeds = len(parts)
        self.generators = _seed_generators(generators, self.num_seeds, "StackedTAWM", "parts")
        self.parts = parts
        self.target_tau = float(target_tau)
        self.clip_norm = None if clip_norm is None else float(clip_norm)
        self.config = dict(parts[0].config)
        # the skeleton the stacked tensors are swapped into; the parts keep their own tensors
        self.loss = copy.deepcopy(parts[0].loss)
        self.loss.train()
        names = [name for name, _ in self.loss.named_parameters()]
        buffer_names = [name for name, _ in self.loss.named_buffers()]
        self._per_seed = _PerSeedCall(
            _Phases(self.loss), self.loss.q_ensemble, names + buffer_names, self.generators, "loss."
        )
        per_seed = [dict(part.loss.named_parameters()) for part in parts]
        per_seed_buffers = [dict(part.loss.named_buffers()) for part in parts]
        with torch.no_grad():
            self.params = {
                name: nn.Parameter(torch.stack([seed[name].detach() for seed in per_seed]))
                for name in names
            }
            self.buffers = {
                name: torch.stack([seed[name] for seed in per_seed_buffers])
                for name in buffer_names
            }
        encoder = {
            f"world_model.encoder.{name}"
            for name, _ in self.loss.world_model.encoder.named_parameters()
        }
        actor = [name for name in names if name.startswith("policy_prior.")]
        model = [name for name in names if name not in actor]
        self._model_names, self._actor_names = model, actor
        self.optimizer_model = torch.optim.Adam(
            [
                {
                    "params": [self.params[n] for n in model if n in encoder],
                    "lr": lr * encoder_lr_scale,
                },
                {"params": [self.params[n] for n in model if n not in encoder]},
            ],
            lr=lr,
            fused=True,
        )
        self.optimizer_actor = torch.optim.Adam(
            [self.params[n] for n in actor], lr=lr, eps=1e-5, fused=True
        )
        self._targets = [
            (self.buffers[name], self.params[name.replace(".target_q_params.", ".q_params.")])
            for name in buffer_names
            if ".target_q_params." in name
        ]
        self._phase_functions: dict[str, Callable] = {}
        self.update_count = 0

    @classmethod
    def from_seeds(
        cls,
        env: Any,
        seeds: Sequence[int],
        *,
        lr: float = 3e-4,
        encoder_lr_scale: float = 0.3,
        target_tau: float = 0.01,
        clip_norm: float | None = 20.0,
        **make_tawm_kwargs: Any,
    ) -> StackedTAWM:
        """Build seed ``s``'s model as ``torch.manual_seed(s); make_tawm(env, ...)`` would, for each.

        Seed ``s``'s generator continues the global stream of that solo process (its state
        after building), so its update draws what the solo process's first update would.
        The global generator is left as it was.
        """
        seeds = [int(seed) for seed in seeds]
        parts, generators = [], []
        with torch.random.fork_rng(devices=[]):
            for seed in seeds:
                torch.manual_seed(seed)
                parts.append(make_tawm(env, **make_tawm_kwargs))
                generators.append(torch.Generator().set_state(torch.get_rng_state()))
        return cls(
            parts,
            generators=generators,
            lr=lr,
            encoder_lr_scale=encoder_lr_scale,
            target_tau=target_tau,
            clip_norm=clip_norm,
        )

    def _check_batch(self, batch: TensorDictBase) -> None:
        horizon = self.loss.horizon
        if batch.ndim != 3 or batch.batch_size[0] != self.num_seeds:
            raise ValueError(
                f"StackedTAWM.update takes a batch [K, B, horizon] with K = {self.num_seeds} seeds "
                f"first (each seed's own replay sample, stacked: torch.stack(samples)), got batch "
                f"size {list(batch.batch_size)}. A solo sample [B, {horizon}] needs the seed "
                "dimension; a stack of another K needs as many parts."
            )
        # the value checks the vmapped loss cannot run, on every seed's sample at once
        self.loss._check_finite(batch)
        dt = self.loss._read_dt(batch)
        if self.loss.latency:
            self.loss._read_latency(batch, dt[0])

    def _clip(self, names: list[str]) -> torch.Tensor:
        """Seed-wise gradient norms ``[K]`` (before clipping); clip each seed's to ``clip_norm``."""
        grads = [self.params[name].grad for name in names if self.params[name].grad is not None]
        if not grads:
            raise RuntimeError("The stacked TD-MPC2 update produced no parameter gradients.")
        norms = torch.stack([grad.detach().flatten(1).float().norm(dim=1) for grad in grads])
        norm = torch.linalg.vector_norm(norms, dim=0)
        if self.clip_norm is not None:
            # torch.nn.utils.clip_grad_norm_'s rule, one coefficient per seed
            coefficient = (self.clip_norm / (norm + 1e-6)).clamp(max=1.0)
            for grad in grads:
                grad.mul_(coefficient.to(grad.dtype).reshape(-1, *([1] * (grad.ndim - 1))))
        return norm

    def _vmapped(self, phase: str, value: Any) -> tuple[torch.Tensor, TensorDictBase]:
        function = self._phase_functions.get(phase)
        if function is None:
            function = self._phase_functions[phase] = torch.vmap(
                self._seed_call(phase), randomness="same"
            )
        return function(self.params, self.buffers, value, torch.arange(self.num_seeds))

    def _seed_call(self, phase: str) -> Callable:
        """Seed ``k``'s ``phase`` of the loss on its tensors: the function that is vmapped."""

        def call(params, buffers, value, seed_index):
            return self._per_seed({**params, **buffers}, (phase, value), seed_index)

        return call

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One TD-MPC2 update of every seed on its sample ``batch[k]`` (``[K, B, horizon]``).

        Returns the stepper's metrics, one entry per seed (batch size ``[K]``).
        """
        self._check_batch(batch)
        for optimizer in (self.optimizer_model, self.optimizer_actor):
            optimizer.zero_grad(set_to_none=True)
        # the labelled regions are what benchmarks/bench_batched.py --profile breaks the time into
        with record_function("StackedTAWM.model_phase"):
            model_loss, metadata = self._vmapped("model", batch)
            self._check_losses("model", model_loss)
            model_loss.sum().backward()  # seeds are independent: each gets its own gradient
            model_grad_norm = self._clip(self._model_names)
        with record_function("StackedTAWM.optimizer"):
            self.optimizer_model.step()
            self.optimizer_model.zero_grad(set_to_none=True)

        with record_function("StackedTAWM.actor_phase"):
            actor_loss, actor_metadata = self._vmapped("actor", metadata["actor_latents"])
            self._check_losses("actor", actor_loss)
            actor_loss.sum().backward()
            actor_grad_norm = self._clip(self._actor_names)
        with record_function("StackedTAWM.optimizer"):
            self.optimizer_actor.step()
            self.optimizer_actor.zero_grad(set_to_none=True)

        with torch.no_grad(), record_function("StackedTAWM.targets"):
            for target, source in self._targets:
                target.lerp_(source, self.target_tau)
        self.update_count += 1
        loss = self.loss
        return TensorDict(
            {
                "loss_model": model_loss.detach(),
                "loss_actor": actor_loss.detach(),
                "loss_consistency": (loss.consistency_coef * metadata["loss_consistency"]).detach(),
                "loss_reward": (loss.reward_coef * metadata["loss_reward"]).detach(),
                "loss_value": (loss.value_coef * metadata["loss_value"]).detach(),
                "pi_entropy": actor_metadata["pi_entropy"].flatten(1).mean(1),
                "pi_scaled_entropy": actor_metadata["pi_scaled_entropy"].flatten(1).mean(1),
                "pi_scale": actor_metadata["pi_scale"].reshape(self.num_seeds),
                "model_grad_norm": model_grad_norm.to(model_loss.dtype),
                "actor_grad_norm": actor_grad_norm.to(model_loss.dtype),
            },
            batch_size=[self.num_seeds],
        )

    def _check_losses(self, phase: str, losses: torch.Tensor) -> None:
        finite = torch.isfinite(losses.detach())
        if not finite.all():
            seeds = torch.nonzero(~finite).flatten().tolist()
            raise FloatingPointError(
                f"The {phase} loss of seeds {seeds} is NaN or inf although their samples are "
                "finite: their weights produce non-finite values (a damaged checkpoint, or a "
                "diverged run). Restore a checkpoint from before."
            )

    def state_of(self, index: int) -> dict[str, torch.Tensor]:
        """Seed ``index``'s parameters and buffers, by the name its loss module gives them."""
        if not -self.num_seeds <= index < self.num_seeds:
            raise IndexError(f"Seed index {index} out of range for {self.num_seeds} seeds.")
        return {
            name: tensor[index].detach() for name, tensor in {**self.params, **self.buffers}.items()
        }

    def write_back(self) -> list[TAWMParts]:
        """Copy each seed's stacked weights into its :class:`TAWMParts` (for its planner); returns them."""
        with torch.no_grad():
            for index, part in enumerate(self.parts):
                state = self.state_of(index)
                for name, tensor in [*part.loss.named_parameters(), *part.loss.named_buffers()]:
                    tensor.copy_(state[name])
        return self.parts

    def share_weights(self) -> list[TAWMParts]:
        """Make each :class:`TAWMParts`' weights views of the stack's seed; returns the parts.

        The updates change the stacked tensors in place (Adam, the targets' Polyak step,
        the value scale), so after this each seed's planner and loss read its current
        weights with no :meth:`write_back`: a run that plans with the parts between
        updates copies nothing. The parts' tensors are the stack's from then on (a
        ``load_state_dict`` into a part writes into the stack).

        Examples:
            >>> from types import SimpleNamespace
            >>> from torchrl.data import Bounded, Composite, Unbounded
            >>> specs = SimpleNamespace(
            ...     observation_spec=Composite(observation=Unbounded(3), dt=Unbounded(1)),
            ...     full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))))
            >>> stack = StackedTAWM.from_seeds(specs, [0, 1], preset="tiny")
            >>> parts = stack.share_weights()
            >>> name, weight = next(iter(parts[1].loss.named_parameters()))
            >>> weight.data_ptr() == stack.params[name][1].data_ptr()
            True
        """
        stacked = {**self.params, **self.buffers}
        with torch.no_grad():
            for index, part in enumerate(self.parts):
                for name, tensor in [*part.loss.named_parameters(), *part.loss.named_buffers()]:
                    tensor.data = stacked[name].data[index]
        return self.parts
