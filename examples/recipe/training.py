"""A training run of the recipe: :class:`TrainingRun` (``examples/train.py`` is its command line).

TorchRL's ``TdMpc2Trainer`` runs the loop: the environment carries
``VariableDtTransform`` (Δt drawn per episode), TorchRL's ``Collector`` gathers one
decision per environment and step, a ``TensorDictReplayBuffer`` with a
``SliceSampler`` serves sub-trajectories of ``horizon`` transitions, and
``TdMpc2OptimizationStepper`` runs TD-MPC2's update (model and Q, then the policy
prior, then the target Qs) on ``TAWMLoss``. The recipe adds through the trainer's
hooks what the trainer lacks: the first ``seed_steps`` decisions are random,
``seed_updates`` updates follow in one burst, then ``updates_per_step`` per step;
checkpoints (weights, optimizers, step counters, random states, the episodes in
progress, optionally the replay buffer; with the checksums of their files) are
written atomically at the first episode boundary after each
``checkpoint.interval`` steps and when the run ends, and on Ctrl-C or SIGTERM at
the end of the episode in progress; a resume from any of them is exact
(:mod:`recipe.resume`, docs/reliability.md);
episode returns and losses go to the logger; a progress bar shows the rate and a
remaining time measured on the learning steps.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.checkpoint import GlobalRNGState, StopOnSignal
from torchrl.record.loggers import get_logger
from torchrl.trainers import UpdateWeights
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper, TdMpc2Trainer

from torchrl_tawm._upstream import post_step_hooks

from .checkpoints import ExtendableReplayBuffer, make_checkpointer, model_identity
from .collectors import check_collector, frames_per_batch, make_collector
from .config import check_settings, collector_kind, num_workers
from .envs import make_env, make_sampler
from .hooks import CheckpointSchedule, LearningRate, ProgressBar
from .models import make_model, make_replay_buffer
from .resume import CollectorStates, buffer_size, check_model_identity, resolve_resume
from .runtime import configure_torch, seed_everything


class _LastMetricsStepper(TdMpc2OptimizationStepper):
    """TorchRL's TD-MPC2 update, keeping the metrics of the last update.

    ``TdMpc2Trainer`` averages an update's metrics over a batch; the recipe logs
    those of the batch's last update, which this stepper keeps in
    :attr:`last_metrics` (``None`` before the first update).
    """

    last_metrics: TensorDictBase | None = None

    def step(self, trainer, sub_batch: TensorDictBase) -> TensorDictBase:
        self.last_metrics = super().step(trainer, sub_batch)
        return self.last_metrics


class TrainingRun:
    """Everything a training run holds, built from ``cfg``; :meth:`run` trains it.

    Building does not train: ``TrainingRun(cfg)`` makes the environment, the model
    set, the optimizers, the replay buffer, the logger and the checkpointer, and
    restores the last checkpoint when ``cfg.resume`` is true. :meth:`make_trainer`
    builds the collector and TorchRL's ``TdMpc2Trainer`` with the recipe's hooks,
    and :meth:`run` trains with it.
    """

    def __init__(self, cfg: DictConfig) -> None:
        self.cfg = cfg
        check_settings(cfg)
        check_collector(cfg)
        self.resume_path = resolve_resume(cfg)
        configure_torch(cfg.threads, cfg.model.preset)
        self.seed = int(cfg.seed)
        seed_everything(self.seed)
        self.run_dir = Path(cfg.run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)

        # collector=multi or ray: the environments live in the workers (self.env gives the
        # model its specs); the single collector is one worker in this process
        self.env = make_env(cfg, make_sampler(cfg, self.seed), self.seed)
        self.parts = make_model(cfg, self.env)
        if self.resume_path is not None:
            check_model_identity(self.resume_path, self.parts)
        self.planner, self.loss = self.parts.planner, self.parts.loss
        if cfg.collect_with not in ("planner", "prior"):
            raise ValueError(
                f"collect_with must be 'planner' or 'prior', got {cfg.collect_with!r}."
            )
        if cfg.collect_with == "prior":  # the planner's default is to plan
            self.planner.mpc = False
        self.env.append_transform(self.planner.make_tensordict_primer())
        optimizer_model, optimizer_actor = self.parts.optimizers(
            lr=float(cfg.optim.lr), encoder_lr_scale=float(cfg.optim.encoder_lr_scale)
        )
        # TdMpc2Trainer builds its stepper with the default target τ: the recipe's is passed.
        self.stepper = _LastMetricsStepper(
            self.loss, optimizer_model, optimizer_actor, target_tau=float(cfg.optim.target_tau)
        )
        self.replay_buffer = make_replay_buffer(cfg, self.parts, buffer_size(cfg, self.resume_path))
        self.logger = None
        if cfg.log.backend:
            self.logger = get_logger(
                cfg.log.backend,
                logger_name=str(self.run_dir),
                experiment_name="logs",
                wandb_kwargs={"mode": cfg.log.mode, "project": cfg.log.project},
            )

        self.run_state = {
            "collected_frames": 0,
            "updates": 0,
            "episodes": 0,
            "seed_burst_done": False,
            # whether the checkpoint was written where every environment had just ended an
            # episode (the schedule prefers those; a resume is exact from any checkpoint)
            "episode_boundary": True,
        }
        self.kind, self.workers = collector_kind(cfg), num_workers(cfg)
        self.environments = CollectorStates(self.workers, in_process=self.kind == "single")
        self.rng = GlobalRNGState()
        self.checkpointer = make_checkpointer(
            cfg,
            self.resume_path,
            loss_module=self.loss,
            optimization_stepper=self.stepper,
            replay_buffer=ExtendableReplayBuffer(self.replay_buffer),
            environments=self.environments,
            run_state=self.run_state,
            rng=self.rng,
            config=OmegaConf.to_container(cfg, resolve=False),
            model=model_identity(self.parts.config),
        )
        # updates keep one per environment step, of every worker's environments
        num_envs = int(self.env.batch_size.numel()) if len(self.env.batch_size) else 1
        self.frames_per_batch = frames_per_batch(cfg, num_envs)
        # Updates wait until the buffer can serve a full batch: after a resume whose
        # checkpoint left the buffer out, it refills first.
        self.min_buffer = self.replay_buffer.batch_size
        self._restored_rng: dict | None = None
        if self.resume_path is not None:
            self.checkpointer.restore()
            self._restored_rng = self.rng.state_dict()
        self.checkpoints = CheckpointSchedule(
            self.checkpointer, self.run_state, int(cfg.checkpoint.interval)
        )
        self.progress = ProgressBar(cfg.total_steps, self.run_state, str(cfg.model.name))
        self.trainer: TdMpc2Trainer | None = None

    def make_collector(self, policy=None):
        """The collector for the steps still to run; on resume, the episodes and random state go on.

        It acts with the run's planner, or with ``policy`` (a module with the planner's keys).

        Its construction resets the environments and draws random numbers that the run
        straight through drew before the checkpoint: the saved ones are loaded back into
        it (:class:`~recipe.resume.CollectorStates`) and the saved random state after it.
        """
        cfg = self.cfg
        collected, total = int(self.run_state["collected_frames"]), int(cfg.total_steps)
        collector = make_collector(
            cfg,
            self.env,
            self.planner if policy is None else policy,
            frames_per_batch=self.frames_per_batch,
            total_frames=total - collected,
            init_random_frames=max(0, int(cfg.seed_steps) - collected),
        )
        self.environments.collector = collector
        if self._restored_rng is not None:
            if not self.environments.apply():
                print(
                    f"Resuming from {self.resume_path}: a simulator's state could not be saved "
                    "(recipe.resume), so the episodes in progress restart and the run will not be "
                    "bit-identical to one run straight through."
                )
            self.rng.load_state_dict(self._restored_rng)
        return collector

    def make_trainer(self) -> TdMpc2Trainer:
        """The collector and TorchRL's ``TdMpc2Trainer`` for the steps still to run.

        The trainer collects, fills the replay buffer, samples it and runs the
        stepper with ``clip_norm=optim.grad_clip``; the recipe's hooks set each
        batch's number of updates (seed phase, burst, ``updates_per_step``), count
        episodes and updates, log, checkpoint and drive the progress bar. Its own
        progress bar, checkpointing, seed pretraining and loss logging are off. Its
        weight-sync hook sends the planner's weights to the ``collector=multi`` or ``ray``
        workers every ``collector.sync_every`` batches (docs/scale-out.md); with the single
        collector, whose policy is the learner's planner, it would copy them onto themselves
        and never runs.
        """
        cfg = self.cfg
        collected, total = int(self.run_state["collected_frames"]), int(cfg.total_steps)
        collector = self.make_collector()
        trainer = TdMpc2Trainer(
            collector=collector,
            total_frames=total,
            loss_module=self.loss,
            planner=self.planner,
            optimization_stepper=self.stepper,
            replay_buffer=self.replay_buffer,
            optim_steps_per_batch=0,  # set per batch by _schedule_updates
            logger=self.logger,
            clip_grad_norm=True,
            clip_norm=float(cfg.optim.grad_clip),
            progress_bar=False,
            auto_log_optim_steps=False,
        )
        trainer.collected_frames = collected
        # the trainer registers its UpdateWeights hook with an interval of one batch; the
        # single collector's policy is the learner's planner (TdMpc2Trainer checks it), so
        # its sync copies the weights onto themselves: never run (about 1 ms a step)
        interval = sys.maxsize if self.kind == "single" else int(cfg.collector.sync_every)
        for hook in post_step_hooks(trainer):
            if isinstance(hook, UpdateWeights):
                hook.update_weights_interval = interval
        trainer.register_op("batch_process", self._schedule_updates)
        trainer.register_op("pre_steps_log", self._record_episodes)
        trainer.register_op("post_optim", self._count_update)
        trainer.register_op("post_steps_log", self._log_metrics)
        self.learning_rate = LearningRate()
        trainer.register_op("post_steps", lambda: self.learning_rate.observe(self.run_state))
        self.checkpoints.register(trainer, total)
        if cfg.progress:
            self.progress.register(trainer)
        self.trainer = trainer
        return trainer

    def run(self) -> dict:
        """Train until ``total_steps`` (or a stop signal); returns a summary of the run."""
        collected, total = int(self.run_state["collected_frames"]), int(self.cfg.total_steps)
        if collected >= total:
            print(f"Run {self.run_dir} already reached {collected} >= total_steps={total} steps.")
            return dict(self.run_state)
        trainer = self.make_trainer()
        start = time.perf_counter()
        # The first SIGINT / SIGTERM stops the run at the next episode boundary, with a
        # checkpoint there; a second one stops it at once.
        with StopOnSignal(on_request=self.checkpoints.on_signal) as stop:
            trainer.train()
        summary = dict(self.run_state)
        summary["steps_per_second"] = (int(self.run_state["collected_frames"]) - collected) / max(
            time.perf_counter() - start, 1e-9
        )
        summary["learning_steps_per_second"] = self.learning_rate.rate(self.run_state)
        summary["stopped_by_signal"] = stop.requested
        return summary

    # The trainer's hooks of the run itself, in the order the trainer runs them.

    def _schedule_updates(self, batch: TensorDictBase) -> TensorDictBase:
        """``batch_process`` (after the trainer's replay-buffer extend): this batch's updates."""
        self.trainer.optim_steps_per_batch = self.updates_due(batch)
        return batch

    def updates_due(self, batch: TensorDictBase) -> int:
        """Count ``batch``'s steps as collected; the number of updates they call for.

        No updates before ``seed_steps`` or while the buffer (already extended with
        ``batch``) cannot serve a full batch; then ``updates_per_step`` per collected step,
        plus ``seed_updates`` once. A fractional ``updates_per_step`` ``u`` gives, by the
        ``L``-th step from ``seed_steps`` on, ``floor(u L)`` updates in all: the same count
        at every step of a resumed run (it depends on the step alone).
        """
        cfg, run_state = self.cfg, self.run_state
        before = int(run_state["collected_frames"])
        collected = before + batch.numel()
        updates = 0
        if collected >= int(cfg.seed_steps) and len(self.replay_buffer) >= self.min_buffer:
            if float(cfg.updates_per_step).is_integer():
                updates = int(cfg.updates_per_step) * batch.numel()
            else:
                updates = _learning_updates(cfg, collected) - _learning_updates(cfg, before)
            if not run_state["seed_burst_done"]:
                updates += int(cfg.seed_updates)
                run_state["seed_burst_done"] = True
        run_state["collected_frames"] = collected
        return updates

    def _record_episodes(self, batch: TensorDictBase) -> None:
        """``pre_steps_log``: count the episodes that ended in ``batch``; log the last one."""
        done = batch.get(("next", "done")).reshape(-1)
        if not done.any():
            return
        step = int(self.run_state["collected_frames"])
        episode_reward = batch.get(("next", "episode_reward")).reshape(-1)[done]
        steps = batch.get(("next", "step_count")).reshape(-1)[done]
        dts = batch.get("dt").reshape(-1)[done]
        self.run_state["episodes"] += int(done.sum())
        last_return, last_dt = float(episode_reward[-1]), float(dts[-1])
        self.progress.last_return, self.progress.last_dt = last_return, last_dt
        if self.logger is not None:
            self.logger.log_scalar("train/episode_return", last_return, step=step)
            self.logger.log_scalar(
                "train/time_avg_reward", float(episode_reward[-1] / steps[-1]), step=step
            )
            self.logger.log_scalar("train/episode_dt", last_dt, step=step)

    def _count_update(self) -> None:
        """``post_optim``: one more update."""
        self.run_state["updates"] += 1

    def _log_metrics(self, batch: TensorDictBase) -> None:
        """``post_steps_log``: the last update's metrics, every ``log_interval`` steps."""
        metrics = self.stepper.last_metrics
        collected = int(self.run_state["collected_frames"])
        if (
            self.logger is not None
            and metrics is not None
            and collected % int(self.cfg.log_interval) < batch.numel()
        ):
            for key, value in metrics.items():
                self.logger.log_scalar(f"train/{key}", float(value), step=collected)


def _learning_steps(cfg: DictConfig, step: int) -> int:
    """How many of the first ``step`` steps bring updates: from ``seed_steps`` on."""
    return max(0, int(step) - int(cfg.seed_steps) + 1)


def _learning_updates(cfg: DictConfig, step: int) -> int:
    """``floor(u L)``: the updates ``updates_per_step`` ``u`` calls for by the ``L``-th learning step."""
    return math.floor(float(cfg.updates_per_step) * _learning_steps(cfg, step) + 1e-9)


def scheduled_updates(cfg: DictConfig, steps: int) -> int:
    """The updates a run of ``cfg`` makes in ``steps`` steps (:meth:`TrainingRun.updates_due`,
    its buffer full enough from ``seed_steps`` on, one step per batch)."""
    if _learning_steps(cfg, steps) == 0:
        return 0
    return int(cfg.seed_updates) + _learning_updates(cfg, steps)


def ratio_for_updates(cfg: DictConfig, steps: int, updates: int) -> float:
    """The ``updates_per_step`` that gives a run of ``cfg`` ``updates`` updates in ``steps`` steps.

    Raises:
        ValueError: if ``steps`` end before learning starts, or ``updates`` are fewer than
            the seed burst.
    """
    learning = _learning_steps(cfg, steps)
    if learning < 1 or updates < int(cfg.seed_updates):
        raise ValueError(
            f"{updates} updates in {steps} steps cannot be scheduled after {cfg.seed_steps} "
            f"seed steps and a burst of {cfg.seed_updates} updates."
        )
    return (int(updates) - int(cfg.seed_updates)) / learning


def train(cfg: DictConfig) -> dict:
    """Build the run described by ``cfg`` and train it; returns a summary."""
    return TrainingRun(cfg).run()
