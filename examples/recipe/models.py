"""The model side of the recipe: the model set, the replay buffer, a run's reload.

Each function turns the ``model`` group (and the training settings) of the Hydra
configuration into TorchRL objects, as TorchRL's own recipes do.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING

from omegaconf import DictConfig, OmegaConf
from torchrl.checkpoint import Checkpoint, CheckpointError
from torchrl.data import TensorDictReplayBuffer
from torchrl.envs import EnvBase

from torchrl_tawm import TAWMConfig, make_tawm, tdmpc2_discount

from .checkpoints import checkpoint_problem, intact_checkpoint
from .envs import episode_steps, make_env, make_sampler, timing, train_range

if TYPE_CHECKING:
    from torchrl_tawm import TAWMParts

#: ``model`` entries passed to ``make_tawm`` only when the config sets them: the integrator
#: and every :class:`~torchrl_tawm.TAWMConfig` field. ``null`` or absent leaves
#: ``make_tawm``'s own default, so the YAML files need not restate the library's
MAKE_TAWM_OPTIONS = ("integrator", *(item.name for item in fields(TAWMConfig)))


def make_model(cfg: DictConfig, env: EnvBase) -> TAWMParts:
    """``make_tawm`` from the ``model`` group; the discount follows TD-MPC2's heuristic.

    ``model.preset`` and ``model.time_aware`` are always passed; the entries of
    :data:`MAKE_TAWM_OPTIONS` only when set, and ``model.overrides`` (any
    ``make_tawm`` keyword) as given. Unless ``model.discount`` is set, the discount is
    TD-MPC2's for an episode at the environment's default Δt; unless ``model.device``
    is, the device is ``cfg.device``. With ``timing.latency`` a time-aware model's loss
    and planner model the late commands; with ``timing.jitter`` it plans with the
    nominal Δt. A time-aware planner knows its training range (:func:`~recipe.envs.train_range`)
    and warns when it plans at a Δt outside it.
    """
    model = cfg.model
    default_length = episode_steps(cfg, float(cfg.env.default_dt))
    options = {"discount": tdmpc2_discount(default_length), "device": cfg.device}
    options.update({key: model.get(key) for key in MAKE_TAWM_OPTIONS if model.get(key) is not None})
    overrides = OmegaConf.to_container(model.get("overrides", {}), resolve=True) or {}
    settings = timing(cfg)
    if "latency" in settings and model.time_aware:  # a fixed-Δt model cannot split an interval
        options["latency"] = True
    if "jitter" in settings:  # the interval about to run is not the controller's to know
        options["control_dt_key"] = "dt_nominal"
    parts = make_tawm(
        env, preset=model.preset, time_aware=bool(model.time_aware), **options, **overrides
    )
    if model.time_aware:  # a Δt outside the training range is extrapolation: the planner warns
        parts.planner.train_dt_range = train_range(cfg)
    return parts


def make_replay_buffer(
    cfg: DictConfig, parts: TAWMParts, size: int | None = None
) -> TensorDictReplayBuffer:
    """Sub-trajectories of ``horizon`` transitions (``horizon + 1`` observations), batch-major.

    The batch holds ``cfg.batch_size`` sub-trajectories, or the preset's batch size if unset;
    the buffer ``size`` transitions (default ``cfg.buffer_size``).
    """
    batch_size = cfg.get("batch_size")
    return parts.replay_buffer(
        int(cfg.buffer_size if size is None else size),
        None if batch_size is None else int(batch_size),
        device=cfg.device,
    )


def load_run(path: str | Path) -> tuple[DictConfig, TAWMParts, Path]:
    """Rebuild a run's model from its checkpoint; returns ``(cfg, parts, checkpoint_path)``.

    ``path`` is a run directory (its last checkpoint is loaded) or a checkpoint.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No run or checkpoint at {path}.")
    candidate = path / "checkpoints" if (path / "checkpoints").is_dir() else path
    try:
        if Checkpoint.is_checkpoint(candidate):  # one checkpoint, named: it must be intact
            problem = checkpoint_problem(candidate)
            if problem is not None:
                raise ValueError(
                    f"The checkpoint {candidate} is damaged: {problem}. Pass its run directory "
                    "to load the newest intact checkpoint instead."
                )
            checkpoint_path = candidate
        else:  # the newest checkpoint whose files are intact, naming any damaged one
            checkpoint_path = intact_checkpoint(candidate)
    except FileNotFoundError as err:
        raise FileNotFoundError(
            f"No checkpoint was found in {candidate}: train the run first."
        ) from err
    cfg = OmegaConf.create(Checkpoint.read_component(checkpoint_path, "config"))
    env = make_env(cfg, make_sampler(cfg, int(cfg.seed)), int(cfg.seed), num_envs=1)
    parts = make_model(cfg, env)
    env.close()
    try:
        Checkpoint(loss_module=parts.loss).load(checkpoint_path, components={"loss_module"})
    except (CheckpointError, RuntimeError, KeyError) as err:
        raise ValueError(
            f"The weights in {checkpoint_path} do not fit the model its config describes "
            f"(preset {cfg.model.preset!r}): {err}"
        ) from err
    return cfg, parts, checkpoint_path
