"""The episode clocks of :class:`~torchrl_tawm.VariableDtTransform`: where episodes and segments end.

An episode ends in physical time (``max_time``, with ``min_steps``) or in decisions
(``max_steps``); a within-episode redraw ends a segment after ``segment_steps`` decisions or
``segment_time`` seconds. Each batch element keeps its own clocks: the decisions and seconds
of its episode, and of its segment.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from torchrl_tawm.dt import DT_RTOL

__all__ = ["EpisodeClocks"]


def _restart(mask: torch.Tensor, *clocks: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Each clock set to zero where ``mask`` holds (the elements whose episode or segment restarts)."""
    return tuple(torch.where(mask, torch.zeros_like(clock), clock) for clock in clocks)


class EpisodeClocks:
    """The clocks half of :class:`~torchrl_tawm.VariableDtTransform`: episode limits and segments.

    A mixin: it reads the transform's limits (``max_time``, ``min_steps``, ``max_steps``),
    segment settings, Δt in force, adapter and keys, and keeps ``_elapsed`` / ``_steps`` (the
    episode's seconds and decisions) and ``_segment`` (the segment's decisions and seconds).
    """

    def _start_clocks(self, mask: torch.Tensor | None) -> None:
        """Zero the clocks of the elements ``mask`` resets (every element where ``None``)."""
        if mask is None:
            shape, device = self._dt.shape, self._dt.device
            self._elapsed = torch.zeros(shape, dtype=torch.float64, device=device)
            self._steps = torch.zeros(shape, dtype=torch.int64, device=device)
            self._segment = (self._steps.clone(), self._elapsed.clone())
        else:
            self._elapsed, self._steps = _restart(mask, self._elapsed, self._steps)
            self._segment = _restart(mask, *self._segment)

    def _end_episodes(self, next_tensordict: TensorDictBase, span: torch.Tensor) -> None:
        """Advance the episode clocks by a decision of ``span`` seconds; truncate the episodes over."""
        if self.max_time is None and self.max_steps is None:
            return  # the clocks are kept only for an episode limit: they cost a third of a step
        self._steps = self._steps + 1
        over = torch.zeros_like(self._steps, dtype=torch.bool)
        if self.max_time is not None:
            self._elapsed = self._elapsed + span.to(torch.float64)
            # Δt is float32: DT_RTOL absorbs its rounding over an episode (dt.episode_steps).
            over = self._elapsed >= self.max_time * (1 - DT_RTOL)
            if self.min_steps is not None:
                over = over & (self._steps >= self.min_steps)
        if self.max_steps is not None:
            over = over | (self._steps >= self.max_steps)
        truncated = next_tensordict.get(self.truncated_key, None)
        over = over.reshape(next_tensordict.get("done").shape)
        truncated = over if truncated is None else truncated | over
        next_tensordict.set(self.truncated_key, truncated)
        next_tensordict.set("done", next_tensordict.get("done") | over)

    def _redraw(self, span: torch.Tensor) -> None:
        """Draw a new Δt where a segment has just ended and apply it from the next decision."""
        steps, elapsed = self._segment
        steps = steps + 1
        if self.segment_steps is not None:
            due = steps >= self.segment_steps
        else:
            elapsed = elapsed + span.to(torch.float64)
            due = elapsed >= self.segment_time * (1 - DT_RTOL)
        if due.any():
            # a draw for every element, as at a reset, so the stream does not depend on which
            new_dt = self._draw(self._dt.shape[:-1], self._dt.device)
            everywhere = bool(due.all())
            self._nominal = new_dt if everywhere else torch.where(due, new_dt, self._nominal)
            if self.jitter is None:  # with jitter, _step applies every element's next interval
                self._dt = self._nominal
                self.adapter.apply(self._dt, None if everywhere else due)
            steps, elapsed = _restart(due, steps, elapsed)
        self._segment = (steps, elapsed)
