"""The trainer hooks of a training run that are objects of their own: checkpoints and progress.

Each ``register(trainer)`` adds its operations to TorchRL's trainer
(``trainer.register_op``); :class:`~recipe.training.TrainingRun` builds them.

- :class:`CheckpointSchedule`: the scheduled checkpoints, the stop signals and the final
  checkpoint (docs/reliability.md says when each is written);
- :class:`ProgressBar`: the rate, the remaining time and the last episode's return and Δt.
"""

from __future__ import annotations

import sys
import time

from tensordict import TensorDictBase
from torchrl.checkpoint import RunCheckpointer


class CheckpointSchedule:
    """When the run's checkpoints are written, and how a stop signal ends the run.

    A checkpoint is due every ``interval`` steps and written at the first batch after it
    that ends where every environment had just ended an episode (``run_state
    ["episode_boundary"]`` true); where none comes (with several environments, episodes
    seldom end together) it is written mid-episode once ``2 * interval`` steps have passed
    since the last one, and this is said. A resume is exact from either
    (:mod:`recipe.resume`). The first SIGINT / SIGTERM (:meth:`on_signal`) stops the run
    at the next episode boundary, with a checkpoint there, or ``interval`` steps later
    mid-episode; the final checkpoint is written when the run ends between two batches.
    """

    def __init__(self, checkpointer: RunCheckpointer, run_state: dict, interval: int) -> None:
        self.checkpointer, self.run_state, self.interval = checkpointer, run_state, int(interval)
        self.trainer = None
        self.total_steps: int | None = None
        self.last_saved = int(run_state["collected_frames"])
        self.at_batch_boundary = True
        self.episode_boundary = True
        self.stop_signal: str | None = None
        self.signal_step = 0

    def register(self, trainer, total_steps: int) -> None:
        self.trainer, self.total_steps = trainer, int(total_steps)
        trainer.register_op("batch_process", self.observe)
        trainer.register_op("post_steps", self.after_batch)
        trainer.register_op("shutdown", self.final)

    def observe(self, batch: TensorDictBase) -> TensorDictBase:
        """``batch_process``: whether every environment's last step in ``batch`` ended an episode."""
        self.at_batch_boundary = False
        done = batch.get(("next", "done"))  # [*environments, time, 1], whichever the collector
        self.episode_boundary = bool(done[..., -1, :].all())
        return batch

    def after_batch(self) -> None:
        """``post_steps`` (after the trainer's weight sync): the checkpoint, if one is due."""
        step = int(self.run_state["collected_frames"])
        stopping = self.stop_signal is not None
        if self.episode_boundary:
            self.run_state["episode_boundary"] = True
            self._save(step, force=stopping)
        elif step - self.last_saved >= 2 * self.interval or (
            stopping and step - self.signal_step >= self.interval
        ):
            self.run_state["episode_boundary"] = False
            self._save(step, force=True)
            print(
                f"Checkpoint at step {step} written mid-episode (no step where every environment "
                "had just ended an episode came in time); a resume from it continues the "
                "episodes in progress.",
                file=sys.stderr,
            )
        else:
            stopping = False
        if stopping:
            self.trainer.request_stop(f"received {self.stop_signal}")
        self.at_batch_boundary = True

    def on_signal(self, name: str) -> None:
        """``StopOnSignal``'s first signal: stop at the next episode boundary."""
        self.stop_signal = name
        self.signal_step = int(self.run_state["collected_frames"])
        print(
            f"{name}: the run stops at the end of the episode in progress and checkpoints there; "
            f"a second {name} stops it now, and the steps since the last checkpoint are lost.",
            file=sys.stderr,
        )

    def final(self) -> None:
        """``shutdown`` (before the collector closes the environments): the final checkpoint.

        Written when the loop stopped between two batches at an episode boundary (a
        stop signal) or at ``total_steps`` (mid-episode or not: it holds the trained
        model). An exception raised while a batch was being processed, or a second
        signal mid-episode, leaves the last checkpoint as it is, and says so.
        """
        step = int(self.run_state["collected_frames"])
        finished = step >= self.total_steps
        if self.at_batch_boundary and (self.episode_boundary or finished):
            self.run_state["episode_boundary"] = self.episode_boundary
            self._save(step, force=True)
        elif self.last_saved != step:
            print(
                f"The run stopped at step {step}, mid-episode or mid-batch: no checkpoint was "
                f"written there; a resume continues from the last one (step "
                f"{self.last_saved}), and the steps since are lost.",
                file=sys.stderr,
            )

    def _save(self, step: int, force: bool = False) -> None:
        if self.checkpointer.save(step, force=force) is not None:
            self.last_saved = step


class LearningRate:
    """Steps per second of the learning phase: from the end of the first batch with updates.

    The seed phase (random actions, no updates) and the burst of seed updates run at
    other speeds than learning; this is the rate :class:`ProgressBar` shows, kept for the
    run's summary (``learning_steps_per_second``).
    """

    def __init__(self) -> None:
        self.start: tuple[float, int] | None = None

    def observe(self, run_state: dict) -> None:
        """After a batch: start the clock at the first batch that ran updates."""
        if self.start is None and int(run_state["updates"]) > 0:
            self.start = (time.perf_counter(), int(run_state["collected_frames"]))

    def rate(self, run_state: dict) -> float | None:
        """The learning steps per second so far; ``None`` before two batches of learning."""
        if self.start is None:
            return None
        seconds, steps = time.perf_counter() - self.start[0], int(run_state["collected_frames"])
        return (steps - self.start[1]) / seconds if steps > self.start[1] and seconds > 0 else None


class ProgressBar:
    """A tqdm bar over ``total_steps``: the rate, the remaining time, the last episode's return and Δt.

    The rate (``smoothing=0``: the mean since the clock started, not an average of the
    last batches, which jumps) counts from the end of the first batch with updates: the
    seed phase and the burst of seed updates run at other speeds than learning.
    """

    def __init__(self, total_steps: int, run_state: dict, name: str) -> None:
        self.total_steps, self.run_state, self.name = int(total_steps), run_state, name
        self.bar = None
        self.last_return, self.last_dt = float("nan"), float("nan")
        self._updates_at_start: int | None = None

    def register(self, trainer) -> None:
        trainer.register_op("setup", self.open)
        trainer.register_op("post_steps_log", self.update)
        trainer.register_op("shutdown", self.close)

    def open(self) -> None:
        """``setup``: the bar, from the steps already collected."""
        from tqdm.auto import tqdm

        self.bar = tqdm(
            total=self.total_steps,
            initial=int(self.run_state["collected_frames"]),
            unit="step",
            desc=self.name,
            smoothing=0,
        )
        self._updates_at_start = int(self.run_state["updates"])

    def update(self, batch: TensorDictBase) -> None:
        """``post_steps_log``: advance the bar; show the last episode's return and Δt."""
        bar = self.bar
        bar.update(batch.numel())
        if (
            self._updates_at_start is not None
            and self.run_state["updates"] > self._updates_at_start
        ):
            bar.initial = bar.n
            bar.start_t = bar.last_print_t = time.time()  # as tqdm.reset does, keeping n
            self._updates_at_start = None
        bar.set_postfix(ret=f"{self.last_return:.1f}", dt=f"{self.last_dt:.3f}", refresh=False)

    def close(self) -> None:
        """``shutdown``: close the bar."""
        self.bar.close()
