"""The Allen-Cahn equation (control-gym's ``allen_cahn``) as a batched TorchRL environment."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from torchrl_tawm.envs.pde.spectral import SpectralPDEEnv

__all__ = ["AllenCahnEnv"]


class AllenCahnEnv(SpectralPDEEnv):
    """Allen-Cahn equation ``u_t = ν² u_xx - V (u³ - u) + B a`` (control-gym's ``allen_cahn``).

    Periodic domain of length 2 on 256 points, ν = 1e-4, V = 5, initial state
    ``c + x² cos(π x)`` (``x`` centred) with offset ``c ~ U(-0.1, 0.1)``, default Δt
    0.01 s, ETDRK4 with step ``h = 1e-2`` (one step per decision at the default Δt; a
    shorter Δt takes one step of Δt).

    The step is chosen by accuracy (``docs/pde.md``): over whole episodes at every Δt of the
    paper's grid, ``h = 1e-2`` stays within 3e-7 (relative L2 state error) of the
    ``h = 1e-4`` trajectories. Pass ``integration_time=1e-3`` for control-gym's (and
    TAWM's) scheme.

    Keyword Args:
        integration_time (float, optional): the ETDRK4 step. Defaults to 1e-2.
        diffusivity_constant (float, optional): ν. Defaults to 1e-4.
        potential_constant (float, optional): V. Defaults to 5.
        init_offset_mean, init_offset_width (float, optional): default to 0.0 and 0.2.
        **kwargs: see :class:`PDEControlEnv`.

    Examples:
        >>> from torchrl.envs.utils import check_env_specs
        >>> from torchrl_tawm.envs import AllenCahnEnv
        >>> env = AllenCahnEnv(batch_size=[2], seed=0)
        >>> check_env_specs(env)
        >>> env.rollout(5)["next", "reward"].shape
        torch.Size([2, 5, 1])
    """

    controlgym_n_steps = 100

    def __init__(
        self,
        *,
        batch_size: int | Sequence[int] = 1,
        device: torch.device | str = "cpu",
        sample_time: float = 0.01,
        integration_time: float = 1e-2,
        domain_length: float = 2.0,
        diffusivity_constant: float = 1e-4,
        potential_constant: float = 5.0,
        init_offset_mean: float = 0.0,
        init_offset_width: float = 0.2,
        n_state: int = 256,
        **kwargs,
    ) -> None:
        self.diffusivity_constant = float(diffusivity_constant)
        self.potential_constant = float(potential_constant)
        self.init_offset_mean = init_offset_mean
        self.init_offset_width = init_offset_width
        super().__init__(
            batch_size=batch_size,
            device=device,
            sample_time=sample_time,
            integration_time=integration_time,
            domain_length=domain_length,
            n_state=n_state,
            **kwargs,
        )
        self.coordinates = self._domain_coordinates(n_state).to(self.device)

    def _fourier_linear_op(self) -> torch.Tensor:
        return self.potential_constant - self.diffusivity_constant**2 * self.wavenumbers**2

    def _nonlinear_factor(self) -> torch.Tensor:
        # control-gym: -V / (3/2) * rfft((3/2 * irfft(v))^3) = -(9/4) V * rfft(irfft(v)^3)
        return torch.full(
            (self._n_fourier,), -2.25 * self.potential_constant, dtype=torch.complex128
        )

    def _pointwise_(self, fine: torch.Tensor) -> torch.Tensor:
        return fine.pow_(3)

    def initial_state(self, offset: torch.Tensor) -> torch.Tensor:
        """The initial states for given offsets (``[n]``) -> ``[n, n_state]``."""
        x = self.coordinates - 0.5 * self.domain_length
        profile = x**2 * torch.cos(2 * math.pi * x / self.domain_length)
        return offset[:, None] + profile[None, :]

    def _sample_init_state(self, n: int) -> torch.Tensor:
        return self.initial_state(self._uniform(n, self.init_offset_mean, self.init_offset_width))
