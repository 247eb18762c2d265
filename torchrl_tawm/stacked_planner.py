"""StackedPlanner: K seeds' MPPI searches in one vmapped pass over their stacked model weights.

K :class:`~torchrl_tawm.TAWMPlanner` s with the same settings (each seed's planner, from
:func:`~torchrl_tawm.make_tawm`) are planned as one: :meth:`StackedPlanner.forward` takes
a tensordict ``[K, *batch]`` holding seed ``k``'s environments at ``[k]`` and runs the solo
planner's forward once, under :func:`torch.vmap` over the stacked weights (through
:func:`torch.func.functional_call`), so that seed ``k``'s environments are planned with
seed ``k``'s model only. Its random draws (the Gaussian candidates, the policy prior's
samples, the two Q functions drawn per value estimate, the Gumbel choice among the elites,
the exploration noise) come from seed ``k``'s own :class:`torch.Generator` with the shapes
and in the order of the solo planner, as :class:`~torchrl_tawm.StackedTAWM`'s update does
(docs/batched-seeds.md).
"""

from __future__ import annotations

import copy
import dataclasses
import warnings
from collections.abc import Sequence
from typing import Any

import torch
from tensordict import NestedKey, TensorDictBase

from torchrl_tawm.batched import StackedTAWM, _PerSeedCall, _seed_generators
from torchrl_tawm.dt import check_dt
from torchrl_tawm.planner import TAWMPlanner

__all__ = ["StackedPlanner"]

#: the planner attributes that are state, not settings: the module flags and the warned Δt
_NOT_SETTINGS = frozenset({"training", "_extrapolated", "_flat_modules"})


def _settings(planner: TAWMPlanner) -> dict[str, Any]:
    """What makes two planners plan alike: their plain attributes and their weights' layout."""
    settings = {
        name: value
        for name, value in vars(planner).items()
        if name not in _NOT_SETTINGS
        and (
            isinstance(value, (bool, int, float, str, tuple, list, type(None)))
            or dataclasses.is_dataclass(value)
        )
    }
    settings["training"] = planner.training
    settings["weights"] = [
        (name, tuple(tensor.shape), tensor.dtype)
        for name, tensor in [*planner.named_parameters(), *planner.named_buffers()]
    ]
    return settings


def _same_settings(planners: Sequence[TAWMPlanner]) -> None:
    first = _settings(planners[0])
    for index, planner in enumerate(planners[1:], start=1):
        other = _settings(planner)
        differ = sorted(key for key in set(first) | set(other) if first.get(key) != other.get(key))
        if differ:
            shown = {key: (first.get(key), other.get(key)) for key in differ if key != "weights"}
            raise ValueError(
                f"StackedPlanner stacks planners with the same settings, but planners[{index}] "
                f"differs from planners[0] in {differ} ({shown}). Build every seed's planner "
                "with the same make_tawm arguments (and the same train()/eval() mode)."
            )


class StackedPlanner:
    """K seeds' :class:`~torchrl_tawm.TAWMPlanner` s planned in one vmapped search.

    Seed ``k``'s actions are those of its own planner on ``tensordict[k]`` in a process
    whose global generator is in generator ``k``'s state (within float tolerance: the
    batched kernels round differently; the draws themselves are the solo ones bit for bit).

    Args:
        planners (sequence of TAWMPlanner): K planners with the same settings (horizon,
            samples, keys, Δt handling, ``mpc``, ...) and the same weight layout; seed
            ``k``'s weights are ``planners[k]``'s, stacked (:meth:`refresh` re-stacks them).

    Keyword Args:
        generators (sequence of torch.Generator, optional): seed ``k``'s random stream.
            Defaults to generators in the state of the global generator now (all equal):
            pass them, or build with :meth:`from_stack`, which shares the stack's.

    Examples:
        >>> import torch
        >>> from types import SimpleNamespace
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded, Composite, Unbounded
        >>> from torchrl_tawm import StackedPlanner, StackedTAWM
        >>> observations = Composite(observation=Unbounded(3), dt=Unbounded(1))
        >>> actions = Composite(action=Bounded(-1.0, 1.0, shape=(1,)))
        >>> specs = SimpleNamespace(observation_spec=observations, full_action_spec=actions)
        >>> stack = StackedTAWM.from_seeds(specs, [0, 1, 2], preset="tiny")
        >>> planner = StackedPlanner.from_stack(stack)  # follows the stack's updates
        >>> K, E = 3, 4  # seeds, environments per seed
        >>> td = TensorDict(
        ...     {"observation": torch.randn(K, E, 3), "dt": torch.full((K, E, 1), 0.05)}, [K, E]
        ... )
        >>> td = planner(td)
        >>> td["action"].shape, td["next", "_tdmpc2_prev_mean"].shape
        (torch.Size([3, 4, 1]), torch.Size([3, 4, 3, 1]))
    """

    def __init__(
        self,
        planners: Sequence[TAWMPlanner],
        *,
        generators: Sequence[torch.Generator] | None = None,
    ) -> None:
        planners = list(planners)
        if not planners:
            raise ValueError("StackedPlanner needs at least one TAWMPlanner, got none.")
        for index, planner in enumerate(planners):
            if not isinstance(planner, TAWMPlanner):
                raise TypeError(
                    f"StackedPlanner stacks TAWMPlanners, but planners[{index}] is a "
                    f"{type(planner).__name__}: pass each seed's parts.planner."
                )
        _same_settings(planners)
        self.num_seeds = len(planners)
        self.generators = _seed_generators(generators, self.num_seeds, "StackedPlanner", "planners")
        self.planners = planners
        # the skeleton the stacked tensors are swapped into; the planners keep their own tensors
        self.planner = copy.deepcopy(planners[0])
        keys = [
            name for name, _ in [*self.planner.named_parameters(), *self.planner.named_buffers()]
        ]
        self._per_seed = _PerSeedCall(self.planner, self.planner.q_ensemble, keys, self.generators)
        self.tensors: dict[str, torch.Tensor] = {}
        self.refresh()

    @classmethod
    def from_stack(
        cls, stack: StackedTAWM, *, generators: Sequence[torch.Generator] | None = None
    ) -> StackedPlanner:
        """The planners of ``stack``'s parts, planned on ``stack``'s stacked weights (:meth:`load_from`).

        The generators default to the stack's own (the same objects), as a solo process's
        planner and update draw from one global stream.
        """
        generators = stack.generators if generators is None else generators
        planner = cls([part.planner for part in stack.parts], generators=generators)
        return planner.load_from(stack)

    def refresh(self) -> StackedPlanner:
        """Re-stack the weights from the planners (after they were trained or loaded); returns self."""
        per_seed = [
            dict([*planner.named_parameters(), *planner.named_buffers()])
            for planner in self.planners
        ]
        with torch.no_grad():
            self.tensors = {
                name: torch.stack([seed[name].detach() for seed in per_seed])
                for name in per_seed[0]
            }
        return self

    def load_from(self, stack: StackedTAWM) -> StackedPlanner:
        """Plan on ``stack``'s stacked weights themselves (views, no copy); returns self.

        The views follow the stack's in-place updates, so one call is enough: later
        :meth:`StackedTAWM.update` s are planned with at once, with no copy per step.
        Seed ``k``'s weights are the stack's seed ``k``.
        """
        if stack.num_seeds != self.num_seeds:
            raise ValueError(
                f"StackedPlanner of {self.num_seeds} seeds cannot load a StackedTAWM of "
                f"{stack.num_seeds}: build it with StackedPlanner.from_stack(stack)."
            )
        # the planner names a tensor as its part's loss does, up to the module path: match by
        # identity in seed 0's part, whose planner and loss share the modules
        part = stack.parts[0]
        loss_names = {
            id(tensor): name
            for name, tensor in [*part.loss.named_parameters(), *part.loss.named_buffers()]
        }
        stacked = {**stack.params, **stack.buffers}
        mine = [*part.planner.named_parameters(), *part.planner.named_buffers()]
        tensors = {}
        for name, tensor in mine:
            source = stacked.get(loss_names.get(id(tensor)))
            if source is None or source.shape[1:] != tensor.shape or name not in self.tensors:
                raise ValueError(
                    f"StackedPlanner plans {name!r}, which the stack's models do not hold with "
                    f"shape {list(tensor.shape)}: the stack's parts were built with other "
                    "settings than these planners. Build it with StackedPlanner.from_stack(stack)."
                )
            tensors[name] = source.detach()
        self.tensors = tensors
        return self

    # -- keys and mode, as the solo planner's ---------------------------------------
    @property
    def in_keys(self) -> list[NestedKey]:
        """The solo planner's input keys (read under the seed dimension)."""
        return self.planner.in_keys

    @property
    def out_keys(self) -> list[NestedKey]:
        """The solo planner's output keys (written under the seed dimension)."""
        return self.planner.out_keys

    def train(self, mode: bool = True) -> StackedPlanner:
        """Set the planning mode (exploration noise when no exploration type is set); returns self."""
        self.planner.train(mode)
        return self

    def eval(self) -> StackedPlanner:
        """``train(False)``."""
        return self.train(False)

    # -- planning -------------------------------------------------------------------
    def _check_inputs(self, tensordict: TensorDictBase) -> None:
        """The solo planner's value checks, which cannot run under vmap, on every seed's inputs."""
        if tensordict.ndim < 1 or tensordict.batch_size[0] != self.num_seeds:
            raise ValueError(
                f"StackedPlanner takes a tensordict [K, *batch] with K = {self.num_seeds} seeds "
                f"first (seed k's environments at [k]: torch.stack of each seed's), got batch "
                f"size {list(tensordict.batch_size)}. A solo tensordict needs the seed "
                "dimension; a stack of another K needs as many planners."
            )
        planner = self.planner
        observation = tensordict.get(planner.observation_key, None)
        if observation is None:
            return  # the planner's forward names the missing key
        finite = torch.isfinite(observation).flatten(1).all(1)
        if not finite.all():
            seeds = torch.nonzero(~finite).flatten().tolist()
            raise ValueError(
                f"{planner.observation_key!r} holds non-finite values (NaN or inf) for seeds "
                f"{seeds}: a plan from them would be meaningless; check those seeds' "
                "environments (or a transform before the planner)."
            )
        if planner.reads_dt:
            dt = planner._read_dt(tensordict, observation.shape[:-1])
            if planner.train_dt_range is not None:
                planned = planner.plan_dt is not None and planner.mpc
                planner._warn_outside_training(dt.clamp_min(planner.plan_dt) if planned else dt)
        if planner.latency:
            latency = tensordict.get(planner.latency_key, None)
            if latency is not None:
                check_dt(latency, name=str(planner.latency_key))

    def _seed_forward(
        self, tensors: dict[str, torch.Tensor], tensordict: TensorDictBase, seed_index: torch.Tensor
    ) -> TensorDictBase:
        return self._per_seed(tensors, (tensordict,), seed_index)

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Plan for every seed's environments and write the action and warm-start outputs.

        Args:
            tensordict: ``[K, *batch]``, what the solo planner reads, seed ``k``'s at ``[k]``.

        Raises:
            ValueError: for a tensordict without the K seeds first, a non-finite
                observation (naming the seeds), or a Δt that is not finite and positive;
                and what the solo planner raises (a missing key, a wrong shape).

        Warns:
            UserWarning: once per distinct Δt outside ``train_dt_range``.

        Returns:
            The input tensordict with the solo planner's outputs (``[K, *batch, ...]``).
        """
        self._check_inputs(tensordict)
        seed_index = torch.arange(self.num_seeds)
        with warnings.catch_warnings():
            # a few ops without a batching rule make vmap loop over the seeds, and say so
            warnings.filterwarnings("ignore", message="There is a performance drop because")
            planned = torch.vmap(self._seed_forward, randomness="same")(
                self.tensors, tensordict.copy(), seed_index
            )
        for key in self.planner.out_keys:
            tensordict.set(key, planned.get(key))
        return tensordict

    __call__ = forward

    def __repr__(self) -> str:
        return f"{type(self).__name__}(num_seeds={self.num_seeds}, planner={self.planner!r})"
