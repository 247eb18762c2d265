"""Builders shared by the training and evaluation recipes (``train.py``, ``evaluate.py``).

Each function turns one part of the Hydra configuration into TorchRL objects, as
TorchRL's own recipes do: the environment (with ``VariableDtTransform``), the Δt
sampler, the model set (``make_tawm``), the replay buffer and the optimizers.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import gymnasium as gym
import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import SliceSampler
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    EnvBase,
    GymWrapper,
    InitTracker,
    RewardSum,
    SerialEnv,
    StepCounter,
    TransformedEnv,
)

from torchrl_tawm import (
    DtSampler,
    FixedDt,
    LogUniformDt,
    PiecewiseConstantSchedule,
    UniformDt,
    VariableDtTransform,
    make_tawm,
)
from torchrl_tawm.loss import tdmpc2_discount

ENV_KINDS = ("gym", "pde", "metaworld")

# Gymnasium warns at every construction that Pendulum's float64 bounds become float32.
warnings.filterwarnings("ignore", message=".*precision lowered by casting to float32.*")


#: presets whose operations are too small to gain from several threads: the ``cpu``
#: recipe on Pendulum ran 21.0-23.4 steps/s on one thread and 13.5-18.4 on two (2 cores)
SINGLE_THREAD_PRESETS = ("tiny", "cpu")


def configure_torch(threads: int | None, preset: str | None = None) -> None:
    """Threads per process, and denormal floats flushed to zero.

    ``threads=None`` means one thread for :data:`SINGLE_THREAD_PRESETS` and torch's
    default otherwise.

    A model whose pre-activations reach about -87 makes ``exp`` underflow to denormals
    (Mish and softmax compute it), and x86 arithmetic on denormals is 15-30x slower:
    a Δt sweep was seen to stall on them. Flushing them changes values below 1e-38 only.
    """
    if threads is None and preset in SINGLE_THREAD_PRESETS:
        threads = 1
    if threads:
        torch.set_num_threads(int(threads))
    torch.set_flush_denormal(True)


def make_sampler(cfg: DictConfig, seed: int | None) -> DtSampler:
    """The training Δt sampler: the model's ``fixed_dt`` if it has one, else the ``dt`` group."""
    if cfg.model.get("fixed_dt") is not None:
        return FixedDt(float(cfg.model.fixed_dt))
    kind = cfg.dt.kind
    if kind == "fixed":
        return FixedDt(float(cfg.env.default_dt))
    schedule = cfg.env.get("dt_max_schedule")
    if schedule is not None:
        schedule = PiecewiseConstantSchedule({int(k): float(v) for k, v in schedule.items()})
    classes = {"loguniform": LogUniformDt, "uniform": UniformDt}
    if kind not in classes:
        raise ValueError(
            f"dt.kind must be one of ['fixed', 'loguniform', 'uniform'], got {kind!r}."
        )
    return classes[kind](float(cfg.env.dt_min), float(cfg.env.dt_max), seed=seed, schedule=schedule)


def episode_limits(env_cfg: DictConfig) -> dict:
    """``VariableDtTransform``'s episode limits from an ``env`` config.

    ``episode_time`` (seconds) with optional ``episode_min_steps`` / ``episode_max_steps``
    (TAWM's PDE episodes: ``clip(ceil(T/Δt), min, max)`` decisions).
    """
    time = env_cfg.get("episode_time")
    return {
        "max_time": None if time is None else float(time),
        "min_steps": env_cfg.get("episode_min_steps"),
        "max_steps": env_cfg.get("episode_max_steps"),
    }


def episode_steps(cfg: DictConfig, dt: float) -> int:
    """The number of decisions of one episode at ``dt``."""
    env = cfg.env
    if env.get("episode_decisions") is not None:
        return int(env.episode_decisions)
    limits = episode_limits(env)
    steps = math.ceil(limits["max_time"] / dt * (1 - 1e-6))
    if limits["min_steps"] is not None:
        steps = max(steps, int(limits["min_steps"]))
    if limits["max_steps"] is not None:
        steps = min(steps, int(limits["max_steps"]))
    return steps


def make_base_env(cfg: DictConfig, sampler: DtSampler, seed: int) -> EnvBase:
    """One environment with ``VariableDtTransform`` applied (before any batching)."""
    env_cfg = cfg.env
    if env_cfg.kind == "gym":
        gym_env = gym.make(env_cfg.name, max_episode_steps=10**9)
        low, high = gym_env.action_space.low, gym_env.action_space.high
        if not ((low == -1).all() and (high == 1).all()):
            # The TD-MPC2 planner acts in [-1, 1].
            gym_env = gym.wrappers.RescaleAction(gym_env, -1.0, 1.0)
        env = TransformedEnv(
            GymWrapper(gym_env, device=cfg.device),
            VariableDtTransform(sampler, per_step=cfg.dt.per_step, **episode_limits(env_cfg)),
        )
    elif env_cfg.kind == "pde":
        from torchrl_tawm.envs.pde import make_pde_env

        base = make_pde_env(env_cfg.task, num_envs=int(cfg.num_envs), device=cfg.device, seed=seed)
        env = TransformedEnv(
            base, VariableDtTransform(sampler, per_step=cfg.dt.per_step, **episode_limits(env_cfg))
        )
    elif env_cfg.kind == "metaworld":
        from torchrl_tawm.envs.metaworld import make_metaworld_env

        env = make_metaworld_env(env_cfg.task, seed=seed, dt_sampler=sampler)
    else:
        raise ValueError(f"env.kind must be one of {list(ENV_KINDS)}, got {env_cfg.kind!r}.")
    env.set_seed(seed)
    return env


def make_env(
    cfg: DictConfig, sampler: DtSampler, seed: int, num_envs: int | None = None
) -> EnvBase:
    """The full training or evaluation environment.

    ``VariableDtTransform`` sits inside each worker; the usual ``DoubleToFloat``,
    ``StepCounter``, ``InitTracker`` and ``RewardSum`` sit outside.
    """
    num_envs = int(cfg.num_envs if num_envs is None else num_envs)
    if cfg.env.kind == "pde":
        base = make_base_env(cfg, sampler, seed)  # natively batched
    elif num_envs == 1:
        base = make_base_env(cfg, sampler, seed)
    else:
        base = SerialEnv(
            num_envs,
            [
                (lambda i=i: make_base_env(cfg, _copy_sampler(sampler, seed + i), seed + i))
                for i in range(num_envs)
            ],
        )
    transforms = [DoubleToFloat(), InitTracker(), RewardSum()]
    if "step_count" not in base.observation_spec.keys():  # Meta-World's env counts its own
        transforms.insert(1, StepCounter())
    return TransformedEnv(base, Compose(*transforms))


def _copy_sampler(sampler: DtSampler, seed: int) -> DtSampler:
    import copy

    sampler = copy.deepcopy(sampler)
    sampler.set_seed(seed)
    return sampler


def train_dt(cfg: DictConfig) -> float:
    """The Δt a fixed-rate model was trained at (its ``fixed_dt``, else the env's default)."""
    fixed = cfg.model.get("fixed_dt")
    return float(cfg.env.default_dt if fixed is None else fixed)


def make_model(cfg: DictConfig, env: EnvBase):
    """``make_tawm`` from the ``model`` group; the discount follows TD-MPC2's heuristic."""
    model = cfg.model
    default_length = episode_steps(cfg, float(cfg.env.default_dt))
    overrides = OmegaConf.to_container(model.get("overrides", {}), resolve=True) or {}
    return make_tawm(
        env,
        preset=model.preset,
        time_aware=bool(model.time_aware),
        integrator=model.integrator,
        dt_encoding=model.dt_encoding,
        simnorm=model.simnorm,
        discount=tdmpc2_discount(default_length),
        discount_dt_ref=model.get("discount_dt_ref"),
        device=cfg.device,
        **overrides,
    )


def make_replay_buffer(cfg: DictConfig, parts) -> TensorDictReplayBuffer:
    """Sub-trajectories of ``horizon`` transitions (``horizon + 1`` observations), batch-major.

    The batch holds ``cfg.batch_size`` sub-trajectories, or the preset's batch size if unset.
    """
    horizon = parts.loss.horizon
    batch_size = cfg.batch_size if cfg.get("batch_size") is not None else parts.config["batch_size"]
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(int(cfg.buffer_size), device=cfg.device),
        sampler=SliceSampler(
            slice_len=horizon,
            traj_key=("collector", "traj_ids"),
            strict_length=True,
            output_layout="batch_time",
        ),
        batch_size=int(batch_size) * horizon,
    )


def checkpoint_dir(cfg: DictConfig) -> Path:
    return Path(cfg.run_dir) / "checkpoints"
