"""K seeds' training runs in one process: :class:`SeedsRun` (``examples/train.py seeds=[...]``).

Each seed ``s`` is the run ``seed=s`` would be: a :class:`~recipe.training.TrainingRun`
built from the same configuration with ``seed=s`` (its environment, Δt sampler, initial
weights, optimizers, replay buffer, logger and checkpoints in its own ``run_dir``). The
runs advance in lockstep, one collector batch each, and their updates run as one
:class:`~torchrl_tawm.StackedTAWM` update over stacked parameters.

Every random draw of seed ``s`` (its random seed actions, its planner's noise, its replay
samples, the draws inside its loss) comes from its own stream: the process's global
generators are swapped to seed ``s``'s state around each of its steps, and its loss draws
from a generator that continues that state. Seed ``s`` thus draws what its solo run draws,
in the same order; it differs from the solo run only by the rounding of the batched
kernels (docs/batched-seeds.md says what is equal and what is not).

Each seed's checkpoints are the solo run's, in its own ``run_dir`` (its stacked Adam
moments and update count are written into its stepper first); they are written for all
seeds at the same step, every ``checkpoint.interval`` steps (mid-episode: a resume is
exact from any step) and when the run ends. ``resume=true`` resumes every seed from the
newest step all of them reached, and the run goes on as it would have straight through.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.checkpoint import GlobalRNGState, StopOnSignal
from torchrl.envs.utils import set_exploration_type

from torchrl_tawm import StackedPlanner, StackedTAWM
from torchrl_tawm._upstream import collector_carrier

from .checkpoints import checkpoint_dir, checkpoints_in
from .config import collector_kind
from .hooks import LearningRate
from .training import TrainingRun

#: the suffix of a seed's checkpoint set aside on resume because another seed never reached it
AHEAD_SUFFIX = ".ahead"


def seed_configs(cfg: DictConfig) -> list[DictConfig]:
    """The solo run's configuration of each seed of ``cfg.seeds`` (``seed=s``, ``seeds=null``).

    Refuses an empty or repeated list, another collector than ``single`` and a ``run_dir``
    that does not give every seed its own folder (the default's ``${seed}`` does).

    Examples:
        >>> from omegaconf import OmegaConf
        >>> cfg = OmegaConf.create({"seed": 0, "seeds": [3, 4], "run_dir": "runs/x-seed${seed}"})
        >>> [(c.seed, c.run_dir) for c in seed_configs(cfg)]
        [(3, 'runs/x-seed3'), (4, 'runs/x-seed4')]
    """
    seeds = cfg.get("seeds")
    if seeds is None or isinstance(seeds, (str, int)) or len(seeds) == 0:
        raise ValueError(f"seeds must be a non-empty list of integers, got {seeds!r}.")
    if any(isinstance(s, bool) or not isinstance(s, int) for s in seeds):
        raise TypeError(f"seeds must be integers, got {list(seeds)!r}.")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds holds a seed twice: {list(seeds)!r}. Give each seed once.")
    if "collector" in cfg and collector_kind(cfg) != "single":
        raise ValueError(
            f"seeds=[...] runs every seed in this process with the single collector, got "
            f"collector={collector_kind(cfg)!r}. Drop collector=..., or train the seeds one "
            "at a time (seed=...) with that collector."
        )
    configs = []
    for seed in seeds:
        seed_cfg = cfg.copy()
        seed_cfg.seed = int(seed)
        seed_cfg.seeds = None
        configs.append(seed_cfg)
    run_dirs = [str(Path(c.run_dir)) for c in configs]
    if len(set(run_dirs)) != len(run_dirs):
        raise ValueError(
            f"run_dir={cfg.run_dir!r} is the same folder for every seed: put ${{seed}} in it "
            "(the default, runs/${env.name}/${model.name}-seed${seed}, does) so that each "
            "seed's checkpoints and logs stay apart."
        )
    return configs


def _step_of(checkpoint: Path) -> int:
    return int(checkpoint.name.rsplit("-", 1)[1])


def align_checkpoints(configs: list[DictConfig]) -> int | None:
    """Set aside each seed's checkpoints newer than the newest step every seed has; returns it.

    The seeds' checkpoints are written one after the other: a run stopped between two of
    them leaves some seeds a checkpoint ahead. Those are renamed ``<name>.ahead`` (and
    printed), so that every seed resumes from the same step. ``None`` when some seed has
    no checkpoint (its resume then refuses, naming it).
    """
    found = [checkpoints_in(checkpoint_dir(c)) for c in configs]
    if not all(found):
        return None
    common = set.intersection(*({_step_of(p) for p in paths} for paths in found))
    if not common:
        raise FileNotFoundError(
            "The seeds of this run have no checkpoint at a common step ("
            + "; ".join(
                f"seed {c.seed}: {[_step_of(p) for p in paths]}"
                for c, paths in zip(configs, found, strict=True)
            )
            + "): they were not written by one seeds=[...] run. Resume them one at a time."
        )
    step = max(common)
    for paths in found:
        for path in paths:
            if _step_of(path) > step:
                aside = path.with_name(path.name + AHEAD_SUFFIX)
                os.replace(path, aside)
                print(
                    f"{path} is ahead of the other seeds' newest common step {step}; "
                    f"set aside as {aside.name}.",
                    file=sys.stderr,
                )
    return step


class PlannedAction(TensorDictModuleBase):
    """A seed's policy in a seeds run: the action the stacked search planned for this step.

    Its collector calls it as it would call the seed's planner (same keys). When
    :attr:`pending` holds the seed's slice of a :class:`~torchrl_tawm.StackedPlanner`
    output, that is written into the tensordict (and cleared); otherwise the seed's own
    planner plans, as in its solo run. :attr:`planned_alone` counts those calls.
    """

    def __init__(self, planner: TensorDictModuleBase) -> None:
        super().__init__()
        self.planner = planner
        self.in_keys, self.out_keys = list(planner.in_keys), list(planner.out_keys)
        self.pending: TensorDictBase | None = None
        self.planned_alone = 0

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        pending, self.pending = self.pending, None
        if pending is None:
            self.planned_alone += 1
            return self.planner(tensordict)
        for key in self.out_keys:
            tensordict.set(key, pending.get(key))
        return tensordict


class SeedsRun:
    """The runs of ``cfg.seeds``, trained in lockstep with one stacked update per update.

    Args:
        cfg (DictConfig): the recipe's configuration with ``seeds`` set (``seed`` is
            ignored); every other setting is each seed's, as in its solo run.

    Examples:
        >>> from recipe.config import compose_config  # doctest: +SKIP
        >>> cfg = compose_config(["seeds=[0,1]", "model.preset=tiny", "total_steps=300"])
        >>> summaries = SeedsRun(cfg).run()  # runs/pendulum/tawm-euler-seed{0,1}
    """

    def __init__(self, cfg: DictConfig) -> None:
        self.cfg = cfg
        self.configs = seed_configs(cfg)
        self.seeds = [int(c.seed) for c in self.configs]
        if cfg.resume:
            align_checkpoints(self.configs)
        self.runs: list[TrainingRun] = []
        self.streams: list[dict] = []
        rng = GlobalRNGState()
        with self._kept_global_state():
            for seed_cfg in self.configs:
                run = TrainingRun(seed_cfg)  # seeds the global generators with its seed
                self.runs.append(run)
                self.streams.append(rng.state_dict())
        steps = {int(run.run_state["collected_frames"]) for run in self.runs}
        if len(steps) != 1:
            raise RuntimeError(
                f"The seeds resumed at different steps ({self._per_seed('collected_frames')}): "
                "resume=true aligns them first; a checkpoint was changed since."
            )
        updates = {run.stepper.update_count for run in self.runs}
        if len(updates) != 1:
            raise RuntimeError(
                f"The seeds resumed with different update counts "
                f"({[run.stepper.update_count for run in self.runs]}): their checkpoints were "
                "not written by one seeds=[...] run."
            )
        optim = cfg.optim
        self.stack = StackedTAWM(
            [run.parts for run in self.runs],
            generators=[torch.Generator() for _ in self.runs],
            lr=float(optim.lr),
            encoder_lr_scale=float(optim.encoder_lr_scale),
            target_tau=float(optim.target_tau),
            clip_norm=float(optim.grad_clip),
        )
        self.stack.share_weights()  # each seed's planner acts with the stack's weights
        # one search for all seeds where each collector batch is one step (one policy call);
        # else each seed's collector calls its own planner
        self.planner = StackedPlanner.from_stack(self.stack)
        self.stacked_planning = all(run.frames_per_batch == 1 for run in self.runs)
        self.policies = [PlannedAction(run.planner) for run in self.runs]
        self.stack.update_count = updates.pop()
        self._import_optimizer_states()
        self.interval = int(cfg.checkpoint.interval)
        self.last_saved = steps.pop()
        self.stop_signal: str | None = None
        # the bar of the first seed's run: its last episode is the one shown
        self.progress = self.runs[0].progress
        self.progress.name = f"{cfg.model.name} x{len(self.seeds)}"

    def _per_seed(self, key: str) -> dict[int, int]:
        return {s: int(r.run_state[key]) for s, r in zip(self.seeds, self.runs, strict=True)}

    @contextlib.contextmanager
    def _kept_global_state(self) -> Iterator[None]:
        """The process's global generators, as they were before, afterwards."""
        rng = GlobalRNGState()
        saved = rng.state_dict()
        try:
            yield
        finally:
            rng.load_state_dict(saved)

    @contextlib.contextmanager
    def stream(self, index: int) -> Iterator[None]:
        """Seed ``index``'s random stream as the process's global one, for what runs inside."""
        rng = GlobalRNGState()
        rng.load_state_dict(self.streams[index])
        try:
            yield
        finally:
            self.streams[index] = rng.state_dict()

    @contextlib.contextmanager
    def _continued(self, generators: list[torch.Generator]) -> Iterator[None]:
        """``generators[k]`` continues seed ``k``'s stream inside; the stream goes on from it."""
        for generator, stream in zip(generators, self.streams, strict=True):
            generator.set_state(stream["torch_cpu"])
        try:
            yield
        finally:
            for generator, stream in zip(generators, self.streams, strict=True):
                stream["torch_cpu"] = generator.get_state()

    def _named_solo_parameters(
        self, run: TrainingRun
    ) -> Iterator[tuple[torch.optim.Optimizer, torch.optim.Optimizer, torch.nn.Parameter, str]]:
        """Each parameter of the seed's two optimizers: its optimizer, the stack's one of the
        same phase, the parameter and its loss's name."""
        names = {id(p): n for n, p in run.parts.loss.named_parameters()}
        pairs = (
            (run.stepper.optimizer_model, self.stack.optimizer_model),
            (run.stepper.optimizer_actor, self.stack.optimizer_actor),
        )
        for solo, stacked in pairs:
            for group in solo.param_groups:
                for parameter in group["params"]:
                    yield solo, stacked, parameter, names[id(parameter)]

    def _import_optimizer_states(self) -> None:
        """The stack's Adam moments from each seed's stepper (after a resume restored them)."""
        moments: dict[str, tuple[torch.optim.Optimizer, list[dict]]] = {}
        for run in self.runs:
            for solo, optimizer, parameter, name in self._named_solo_parameters(run):
                state = solo.state.get(parameter)
                if state:
                    moments.setdefault(name, (optimizer, []))[1].append(state)
        for name, (optimizer, states) in moments.items():
            if len(states) != len(self.runs):
                raise RuntimeError(
                    f"Only {len(states)} of {len(self.runs)} seeds have an optimizer state for "
                    f"{name}: their checkpoints were not written by one seeds=[...] run."
                )
            optimizer.state[self.stack.params[name]] = {
                key: value.clone() if value.ndim == 0 else torch.stack([s[key] for s in states])
                for key, value in states[0].items()
            }

    def _export_optimizer_states(self) -> None:
        """Each seed's Adam moments and update count into its stepper (for its checkpoint)."""
        for index, run in enumerate(self.runs):
            for solo, optimizer, parameter, name in self._named_solo_parameters(run):
                state = optimizer.state.get(self.stack.params[name])
                if state:
                    solo.state[parameter] = {
                        key: value.clone() if value.ndim == 0 else value[index].clone()
                        for key, value in state.items()
                    }
            saved = run.stepper.state_dict()
            saved["update_count"] = self.stack.update_count
            run.stepper.load_state_dict(saved)

    def save(self, step: int) -> None:
        """Every seed's checkpoint at ``step`` (its weights, optimizers, episodes, stream)."""
        self._export_optimizer_states()
        for index, run in enumerate(self.runs):
            with self.stream(index):  # the checkpoint's rng is the seed's own stream
                run.checkpointer.save(step, force=True)
        self.last_saved = step

    def _on_signal(self, name: str) -> None:
        self.stop_signal = name
        print(
            f"{name}: the run stops after the batch in progress and checkpoints every seed "
            f"there; a second {name} stops it now, and the steps since the last checkpoint "
            "are lost.",
            file=sys.stderr,
        )

    def _plan(self, collectors: list) -> None:
        """The next action of every seed, in one stacked search, for its collector to take.

        Each seed's search draws from its own stream, as its planner would in its solo run;
        nothing is planned in the seed phase, where the collectors act at random.
        """
        if int(self.runs[0].run_state["collected_frames"]) < int(self.cfg.seed_steps):
            return
        keys = self.planner.in_keys
        td = torch.stack([collector_carrier(c).select(*keys, strict=False) for c in collectors])
        with self._continued(self.planner.generators):
            with set_exploration_type(collectors[0].exploration_type):
                planned = self.planner(td)
        for index, policy in enumerate(self.policies):
            policy.pending = planned[index]

    def _collect(self, iterators: list[Iterator[TensorDictBase]]) -> list[TensorDictBase]:
        """One collector batch of every seed, into its buffer; ends the steps it counts."""
        batches = []
        for index, (run, iterator) in enumerate(zip(self.runs, iterators, strict=True)):
            with self.stream(index):
                batch = next(iterator)
                mask = batch.get(("collector", "mask"), default=None)
                run.replay_buffer.extend(batch[mask] if mask is not None else batch.reshape(-1))
            done = batch.get(("next", "done"))
            run.run_state["episode_boundary"] = bool(done[..., -1, :].all())
            batches.append(batch)
        return batches

    def _update(self, count: int, batches: list[TensorDictBase]) -> None:
        """``count`` stacked updates, each on every seed's own replay sample."""
        stack, metrics = self.stack, None
        for _ in range(count):
            samples = []
            for index, run in enumerate(self.runs):
                with self.stream(index):
                    samples.append(run.replay_buffer.sample())
            with self._continued(stack.generators):
                metrics = stack.update(torch.stack(samples))
        if metrics is not None:
            for index, run in enumerate(self.runs):
                run.run_state["updates"] += count
                run.stepper.last_metrics = metrics[index]

    def run(self) -> list[dict]:
        """Train every seed to ``total_steps`` (or a stop signal); returns each seed's summary."""
        cfg, runs = self.cfg, self.runs
        collected, total = int(runs[0].run_state["collected_frames"]), int(cfg.total_steps)
        if collected >= total:
            print(f"Seeds {self.seeds} already reached {collected} >= total_steps={total} steps.")
            return [{**run.run_state, "run_dir": str(run.run_dir)} for run in runs]
        collectors = []
        for index, run in enumerate(runs):
            with self.stream(index):
                collectors.append(run.make_collector(self.policies[index]))
        iterators = [iter(collector) for collector in collectors]
        if cfg.progress:
            self.progress.open()
        start, step = time.perf_counter(), collected
        learning = LearningRate()
        try:
            with StopOnSignal(on_request=self._on_signal):
                while step < total and self.stop_signal is None:
                    if self.stacked_planning:
                        self._plan(collectors)
                    batches = self._collect(iterators)
                    counts = {
                        run.updates_due(batch) for run, batch in zip(runs, batches, strict=True)
                    }
                    if len(counts) != 1:  # the seeds' buffers hold equally many transitions
                        raise RuntimeError(f"The seeds call for different updates: {counts}.")
                    self._update(counts.pop(), batches)
                    step = int(runs[0].run_state["collected_frames"])
                    for run, batch in zip(runs, batches, strict=True):
                        run._record_episodes(batch)
                        run._log_metrics(batch)
                    if cfg.progress:
                        self.progress.update(batches[0])
                    learning.observe(runs[0].run_state)
                    if step - self.last_saved >= self.interval or step >= total:
                        self.save(step)
                if self.stop_signal is not None and self.last_saved != step:
                    self.save(step)
        finally:
            if cfg.progress:
                self.progress.close()
            for collector in collectors:
                collector.shutdown()
        elapsed = max(time.perf_counter() - start, 1e-9)
        summaries = []
        for run in runs:
            summary = dict(run.run_state)
            summary["steps_per_second"] = (
                int(run.run_state["collected_frames"]) - collected
            ) / elapsed
            # each seed's rate (the steps every seed took per second of the run)
            summary["learning_steps_per_second"] = learning.rate(run.run_state)
            summary["stopped_by_signal"] = self.stop_signal is not None
            summary["run_dir"] = str(run.run_dir)
            summaries.append(summary)
        return summaries


def train_seeds(cfg: DictConfig) -> list[dict]:
    """Build the runs of ``cfg.seeds`` and train them together; returns each seed's summary."""
    return SeedsRun(cfg).run()
