"""control-gym's PDE control tasks as batched TorchRL environments."""

from torchrl_tawm.envs.pde.base import (
    PDE_TASKS,
    AllenCahnEnv,
    BurgersEnv,
    PDEControlEnv,
    SpectralPDEEnv,
    WaveEnv,
    episode_steps,
    make_pde_env,
)

__all__ = [
    "PDEControlEnv",
    "SpectralPDEEnv",
    "BurgersEnv",
    "AllenCahnEnv",
    "WaveEnv",
    "make_pde_env",
    "episode_steps",
    "PDE_TASKS",
]
