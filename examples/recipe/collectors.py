"""The recipe's collectors (the ``collector`` config group), and the per-environment state a checkpoint keeps.

- ``single``: TorchRL's ``Collector`` in the training process over ``num_envs``
  environments (the default);
- ``multi``: TorchRL's ``MultiSyncCollector``, ``collector.workers`` processes;
- ``ray``: TorchRL's ``RayCollector`` (``sync=True``), ``collector.workers`` Ray actors, on
  a local Ray started for the run or the cluster at ``collector.ray_address``.

With ``multi`` and ``ray`` each worker is a :class:`WorkerCollector` over ``num_envs``
environments of its own, built in the worker by :func:`make_worker_env`: worker ``i``'s
environment ``j`` is seeded ``seed + i * num_envs + j`` (the seeds one ``SerialEnv`` of
``workers * num_envs`` environments would get), with a Δt sampler of that seed, and the
worker's global generators (planner noise, random actions) are seeded ``seed + i * num_envs``.
Both collectors are synchronous: the workers are idle while the learner updates, so the
weights they act with, and what they hold at a checkpoint, are well defined. A checkpoint
holds every worker's episodes in progress, random state and trajectory counter
(:mod:`recipe.resume`); docs/scale-out.md says what a resume promises.
"""

from __future__ import annotations

import functools
import signal
import threading
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import EnvBase, Transform
from torchrl.weight_update import SharedMemWeightSyncScheme

from torchrl_tawm._upstream import extend_ray_store_timeout, ray_worker_priority

from .config import collector_kind, num_workers
from .envs import make_env, make_sampler
from .resume import collector_state, load_collector_state
from .runtime import configure_torch, seed_everything

# A worker's first batch can outlast the 60 s that Ray weight sync waits for its store; this
# module is imported by the driver and by every Ray worker (it defines their collector).
extend_ray_store_timeout(900)

#: the kinds of the ``collector`` config group
COLLECTOR_KINDS = ("single", "multi", "ray")
#: how a user installs what ``collector=ray`` needs
RAY_INSTALL = 'pip install "torchrl_tawm[ray]"'


def check_collector(cfg: DictConfig) -> None:
    """Refuse a ``collector`` group that cannot run, before anything is written.

    Raises:
        ValueError: an unknown kind, or a worker count or ``sync_every`` below 1.
        ImportError: ``collector=ray`` without Ray installed; the message names the extra.
    """
    kind = collector_kind(cfg)
    if kind not in COLLECTOR_KINDS:
        raise ValueError(
            f"collector.kind must be one of {list(COLLECTOR_KINDS)}, got {kind!r}. Pass "
            "collector=single, collector=multi or collector=ray; the run wrote nothing."
        )
    if kind == "single":
        return
    for key in ("workers", "sync_every"):
        value = cfg.collector.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(
                f"collector.{key} must be a positive integer, got {value!r}. Pass e.g. "
                f"collector.{key}=2; the run wrote nothing."
            )
    if kind == "ray":
        try:
            import ray  # noqa: F401
        except ImportError as err:
            raise ImportError(
                f"collector=ray needs Ray, which is not installed ({err}). Install the ray extra: "
                f"{RAY_INSTALL}, or pass collector=multi for worker processes on this machine; "
                "the run wrote nothing."
            ) from err


def frames_per_batch(cfg: DictConfig, num_envs: int) -> int:
    """Steps per collector batch, of all workers: ``collect_chunk`` of each environment.

    One step for the ``single`` collector's one environment; otherwise each batch holds
    ``collect_chunk`` steps of each environment, stored environment by environment, because
    the replay buffer's ``SliceSampler`` finds trajectories as contiguous runs, which one
    step per batch would interleave (and a worker's batch is one message to the learner).

    Examples:
        >>> from omegaconf import OmegaConf
        >>> cfg = OmegaConf.create({"collect_chunk": 16, "collector": {"kind": "multi", "workers": 2}})
        >>> frames_per_batch(cfg, num_envs=1), frames_per_batch(cfg, num_envs=3)
        (32, 96)
    """
    if num_envs == 1 and collector_kind(cfg) == "single":
        return 1
    return num_workers(cfg) * num_envs * int(cfg.collect_chunk)


def worker_seed(seed: int, index: int, num_envs: int) -> int:
    """The seed of worker ``index``'s first environment: ``seed + index * num_envs``.

    Examples:
        >>> [worker_seed(0, i, 2) for i in range(3)]
        [0, 2, 4]
    """
    return seed + index * num_envs


def make_worker_env(cfg: DictConfig, index: int, primer: Transform) -> EnvBase:
    """Worker ``index``'s environments, built in the worker (its ``create_env_fn``).

    Seeds the worker's generators and environments (:func:`worker_seed`), appends the
    planner's primer, and leaves SIGINT to the training process. On resume the training
    process then loads the worker's saved episodes (:meth:`WorkerCollector.load_worker_state`).
    """
    if threading.current_thread() is threading.main_thread():
        # Ctrl-C reaches the whole process group: the training process stops the run at the
        # next episode boundary (and closes its workers), so the workers must not stop first
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    configure_torch(cfg.threads, cfg.model.preset)
    seed = worker_seed(int(cfg.seed), index, int(cfg.num_envs))
    seed_everything(seed)
    env = make_env(cfg, make_sampler(cfg, seed), seed)
    env.append_transform(primer.clone())
    return env


class WorkerCollector(Collector):
    """TorchRL's ``Collector`` as a worker of a ``MultiSyncCollector`` or ``RayCollector``.

    It adds the two calls the training process makes through the collector's ``map_fn``
    between batches, while the worker is idle: :meth:`worker_state` (for a checkpoint)
    and :meth:`load_worker_state` (on resume, once the worker is built).
    """

    def __repr__(self) -> str:  # Ray prefixes each line a worker logs with it: keep it short
        return f"{type(self).__name__}(worker={getattr(self, 'worker_idx', None)})"

    def worker_state(self) -> dict[str, Any]:
        """This worker's episodes in progress, global random state and trajectory counter."""
        return collector_state(self, rng=True)

    def load_worker_state(self, state: dict[str, Any]) -> bool:
        """Continue from :meth:`worker_state` (just built); whether the episodes continue."""
        return load_collector_state(self, state)


class WorkerTrajIds:
    """Collector ``postproc``: trajectory ids unique across workers (worker ``w``'s ``k`` is ``k * W + w``).

    Each ``RayCollector`` worker counts its own trajectories from 0, and after a resume
    each ``MultiSyncCollector`` worker sets their shared counter: without this, two
    workers' trajectories side by side in a batch could carry one id, which the replay
    buffer's ``SliceSampler`` would read as one trajectory.

    Examples:
        >>> from tensordict import TensorDict
        >>> batch = TensorDict({("collector", "traj_ids"): torch.tensor([[0, 0], [0, 1]])}, [2, 2])
        >>> WorkerTrajIds(2)(batch)["collector", "traj_ids"].tolist()
        [[0, 0], [1, 3]]
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers

    def __call__(self, batch: TensorDictBase) -> TensorDictBase:
        key = ("collector", "traj_ids")
        ids = batch.get(key)
        worker = torch.arange(self.workers, device=ids.device).view(-1, *[1] * (ids.ndim - 1))
        batch.set(key, ids * self.workers + worker)
        return batch


def ray_runtime_env() -> dict[str, Any]:
    """Ray's ``runtime_env`` of a run: its workers import the recipe and the package the driver has.

    A run that starts Ray itself (or connects to ``collector.ray_address``) passes it to
    ``ray.init``; a program that starts a local Ray before building the collector passes
    :func:`local_ray_options`, which holds it.
    """
    import torchrl_tawm

    return {"py_modules": [str(Path(__file__).parent), str(Path(torchrl_tawm.__file__).parent)]}


def local_ray_options() -> dict[str, Any]:
    """``ray.init``'s keywords for a local Ray that runs the recipe's workers.

    The run's :func:`ray_runtime_env`, no dashboard, and the workers at the priority of the
    process that starts Ray (by default Ray lowers theirs, and the learner waits on them). A
    program that starts a local Ray itself before building the collector passes
    ``ray.init(num_cpus=..., **local_ray_options())``.
    """
    return {"include_dashboard": False, "runtime_env": ray_runtime_env(), **ray_worker_priority()}


def make_collector(
    cfg: DictConfig,
    env: EnvBase,
    planner,
    *,
    frames_per_batch: int,
    total_frames: int,
    init_random_frames: int,
):
    """The collector of ``cfg.collector`` (see the module's docstring).

    ``env`` is the training environment of the ``single`` collector; ``multi`` and ``ray``
    build each worker's own (:func:`make_worker_env`). ``frames_per_batch`` counts the steps
    of all workers. The trainer stops the run at ``total_frames``: the ``single`` and
    ``multi`` collectors are given no end of their own, because on reaching it they close
    their environments, whose episodes in progress the final checkpoint must still read.
    """
    kind = collector_kind(cfg)
    common = dict(
        frames_per_batch=frames_per_batch,
        total_frames=total_frames if kind == "ray" else -1,
        init_random_frames=init_random_frames,
        # the planner's modules are the learner's: the workers get copies with its weights
        trust_policy=True,
    )
    if kind == "single":
        return Collector(env, planner, **common)
    workers = num_workers(cfg)
    primer = planner.make_tensordict_primer()
    create_env_fn = [functools.partial(make_worker_env, cfg, i, primer) for i in range(workers)]
    if kind == "multi":
        return MultiSyncCollector(
            create_env_fn,
            planner,
            collector_class=WorkerCollector,
            # each worker acts with a private copy of the weights, replaced when they are sent
            # (TorchRL's default, atomic=False, lets the workers read the learner's in place)
            weight_sync_schemes={"policy": SharedMemWeightSyncScheme(atomic=True)},
            postproc=WorkerTrajIds(workers),
            cat_results="stack",
            **common,
        )
    from torchrl.collectors.distributed import RayCollector

    ray_cfg = cfg.collector
    # a local Ray is started for the run (and shut down with the collector) unless one runs
    address = ray_cfg.get("ray_address")
    if address is None:
        ray_init: dict[str, Any] = {"address": None, **local_ray_options()}
        if ray_cfg.get("num_cpus") is not None:
            ray_init["num_cpus"] = int(ray_cfg.num_cpus)
    else:
        ray_init = {"address": address, "runtime_env": ray_runtime_env()}
    collector = RayCollector(
        create_env_fn,
        planner,
        collector_class=WorkerCollector,
        postproc=WorkerTrajIds(workers),
        sync=True,
        ray_init_config=ray_init,
        remote_configs={"num_cpus": float(ray_cfg.get("cpus_per_worker", 1))},
        **common,
    )
    # the workers hold the planner's weights already; this sets up TorchRL's weight sync
    collector.update_policy_weights_(planner)
    return collector
