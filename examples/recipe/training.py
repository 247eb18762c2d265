"""A training run of the recipe: :class:`TrainingRun` (``examples/train.py`` is its command line).

TorchRL's ``TdMpc2Trainer`` runs the loop: the environment carries
``VariableDtTransform`` (Δt drawn per episode), TorchRL's ``Collector`` gathers one
decision per environment and step, a ``TensorDictReplayBuffer`` with a
``SliceSampler`` serves sub-trajectories of ``horizon`` transitions, and
``TdMpc2OptimizationStepper`` runs TD-MPC2's update (model and Q, then the policy
prior, then the target Qs) on ``TAWMLoss``. The recipe adds through the trainer's
hooks what the trainer lacks: the first ``seed_steps`` decisions are random,
``seed_updates`` updates follow in one burst, then ``updates_per_step`` per step;
checkpoints (weights, optimizers, step counters, random states, what the next
episodes start from, optionally the replay buffer; with the checksums of their
files) are written atomically at the first episode boundary after each
``checkpoint.interval`` steps and when the run ends, and on Ctrl-C or SIGTERM at
the end of the episode in progress, so that a resume is exact (docs/reliability.md);
episode returns and losses go to the logger; a progress bar shows the rate and a
remaining time measured on the learning steps.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.checkpoint import Checkpoint, GlobalRNGState, RunCheckpointer, StopOnSignal
from torchrl.record.loggers import get_logger
from torchrl.trainers import UpdateWeights
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper, TdMpc2Trainer

from torchrl_tawm import TAWMParts
from torchrl_tawm._upstream import post_step_hooks

from .checkpoints import (
    ExtendableReplayBuffer,
    VerifiedRotation,
    has_checkpoints,
    identity_mismatches,
    intact_checkpoint,
    model_identity,
    non_finite_tensors,
    remove_leftovers,
    saved_buffer_size,
)
from .collectors import (
    DtSamplers,
    EpisodeStart,
    WorkerStates,
    check_collector,
    collector_kind,
    frames_per_batch,
    make_collector,
    num_workers,
)
from .envs import make_env, make_sampler
from .models import checkpoint_dir, make_model, make_replay_buffer
from .runtime import configure_torch, seed_everything

#: Config entries that must match between a checkpoint and the run that resumes it. The
#: model must match too, compared by the settings ``make_tawm`` resolved
#: (:func:`recipe.checkpoints.model_identity`): a ``null`` entry means the library's default.
IDENTITY_KEYS = ("env.kind", "env.name", "seed")


def _select(cfg: dict, dotted: str):
    for part in dotted.split("."):
        if not isinstance(cfg, dict) or part not in cfg:
            return None
        cfg = cfg[part]
    return cfg


#: Settings that must be whole numbers at or above a bound: ``(key, bound, what it counts)``.
_COUNT_SETTINGS = (
    ("total_steps", 1, "environment steps to train"),
    ("checkpoint.interval", 1, "steps between checkpoints"),
    ("seed_steps", 0, "random-action steps before learning"),
    ("seed_updates", 0, "updates in the burst after the seed phase"),
    ("updates_per_step", 0, "updates per environment step"),
)


def check_settings(cfg: DictConfig) -> None:
    """Refuse step counts that cannot describe a run, before anything is written.

    Raises:
        ValueError: naming the setting, its value and the range it must lie in.
    """
    for key, bound, meaning in _COUNT_SETTINGS:
        value = OmegaConf.select(cfg, key)
        whole = isinstance(value, int) or (isinstance(value, float) and value.is_integer())
        if isinstance(value, bool) or not whole or value < bound:
            at_least = "a positive integer" if bound == 1 else "an integer >= 0"
            raise ValueError(
                f"{key} ({meaning}) must be {at_least}, got {value!r}. "
                f"Pass e.g. {key}={max(bound, 1) * 1000}; the run wrote nothing."
            )


def resolve_resume(cfg: DictConfig) -> Path | None:
    """The checkpoint to resume from, or ``None``; refuses to overwrite or to mix runs.

    Staging folders of interrupted checkpoint writes are removed first (each is
    printed); they are not checkpoints. On resume, the newest checkpoint whose files
    match their checksums is taken: each newer damaged one is named on stderr and set
    aside (:func:`recipe.checkpoints.intact_checkpoint`).
    """
    directory = checkpoint_dir(cfg)
    remove_leftovers(directory)
    if not cfg.resume:
        if has_checkpoints(directory):
            raise FileExistsError(
                f"{directory} already holds checkpoints of an earlier run. Pass resume=true to "
                "continue it, or choose another run_dir=...; nothing was overwritten."
            )
        return None
    try:
        path = intact_checkpoint(directory, set_aside=True)
    except FileNotFoundError as err:
        raise FileNotFoundError(
            f"resume=true, but there is no checkpoint to resume in {directory}. Start the run "
            "without resume=true, or point run_dir=... at the run to continue."
        ) from err
    non_finite = non_finite_tensors(Checkpoint.read_component(path, "loss_module"))
    if non_finite:
        shown = ", ".join(non_finite[:5]) + (", ..." if len(non_finite) > 5 else "")
        raise ValueError(
            f"The checkpoint {path} holds non-finite weights (NaN or infinite values in "
            f"{len(non_finite)} tensors: {shown}): the run had diverged when it was written, and "
            "resuming it would train on NaN. Delete it to resume from the checkpoint before, "
            "or start a new run; nothing was overwritten."
        )
    saved = Checkpoint.read_component(path, "config")
    current = OmegaConf.to_container(cfg, resolve=True)
    saved_resolved = OmegaConf.to_container(OmegaConf.create(saved), resolve=True)
    mismatches = [
        f"{key}: checkpoint has {_select(saved_resolved, key)!r}, this run {_select(current, key)!r}"
        for key in IDENTITY_KEYS
        if _select(saved_resolved, key) != _select(current, key)
    ]
    saved_collector = (
        _select(saved_resolved, "collector.kind"),
        _select(saved_resolved, "collector.workers"),
    )
    if saved_collector != (collector_kind(cfg), num_workers(cfg)):
        mismatches.append(
            f"collector: checkpoint has {saved_collector[0]!r} with {saved_collector[1]} workers, "
            f"this run {collector_kind(cfg)!r} with {num_workers(cfg)}"
        )
    elif collector_kind(cfg) != "single" and _select(saved_resolved, "num_envs") != cfg.num_envs:
        # each worker's saved environments are restored in the worker, which cannot refuse
        mismatches.append(
            f"num_envs: checkpoint has {_select(saved_resolved, 'num_envs')!r} per worker, this "
            f"run {cfg.num_envs!r}"
        )
    _refuse_mismatches(path, mismatches)
    return path


def _refuse_mismatches(path: Path, mismatches: list[str]) -> None:
    if mismatches:
        raise ValueError(
            f"The checkpoint {path} is from another model or environment: "
            + "; ".join(mismatches)
            + ". Resume with the same settings, or choose another run_dir=...; nothing was overwritten."
        )


def _check_model_identity(path: Path, parts: TAWMParts) -> None:
    """Refuse a checkpoint of another model (its ``model`` component: the resolved settings)."""
    saved = Checkpoint.read_component(path, "model")
    _refuse_mismatches(path, identity_mismatches(saved, model_identity(parts.config)))


def _buffer_size(cfg: DictConfig, resume_path: Path | None) -> int:
    """``buffer_size``, or on resume at least the checkpoint's: a buffer grows, never shrinks."""
    size = int(cfg.buffer_size)
    saved = None if resume_path is None else saved_buffer_size(resume_path)
    if saved is not None and saved != size:
        change = f"grows from {saved} to {size}" if saved < size else f"keeps {saved}"
        print(
            f"Resuming: the replay buffer {change} transitions (buffer_size={size}; "
            f"the checkpoint's holds up to {saved}; a buffer never shrinks on resume)."
        )
        size = max(size, saved)
    return size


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
        resume_path = resolve_resume(cfg)
        configure_torch(cfg.threads, cfg.model.preset)
        self.seed = int(cfg.seed)
        seed_everything(self.seed)
        self.run_dir = Path(cfg.run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)

        self.env = make_env(cfg, make_sampler(cfg, self.seed), self.seed)
        self.parts = make_model(cfg, self.env)
        if resume_path is not None:
            _check_model_identity(resume_path, self.parts)
        self.planner, self.loss = self.parts.planner, self.parts.loss
        if cfg.collect_with == "prior":
            self.planner.mpc = False
        elif cfg.collect_with != "planner":
            raise ValueError(
                f"collect_with must be 'planner' or 'prior', got {cfg.collect_with!r}."
            )
        self.env.append_transform(self.planner.make_tensordict_primer())
        optimizer_model, optimizer_actor = self.parts.optimizers(
            lr=float(cfg.optim.lr), encoder_lr_scale=float(cfg.optim.encoder_lr_scale)
        )
        # TdMpc2Trainer builds its stepper with the default target τ: the recipe's is passed.
        self.stepper = _LastMetricsStepper(
            self.loss, optimizer_model, optimizer_actor, target_tau=float(cfg.optim.target_tau)
        )
        self.replay_buffer = make_replay_buffer(cfg, self.parts, _buffer_size(cfg, resume_path))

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
            # episode (the checkpoints a resume continues exactly from)
            "episode_boundary": True,
        }
        self.dt_samplers = DtSamplers(self.env)
        self.episode_start = EpisodeStart(self.dt_samplers)
        # collector=multi or ray: the environments live in the workers (self.env gives the
        # model its specs), and a checkpoint holds each worker's state instead
        self.kind, self.workers = collector_kind(cfg), num_workers(cfg)
        self.worker_states = WorkerStates(self.workers)
        environments = (
            {"dt_samplers": self.dt_samplers, "episode_start": self.episode_start}
            if self.kind == "single"
            else {"workers": self.worker_states}
        )
        self.rng = GlobalRNGState()
        self.checkpoint = Checkpoint(
            loss_module=self.loss,
            optimization_stepper=self.stepper,
            replay_buffer=ExtendableReplayBuffer(self.replay_buffer),
            **environments,
            run_state=self.run_state,
            rng=self.rng,
            config=OmegaConf.to_container(cfg, resolve=False),
            model=model_identity(self.parts.config),
        )
        self.checkpointer = RunCheckpointer(
            self.checkpoint,
            directory=checkpoint_dir(cfg),
            interval=int(cfg.checkpoint.interval),
            keep_last=int(cfg.checkpoint.keep_last),
            exclude=() if cfg.checkpoint.include_replay_buffer else ("replay_buffer",),
            # a checkpoint holds the replay buffer unless checkpoint.include_replay_buffer=false
            optional=("replay_buffer",),
            resume_path=resume_path,
        )
        # every checkpoint is written with the checksums of its files
        self.checkpointer.rotation = VerifiedRotation(
            self.checkpointer.rotation.directory, keep_last=int(cfg.checkpoint.keep_last)
        )
        self.resume_path = resume_path
        # updates keep one per environment step, of every worker's environments
        num_envs = int(self.env.batch_size.numel()) if len(self.env.batch_size) else 1
        self.frames_per_batch = frames_per_batch(cfg, num_envs)
        # Updates wait until the buffer can serve a full batch: after a resume whose
        # checkpoint left the buffer out, it refills first.
        self.min_buffer = self.replay_buffer.batch_size
        self._restored_rng: dict | None = None
        if resume_path is not None:
            if self.kind == "single":
                self.env.reset()  # builds the workers whose samplers are restored
            self.checkpointer.restore()
            self._restored_rng = self.rng.state_dict()
        self.trainer: TdMpc2Trainer | None = None
        self._bar = None
        self._last_return, self._last_dt = math.nan, math.nan
        self._updates_at_start: int | None = None
        self._at_batch_boundary = True
        self._episode_boundary = True
        self._stop_signal: str | None = None
        self._signal_step = 0
        self._last_saved = int(self.run_state["collected_frames"])

    def make_trainer(self) -> TdMpc2Trainer:
        """The collector and TorchRL's ``TdMpc2Trainer`` for the steps still to run.

        The trainer collects, fills the replay buffer, samples it and runs the
        stepper with ``clip_norm=optim.grad_clip``; the recipe's hooks set each
        batch's number of updates (seed phase, burst, ``updates_per_step``), count
        episodes and updates, log, checkpoint and drive the progress bar. Its own
        progress bar, checkpointing, seed pretraining and loss logging are off. Its
        weight-sync hook stays: after each batch it copies the planner's weights onto
        themselves (the collector's policy is the learner's planner), about 2 ms; with
        ``collector=multi`` or ``ray`` it sends them to the workers every
        ``collector.sync_every`` batches (docs/scale-out.md).
        """
        cfg = self.cfg
        collected, total = int(self.run_state["collected_frames"]), int(cfg.total_steps)
        exact = self._restored_rng is not None and bool(self.run_state["episode_boundary"])
        resume_workers = None
        if self.worker_states.restored is not None:  # each worker restores its own, as it starts
            resume_workers = [{**state, "exact": exact} for state in self.worker_states.restored]
        elif exact:
            self.episode_start.apply()  # the collector's first reset starts the saved episodes
        if not exact and self._restored_rng is not None:
            print(
                f"Resuming from {self.resume_path}, written mid-episode (a final checkpoint, or one "
                "written when no episode boundary came in time): the episodes in progress restart, so the run will not be bit-identical "
                "to one run straight through."
            )
        collector = make_collector(
            cfg,
            self.env,
            self.planner,
            frames_per_batch=self.frames_per_batch,
            total_frames=total - collected,
            init_random_frames=max(0, int(cfg.seed_steps) - collected),
            resume=resume_workers,
        )
        self.worker_states.collector = collector
        if self.kind == "single":
            self.dt_samplers.samplers()  # the collector started the workers: note their samplers
        if resume_workers is not None:
            # each worker's collector reset its environments: continue its random streams
            collector.map_fn("load_worker_state", [(state,) for state in resume_workers])
            self.rng.load_state_dict(self._restored_rng)
        elif self._restored_rng is not None:
            # New trajectories continue the saved ids; the collector's construction drew random
            # numbers that the run straight through drew before the checkpoint: restore them.
            num_envs = int(self.env.batch_size.numel()) if len(self.env.batch_size) else 1
            first = int(self.run_state["episodes"]) + (0 if exact else num_envs)
            collector.load_state_dict(
                {"frames": 0, "iter": -1, "traj_pool": {"traj_id": torch.tensor(first)}},
                strict=False,
            )
            self.rng.load_state_dict(self._restored_rng)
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
        if self.kind != "single":
            # the trainer registers its UpdateWeights hook with an interval of one batch
            for hook in post_step_hooks(trainer):
                if isinstance(hook, UpdateWeights):
                    hook.update_weights_interval = int(cfg.collector.sync_every)
        trainer.register_op("batch_process", self._schedule_updates)
        trainer.register_op("pre_steps_log", self._record_episodes)
        trainer.register_op("post_optim", self._count_update)
        trainer.register_op("post_steps", self._save_checkpoint)
        trainer.register_op("post_steps_log", self._log_metrics)
        trainer.register_op("shutdown", self._save_final_checkpoint)
        if cfg.progress:
            trainer.register_op("setup", self._open_progress)
            trainer.register_op("post_steps_log", self._update_progress)
            trainer.register_op("shutdown", self._close_progress)
        self.trainer = trainer
        return trainer

    def run(self) -> dict:
        """Train until ``total_steps`` (or a stop signal); returns a summary of the run."""
        cfg, run_state = self.cfg, self.run_state
        collected = int(run_state["collected_frames"])
        total = int(cfg.total_steps)
        if collected >= total:
            print(f"Run {self.run_dir} already reached {collected} >= total_steps={total} steps.")
            return dict(run_state)
        trainer = self.make_trainer()
        start, start_frames = time.perf_counter(), collected
        # The first SIGINT / SIGTERM stops the run at the next episode boundary, where the
        # final checkpoint resumes exactly; a second one stops it at once.
        with StopOnSignal(on_request=self._on_signal) as stop:
            trainer.train()
        summary = dict(run_state)
        summary["steps_per_second"] = (int(run_state["collected_frames"]) - start_frames) / max(
            time.perf_counter() - start, 1e-9
        )
        summary["stopped_by_signal"] = stop.requested
        return summary

    # The trainer's hooks, in the order the trainer runs them.

    def _schedule_updates(self, batch: TensorDictBase) -> TensorDictBase:
        """``batch_process`` (after the trainer's replay-buffer extend): this batch's updates.

        No updates before ``seed_steps`` or while the buffer cannot serve a full
        batch; then ``updates_per_step`` per collected step, plus ``seed_updates`` once.
        """
        self._at_batch_boundary = False
        cfg, run_state = self.cfg, self.run_state
        n = batch.numel()
        # every environment's last step in the batch ended an episode: the collector reset them
        done = batch.get(("next", "done"))  # [*environments, time, 1], whichever the collector
        self._episode_boundary = bool(done[..., -1, :].all())
        collected = int(run_state["collected_frames"]) + n
        updates = 0
        if collected >= int(cfg.seed_steps) and len(self.replay_buffer) >= self.min_buffer:
            updates = int(cfg.updates_per_step) * n
            if not run_state["seed_burst_done"]:
                updates += int(cfg.seed_updates)
                run_state["seed_burst_done"] = True
        self.trainer.optim_steps_per_batch = updates
        run_state["collected_frames"] = collected
        return batch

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
        self._last_return, self._last_dt = float(episode_reward[-1]), float(dts[-1])
        if self.logger is not None:
            self.logger.log_scalar("train/episode_return", self._last_return, step=step)
            self.logger.log_scalar(
                "train/time_avg_reward", float(episode_reward[-1] / steps[-1]), step=step
            )
            self.logger.log_scalar("train/episode_dt", self._last_dt, step=step)

    def _count_update(self) -> None:
        """``post_optim``: one more update."""
        self.run_state["updates"] += 1

    def _save_checkpoint(self) -> None:
        """``post_steps`` (after the trainer's weight sync): the scheduled checkpoint.

        Written at the first episode boundary at or after ``checkpoint.interval``
        steps since the last one; a stop signal received since is honoured at the
        first episode boundary, with a checkpoint there. Where no boundary comes (with
        several environments, episodes seldom end together), a checkpoint is written
        mid-episode once ``2 * checkpoint.interval`` steps have passed since the last
        one, or ``checkpoint.interval`` steps since a stop signal, and this is said.
        """
        step, interval = int(self.run_state["collected_frames"]), int(self.cfg.checkpoint.interval)
        stopping = self._stop_signal is not None
        if self._episode_boundary:
            self.run_state["episode_boundary"] = True
            self.episode_start.first_traj_id = int(self.run_state["episodes"])
            self._save(step, force=stopping)
        elif step - self._last_saved >= 2 * interval or (
            stopping and step - self._signal_step >= interval
        ):
            self.run_state["episode_boundary"] = False
            self._save(step, force=True)
            print(
                f"Checkpoint at step {step} written mid-episode (no step where every environment "
                "had just ended an episode came in time): a resume from it restarts the "
                "episodes in progress.",
                file=sys.stderr,
            )
        else:
            stopping = False
        if stopping:
            self.trainer.request_stop(f"received {self._stop_signal}")
        self._at_batch_boundary = True

    def _save(self, step: int, force: bool = False) -> None:
        if self.checkpointer.save(step, force=force) is not None:
            self._last_saved = step

    def _on_signal(self, name: str) -> None:
        self._stop_signal = name
        self._signal_step = int(self.run_state["collected_frames"])
        print(
            f"{name}: the run stops at the end of the episode in progress and checkpoints there; "
            f"a second {name} stops it now, and the steps since the last checkpoint are lost.",
            file=sys.stderr,
        )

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

    def _open_progress(self) -> None:
        """``setup``: the progress bar, from the steps already collected."""
        from tqdm.auto import tqdm

        # smoothing=0: the rate, hence the remaining time, is the mean since the clock
        # started, not an average of the last few batches, which jumps
        self._bar = tqdm(
            total=int(self.cfg.total_steps),
            initial=int(self.run_state["collected_frames"]),
            unit="step",
            desc=str(self.cfg.model.name),
            smoothing=0,
        )
        self._updates_at_start = int(self.run_state["updates"])

    def _update_progress(self, batch: TensorDictBase) -> None:
        """``post_steps_log``: advance the bar; show the last episode's return and Δt."""
        bar = self._bar
        bar.update(batch.numel())
        if (
            self._updates_at_start is not None
            and self.run_state["updates"] > self._updates_at_start
        ):
            # The seed phase (random actions, no updates) and the burst of seed updates run
            # at other speeds than learning: the rate, hence the remaining time, counts
            # from the end of the first batch with updates.
            bar.initial = bar.n
            bar.start_t = bar.last_print_t = time.time()  # as tqdm.reset does, keeping n
            self._updates_at_start = None
        bar.set_postfix(ret=f"{self._last_return:.1f}", dt=f"{self._last_dt:.3f}", refresh=False)

    def _close_progress(self) -> None:
        """``shutdown``: close the progress bar."""
        self._bar.close()

    def _save_final_checkpoint(self) -> None:
        """``shutdown`` (before the collector closes the environment): the final checkpoint.

        Written when the loop stopped between two batches at an episode boundary (a
        stop signal) or at ``total_steps`` (mid-episode or not: it holds the trained
        model). An exception raised while a batch was being processed, or a second
        signal mid-episode, leaves the last checkpoint as it is, and says so.
        """
        step = int(self.run_state["collected_frames"])
        finished = step >= int(self.cfg.total_steps)
        if self._at_batch_boundary and (self._episode_boundary or finished):
            self.run_state["episode_boundary"] = self._episode_boundary
            self.episode_start.first_traj_id = int(self.run_state["episodes"])
            self._save(step, force=True)
        elif self._last_saved != step:
            print(
                f"The run stopped at step {step}, mid-episode or mid-batch: no checkpoint was "
                f"written there; a resume continues from the last one (step "
                f"{self._last_saved}), and the steps since are lost.",
                file=sys.stderr,
            )


def train(cfg: DictConfig) -> dict:
    """Build the run described by ``cfg`` and train it; returns a summary."""
    return TrainingRun(cfg).run()
