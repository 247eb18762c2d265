"""Train TAWM (or the fixed-Δt TD-MPC2 baseline) with TorchRL primitives.

    python examples/train.py                                  # TAWM-Euler on Pendulum, Δt ~ logU[0.01, 0.2]
    python examples/train.py model=baseline                   # TorchRL's TD-MPC2 at Δt = 0.05 s
    python examples/train.py model.integrator=rk4 seed=1
    python examples/train.py resume=true                      # continue run_dir's last checkpoint

The environment carries ``VariableDtTransform`` (Δt drawn per episode), TorchRL's
``Collector`` gathers one decision per environment and step, a
``TensorDictReplayBuffer`` with a ``SliceSampler`` serves sub-trajectories of
``horizon`` transitions, and ``TdMpc2OptimizationStepper`` runs TD-MPC2's update
(model and Q, then the policy prior, then the target Qs) on ``TAWMLoss``. The
first ``seed_steps`` decisions are random; ``seed_updates`` updates follow in one
burst, then one update per step. Checkpoints (weights, optimizers, value scale,
step counters, random states, optionally the replay buffer) are written
atomically every ``checkpoint.interval`` steps and when the run stops, also on
Ctrl-C.
"""

from __future__ import annotations

import math
import random
import sys
import time
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.checkpoint import (
    Checkpoint,
    GlobalRNGState,
    RunCheckpointer,
    StopOnSignal,
    resolve_checkpoint_path,
)
from torchrl.collectors import Collector
from torchrl.envs import EnvBase, SerialEnv, TransformedEnv
from torchrl.record.loggers import get_logger

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recipe.envs import make_env, make_sampler  # noqa: E402
from recipe.models import (  # noqa: E402
    ClipSettings,
    checkpoint_dir,
    make_model,
    make_optimization_stepper,
    make_replay_buffer,
)
from recipe.runtime import configure_torch  # noqa: E402

from torchrl_tawm import VariableDtTransform  # noqa: E402

#: Config entries that must match between a checkpoint and the run that resumes it.
IDENTITY_KEYS = (
    "env.kind",
    "env.name",
    "model.time_aware",
    "model.integrator",
    "model.preset",
    "model.dt_encoding",
    "model.simnorm",
    "model.overrides",
)


class DtSamplers:
    """The Δt samplers of an environment's workers, checkpointed together."""

    def __init__(self, env: EnvBase) -> None:
        self.env = env

    def samplers(self) -> list:
        found = []

        def walk(env):
            if isinstance(env, TransformedEnv):
                transforms = getattr(env.transform, "transforms", [env.transform])
                for t in transforms:
                    if isinstance(t, VariableDtTransform):
                        found.append(t.sampler)
                walk(env.base_env)
            elif isinstance(env, SerialEnv):
                for worker in getattr(env, "_envs", []):
                    walk(worker)

        walk(self.env)
        return found

    def state_dict(self) -> dict:
        return {str(i): s.state_dict() for i, s in enumerate(self.samplers())}

    def load_state_dict(self, state: dict) -> None:
        samplers = self.samplers()
        if len(samplers) != len(state):
            raise ValueError(f"checkpoint has {len(state)} Δt samplers, this run {len(samplers)}.")
        for i, sampler in enumerate(samplers):
            sampler.load_state_dict(state[str(i)])


def _select(cfg: dict, dotted: str):
    for part in dotted.split("."):
        if not isinstance(cfg, dict) or part not in cfg:
            return None
        cfg = cfg[part]
    return cfg


def resolve_resume(cfg: DictConfig) -> Path | None:
    """The checkpoint to resume from, or ``None``; refuses to overwrite or to mix runs."""
    directory = checkpoint_dir(cfg)
    has_checkpoints = directory.is_dir() and any(directory.iterdir())
    if not cfg.resume:
        if has_checkpoints:
            raise FileExistsError(
                f"{directory} already holds checkpoints of an earlier run. Pass resume=true to "
                "continue it, or choose another run_dir=...; nothing was overwritten."
            )
        return None
    try:
        path = resolve_checkpoint_path(directory)
    except FileNotFoundError as err:
        raise FileNotFoundError(
            f"resume=true, but there is no checkpoint to resume in {directory}. Start the run "
            "without resume=true, or point run_dir=... at the run to continue."
        ) from err
    saved = Checkpoint.read_component(path, "config")
    current = OmegaConf.to_container(cfg, resolve=True)
    saved_resolved = OmegaConf.to_container(OmegaConf.create(saved), resolve=True)
    mismatches = [
        f"{key}: checkpoint has {_select(saved_resolved, key)!r}, this run {_select(current, key)!r}"
        for key in IDENTITY_KEYS
        if _select(saved_resolved, key) != _select(current, key)
    ]
    if mismatches:
        raise ValueError(
            f"The checkpoint {path} is from another model or environment: "
            + "; ".join(mismatches)
            + ". Resume with the same settings, or choose another run_dir=...; nothing was overwritten."
        )
    return path


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


class TrainingRun:
    """Everything a training run holds, built from ``cfg``; :meth:`run` trains it.

    Building does not train: ``TrainingRun(cfg)`` makes the environment, the model
    set, the optimizers, the replay buffer, the logger and the checkpointer, and
    restores the last checkpoint when ``cfg.resume`` is true.
    """

    def __init__(self, cfg: DictConfig) -> None:
        self.cfg = cfg
        resume_path = resolve_resume(cfg)
        configure_torch(cfg.threads, cfg.model.preset)
        self.seed = int(cfg.seed)
        seed_everything(self.seed)
        self.run_dir = Path(cfg.run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)

        self.env = make_env(cfg, make_sampler(cfg, self.seed), self.seed)
        self.parts = make_model(cfg, self.env)
        self.planner, self.loss = self.parts.planner, self.parts.loss
        if cfg.collect_with == "prior":
            self.planner.mpc = False
        elif cfg.collect_with != "planner":
            raise ValueError(
                f"collect_with must be 'planner' or 'prior', got {cfg.collect_with!r}."
            )
        self.env.append_transform(self.planner.make_tensordict_primer())
        self.stepper = make_optimization_stepper(cfg, self.parts)
        self.clip = ClipSettings(self.loss, float(cfg.optim.grad_clip))
        self.replay_buffer = make_replay_buffer(cfg, self.parts)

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
        }
        self.checkpoint = Checkpoint(
            loss_module=self.loss,
            optimization_stepper=self.stepper,
            replay_buffer=self.replay_buffer,
            dt_samplers=DtSamplers(self.env),
            run_state=self.run_state,
            rng=GlobalRNGState(),
            config=OmegaConf.to_container(cfg, resolve=False),
        )
        self.checkpointer = RunCheckpointer(
            self.checkpoint,
            directory=checkpoint_dir(cfg),
            interval=int(cfg.checkpoint.interval),
            keep_last=int(cfg.checkpoint.keep_last),
            exclude=() if cfg.checkpoint.include_replay_buffer else ("replay_buffer",),
            resume_path=resume_path,
        )
        self.resume_path = resume_path
        # With several environments, each collector batch holds collect_chunk steps of each,
        # stored env by env: the SliceSampler finds trajectories as contiguous runs, which
        # one step per batch would interleave. Updates keep one per environment step.
        num_envs = int(self.env.batch_size.numel()) if len(self.env.batch_size) else 1
        self.frames_per_batch = num_envs if num_envs == 1 else num_envs * int(cfg.collect_chunk)
        # Updates wait until the buffer can serve a full batch: after a resume whose
        # checkpoint left the buffer out, it refills first.
        self.min_buffer = self.replay_buffer.batch_size
        if resume_path is not None:
            self.env.reset()  # builds the workers whose samplers are restored
            self.checkpointer.restore()

    def run(self) -> dict:
        """Train until ``total_steps`` (or a stop signal); returns a summary of the run."""
        cfg, run_state = self.cfg, self.run_state
        collected = int(run_state["collected_frames"])
        total = int(cfg.total_steps)
        if collected >= total:
            print(f"Run {self.run_dir} already reached {collected} >= total_steps={total} steps.")
            return dict(run_state)
        collector = Collector(
            self.env,
            self.planner,
            frames_per_batch=self.frames_per_batch,
            total_frames=total - collected,
            init_random_frames=max(0, int(cfg.seed_steps) - collected),
            # the planner's modules are the learner's: there are no weights to copy
            trust_policy=True,
        )
        bar = None
        if cfg.progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=total, initial=collected, unit="step", desc=str(cfg.model.name))
        last_return, last_dt, metrics = math.nan, math.nan, None
        start, start_frames = time.perf_counter(), collected
        stop = StopOnSignal()
        with stop:
            for batch in collector:
                self.replay_buffer.extend(batch.reshape(-1))
                n = batch.numel()
                collected += n
                updates = 0
                if collected >= int(cfg.seed_steps) and len(self.replay_buffer) >= self.min_buffer:
                    updates = int(cfg.updates_per_step) * n
                    if not run_state["seed_burst_done"]:
                        updates += int(cfg.seed_updates)
                        run_state["seed_burst_done"] = True
                for _ in range(updates):
                    metrics = self.stepper.step(self.clip, self.replay_buffer.sample())
                run_state["updates"] += updates
                run_state["collected_frames"] = collected
                last_return, last_dt = self._log_episodes(batch, collected, last_return, last_dt)
                if (
                    self.logger is not None
                    and metrics is not None
                    and collected % int(cfg.log_interval) < n
                ):
                    for key, value in metrics.items():
                        self.logger.log_scalar(f"train/{key}", float(value), step=collected)
                if bar is not None:
                    rate = (collected - start_frames) / max(time.perf_counter() - start, 1e-9)
                    bar.update(n)
                    bar.set_postfix(
                        steps_per_s=f"{rate:.1f}",
                        ret=f"{last_return:.1f}",
                        dt=f"{last_dt:.3f}",
                        refresh=False,
                    )
                self.checkpointer.save(collected)
                if stop.requested:
                    break
        self.checkpointer.save(collected, force=True)
        collector.shutdown()
        if bar is not None:
            bar.close()
        summary = dict(run_state)
        summary["steps_per_second"] = (collected - start_frames) / max(
            time.perf_counter() - start, 1e-9
        )
        summary["stopped_by_signal"] = stop.requested
        return summary

    def _log_episodes(self, batch, step: int, last_return: float, last_dt: float):
        done = batch.get(("next", "done")).reshape(-1)
        if not done.any():
            return last_return, last_dt
        episode_reward = batch.get(("next", "episode_reward")).reshape(-1)[done]
        steps = batch.get(("next", "step_count")).reshape(-1)[done]
        dts = batch.get("dt").reshape(-1)[done]
        self.run_state["episodes"] += int(done.sum())
        last_return, last_dt = float(episode_reward[-1]), float(dts[-1])
        if self.logger is not None:
            self.logger.log_scalar("train/episode_return", last_return, step=step)
            self.logger.log_scalar(
                "train/time_avg_reward", float(episode_reward[-1] / steps[-1]), step=step
            )
            self.logger.log_scalar("train/episode_dt", last_dt, step=step)
        return last_return, last_dt


def train(cfg: DictConfig) -> dict:
    """Build the run described by ``cfg`` and train it; returns a summary."""
    return TrainingRun(cfg).run()


@hydra.main(config_path="config", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    summary = train(cfg)
    print(f"Finished {cfg.model.name} in {cfg.run_dir}: {summary}")


if __name__ == "__main__":
    main()
