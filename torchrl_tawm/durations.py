"""How long each decision lasts, chosen by the planner: the range, the grid and the objective."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch

from torchrl_tawm.dt import check_real, check_seconds

__all__ = ["DurationSearch"]


@dataclass(frozen=True)
class DurationSearch:
    """The durations a :class:`~torchrl_tawm.TAWMPlanner` searches over, and what they cost.

    The search samples one extra dimension ``u`` in ``[-1, 1]`` per planning step next to
    the action (MPPI's mean, spread, elites and warm start carry it as they carry the
    action) and runs each step for ``Δt = low · (high / low) ** ((u + 1) / 2)``: log-uniform
    over ``[low, high]`` at the start of the search. With ``grid``, ``Δt`` is the grid value
    nearest in log time instead.

    The objective is the return in time, so that plans whose steps last differently compare:
    a step of ``Δt`` earns its predicted reward times ``Δt / ref`` (the reward is a rate: the
    one this package's environments give a decision is the task's reward where the decision
    ends, which does not grow with its span) and is discounted by
    ``γ ** (Δt / ref)``, where ``ref`` is the Δt at which the model's discount ``γ`` is one
    decision's (the training default Δt). The value after the horizon is the Q of the
    policy prior at ``ref``, the same for every plan. ``decision_cost`` ``c`` is subtracted
    at each decision, and ``c / (1 - γ)`` from that value (the decisions after the horizon,
    at ``ref``): the objective "return minus ``c`` × decisions". A budget of decisions per
    second of simulated time is ``low``: no plan decides faster than ``1 / low``.

    The horizon counts decisions, not seconds: every sample takes ``horizon`` model steps
    (so they batch), and a plan of longer steps looks further ahead.

    Args:
        low, high (float): the shortest and the longest duration, in seconds.

    Keyword Args:
        grid (sequence of float, optional): the durations allowed, within ``[low, high]``.
            Defaults to ``None`` (any).
        ref (float): the Δt of one decision's discount, in seconds.
        decision_cost (float, optional): ``c``, in reward units of a decision at ``ref``.
            Defaults to ``0.0``.

    Examples:
        >>> import torch
        >>> from torchrl_tawm import DurationSearch
        >>> search = DurationSearch(0.01, 0.2, ref=0.05)
        >>> search.dt(torch.tensor([-1.0, 1.0])).tolist()
        [0.009999999776482582, 0.20000000298023224]
        >>> round(search.u(torch.tensor(0.05)).item(), 4)  # where 0.05 s lies in the search
        0.0745
        >>> DurationSearch(0.01, 0.2, grid=[0.02, 0.05, 0.2], ref=0.05).dt(torch.tensor([-1.0, 0.1])).tolist()
        [0.019999999552965164, 0.05000000074505806]
    """

    low: float
    high: float
    grid: tuple[float, ...] | None = None
    ref: float = 0.0
    decision_cost: float = 0.0

    def __init__(
        self,
        low: float,
        high: float,
        *,
        grid: Sequence[float] | None = None,
        ref: float,
        decision_cost: float = 0.0,
    ) -> None:
        low = check_seconds("the shortest duration (low)", low)
        high = check_seconds("the longest duration (high)", high)
        if not low < high:
            raise ValueError(
                f"A duration search needs low < high, got [{low!r}, {high!r}] s: a single "
                "duration is a fixed Δt (plan without a search)."
            )
        if grid is not None:
            grid = tuple(sorted(check_seconds("a grid duration", value) for value in grid))
            outside = [value for value in grid if not low <= value <= high]
            if len(grid) < 2 or outside:
                raise ValueError(
                    f"grid must hold at least two durations within [{low!r}, {high!r}] s, got "
                    f"{list(grid)!r}" + (f" ({outside} outside)" if outside else "") + "."
                )
        ref = check_seconds("ref (the Δt of one decision's discount)", ref)
        decision_cost = check_real("decision_cost", decision_cost, "a cost in reward units")
        if decision_cost < 0:
            raise ValueError(
                f"decision_cost must be >= 0 (a cost per decision), got {decision_cost!r}."
            )
        for name, value in (
            ("low", low),
            ("high", high),
            ("grid", grid),
            ("ref", ref),
            ("decision_cost", float(decision_cost)),
        ):
            object.__setattr__(self, name, value)

    def dt(self, u: torch.Tensor) -> torch.Tensor:
        """The duration of each search coordinate ``u`` in ``[-1, 1]``, in seconds (``u``'s dtype)."""
        # in float64, so that u = ±1 gives low and high as the environment rounds them
        log_low, log_high = math.log(self.low), math.log(self.high)
        log_dt = log_low + (u.double().clamp(-1, 1) + 1) * (0.5 * (log_high - log_low))
        if self.grid is not None:
            log_grid = torch.tensor([math.log(v) for v in self.grid], dtype=torch.float64)
            nearest = (log_dt.unsqueeze(-1) - log_grid.to(u.device)).abs().argmin(-1)
            return torch.tensor(self.grid, dtype=u.dtype, device=u.device)[nearest]
        return log_dt.exp().to(u.dtype)

    def u(self, dt: torch.Tensor) -> torch.Tensor:
        """The search coordinate of a duration (clamped to ``[-1, 1]``), the inverse of :meth:`dt`."""
        log_low, log_high = math.log(self.low), math.log(self.high)
        u = (dt.double().log() - log_low) / (0.5 * (log_high - log_low)) - 1
        return u.clamp(-1, 1).to(dt.dtype)
