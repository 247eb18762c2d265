"""Environments ready for the Δt transform."""

from torchrl_tawm.envs.pde import (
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
    "PDE_TASKS",
    "AllenCahnEnv",
    "BurgersEnv",
    "PDEControlEnv",
    "SpectralPDEEnv",
    "WaveEnv",
    "episode_steps",
    "make_pde_env",
]
