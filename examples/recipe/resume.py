"""Exact resume: what a checkpoint keeps of the collector's environments, at any step.

A run killed and resumed reaches the weights of the run straight through (docs/reliability.md)
because a checkpoint holds, besides the model, optimizers, replay buffer and random states,
the episodes in progress of every environment (:func:`collector_state`):

- each ``VariableDtTransform``'s extra state: its Δt sampler, the Δt in force, the episode
  clocks, the jitter's and latency's generators and draws;
- each simulator's state (:func:`simulator_state`), as its simulator family saves it
  (:meth:`torchrl_tawm.SimulatorFamily.simulator_state`): Gymnasium environments (classic
  control, MuJoCo, Meta-World) by their attributes and MuJoCo's integration state, DeepMind
  Control and the PDE environments by their own ``simulator_state``;
- the collector's carrier (the observation, step count, return and planner state the next
  step starts from) and its trajectory counter; a worker's global random state.

The single collector is one worker, in the training process; ``multi`` and ``ray`` workers
answer through :class:`~recipe.collectors.WorkerCollector`. A simulator whose family cannot
save it (or that no registered family recognises) leaves its entry ``None``; a resume then
restarts the episodes in progress and says so.

Whether a run resumes, and from which checkpoint, is :func:`resolve_resume`: it refuses to
overwrite a run or to mix runs (another environment, seed, collector or model:
:data:`IDENTITY_KEYS`, :func:`check_model_identity`).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDict
from torchrl.checkpoint import Checkpoint, GlobalRNGState
from torchrl.envs import EnvBase, SerialEnv, TransformedEnv

from torchrl_tawm import TAWMParts, VariableDtTransform
from torchrl_tawm._upstream import collector_carrier, serial_workers, trajectory_pool
from torchrl_tawm.simulators import family_of

from .checkpoints import (
    checkpoint_dir,
    has_checkpoints,
    identity_mismatches,
    intact_checkpoint,
    model_identity,
    non_finite_tensors,
    remove_leftovers,
    saved_buffer_size,
)
from .config import collector_kind, num_workers


def simulator_state(env: EnvBase) -> dict | None:
    """The state of the simulator under ``env`` (the environment ``VariableDtTransform`` wraps).

    What its family saves (:meth:`torchrl_tawm.SimulatorFamily.simulator_state`); ``None`` where
    the family cannot save it or no family recognises ``env``: a resume then restarts the
    episode in progress.
    """
    if isinstance(env, TransformedEnv):  # e.g. ActionScaling between the simulator and Δt
        return simulator_state(env.base_env)
    family = family_of(env, None)
    return None if family is None else family.simulator_state(env)


def load_simulator_state(env: EnvBase, state: dict) -> None:
    """Restore what :func:`simulator_state` returned into an environment built the same way."""
    if isinstance(env, TransformedEnv):
        return load_simulator_state(env.base_env, state)
    family_of(env).load_simulator_state(env, state)


def dt_transforms(env: EnvBase) -> list[VariableDtTransform]:
    """The ``VariableDtTransform`` of each environment in ``env`` (a ``SerialEnv``'s workers in order)."""
    found = []
    if isinstance(env, TransformedEnv):
        transforms = getattr(env.transform, "transforms", [env.transform])
        found += [t for t in transforms if isinstance(t, VariableDtTransform)]
        found += dt_transforms(env.base_env)
    elif isinstance(env, SerialEnv) and not env.is_closed:
        for worker in serial_workers(env):
            found += dt_transforms(worker)
    return found


def collector_state(collector, *, rng: bool) -> dict[str, Any]:
    """A collector's episodes in progress (see the module's docstring); ``rng``: with the global random state."""
    transforms = dt_transforms(collector.env)
    carrier = collector_carrier(collector)
    state = {
        "transforms": [t.get_extra_state() for t in transforms],
        "simulators": [simulator_state(t.parent.base_env) for t in transforms],
        # a checkpoint stores mappings: the carrier goes as one, with its batch size
        "carrier": {"data": carrier.to_dict(), "batch_size": list(carrier.batch_size)},
        "traj_pool": trajectory_pool(collector).state_dict(),
    }
    if rng:
        state["rng"] = GlobalRNGState().state_dict()
    return state


def load_collector_state(collector, state: dict[str, Any]) -> bool:
    """Continue ``collector`` (just built: its environments reset) from :func:`collector_state`.

    Returns whether the episodes in progress continue (every simulator's state was saved);
    otherwise the Δt samplers continue their streams and the episodes start anew.
    """
    transforms = dt_transforms(collector.env)
    if len(transforms) != len(state["transforms"]):
        raise ValueError(
            f"The checkpoint holds {len(state['transforms'])} environments, this run has "
            f"{len(transforms)}: resume with the same num_envs and collector."
        )
    exact = all(s is not None for s in state["simulators"])
    for transform, saved, simulator in zip(
        transforms, state["transforms"], state["simulators"], strict=True
    ):
        if not exact:
            saved = {k: v for k, v in saved.items() if k != "episode"}
        transform.set_extra_state(saved)
        if exact:
            load_simulator_state(transform.parent.base_env, simulator)
    if exact:
        trajectory_pool(collector).load_state_dict(state["traj_pool"])
        current = collector_carrier(collector)
        saved = state["carrier"]
        carrier = TensorDict(
            copy.deepcopy(saved["data"]), batch_size=saved["batch_size"], device=current.device
        )
        collector_carrier(collector, carrier)
    else:  # new episodes, under new trajectory ids that continue the saved counter
        collector.load_state_dict(
            {"frames": 0, "iter": -1, "traj_pool": state["traj_pool"]}, strict=False
        )
    if "rng" in state:
        GlobalRNGState().load_state_dict(state["rng"])
    return exact


class CollectorStates:
    """Every collector worker's :func:`collector_state`, as one checkpoint component.

    :attr:`collector` is set once the collector is built; the single collector is worker
    ``"0"``, in this process (its global random state is the checkpoint's ``rng``), the
    workers of ``multi`` and ``ray`` answer through ``map_fn``. On resume :attr:`restored`
    holds the saved states until :meth:`apply` loads them into the new collector.
    """

    def __init__(self, workers: int, in_process: bool) -> None:
        self.workers = workers
        self.in_process = in_process
        self.collector = None
        self.restored: list[dict[str, Any]] | None = None
        self._saved: dict[str, Any] | None = None

    def state_dict(self) -> dict[str, Any]:
        # once the collector is shut down (the run is over) its environments are gone and
        # have not moved since the final checkpoint: a later one saves what that one did
        if self._saved is None or not getattr(self.collector, "closed", False):
            if self.in_process:
                states = [collector_state(self.collector, rng=False)]
            else:
                states = self.collector.map_fn("worker_state")
            self._saved = {str(i): state for i, state in enumerate(states)}
        return self._saved

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if len(state) != self.workers:
            raise ValueError(
                f"The checkpoint holds the state of {len(state)} collector workers, this run has "
                f"{self.workers}: resume with collector.workers={len(state)}."
            )
        self.restored = [state[str(i)] for i in range(self.workers)]

    def apply(self) -> bool:
        """Load the restored states into :attr:`collector`; whether the episodes continue."""
        if self.in_process:
            return load_collector_state(self.collector, self.restored[0])
        return all(self.collector.map_fn("load_worker_state", [(s,) for s in self.restored]))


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
    elif _select(saved_resolved, "num_envs") != cfg.num_envs:
        # the saved episodes in progress are those of num_envs environments per worker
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


def check_model_identity(path: Path, parts: TAWMParts) -> None:
    """Refuse a checkpoint of another model (its ``model`` component: the resolved settings)."""
    saved = Checkpoint.read_component(path, "model")
    _refuse_mismatches(path, identity_mismatches(saved, model_identity(parts.config)))


def buffer_size(cfg: DictConfig, resume_path: Path | None) -> int:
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
