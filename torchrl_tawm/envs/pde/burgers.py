"""Viscous Burgers' equation (control-gym's ``burgers``) as a batched TorchRL environment."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from torchrl_tawm.envs.pde.base import SpectralPDEEnv

__all__ = ["BurgersEnv"]


class BurgersEnv(SpectralPDEEnv):
    """Viscous Burgers' equation ``u_t = ν u_xx - u u_x + B a`` (control-gym's ``burgers``).

    Periodic domain of length 1 on 256 points, ν = 1e-3, sech-shaped initial pulse of
    amplitude ``U(0.9, 1.1)`` and spread ``U(0.04, 0.06)`` centred in the domain, ETDRK4
    with step 1e-4 (TAWM's; control-gym's default is 1e-3), default Δt 0.05 s.

    Keyword Args:
        integration_time (float, optional): the ETDRK4 step. Defaults to 1e-4.
        diffusivity_constant (float, optional): ν. Defaults to 1e-3.
        init_amplitude_mean, init_amplitude_width, init_spread_mean, init_spread_width
            (float, optional): the initial pulse's distribution. Default to 1.0, 0.2, 0.05, 0.02.
        **kwargs: see :class:`PDEControlEnv` (``batch_size``, ``device``, ``sample_time``, ...).

    Examples:
        >>> import torch
        >>> from torchrl.envs.utils import check_env_specs
        >>> from torchrl_tawm.envs import BurgersEnv
        >>> env = BurgersEnv(batch_size=4, seed=0, integration_time=1e-3)
        >>> check_env_specs(env)
        >>> env.set_sample_time(torch.tensor([0.01, 0.05, 0.1, 0.2]))
        >>> td = env.rollout(3)
        >>> td["next", "observation"].shape
        torch.Size([4, 3, 10])
    """

    controlgym_n_steps = 100

    def __init__(
        self,
        *,
        batch_size: int | Sequence[int] = 1,
        device: torch.device | str = "cpu",
        sample_time: float = 0.05,
        integration_time: float = 1e-4,
        domain_length: float = 1.0,
        diffusivity_constant: float = 1e-3,
        init_amplitude_mean: float = 1.0,
        init_amplitude_width: float = 0.2,
        init_spread_mean: float = 0.05,
        init_spread_width: float = 0.02,
        n_state: int = 256,
        **kwargs,
    ) -> None:
        self.diffusivity_constant = float(diffusivity_constant)
        self.init_amplitude_mean = init_amplitude_mean
        self.init_amplitude_width = init_amplitude_width
        self.init_spread_mean = init_spread_mean
        self.init_spread_width = init_spread_width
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
        return -self.diffusivity_constant * self.wavenumbers**2

    def _nonlinear_factor(self) -> torch.Tensor:
        # -1/2 d/dx (u^2) with control-gym's 3/2 scalings folded in: -0.75 i k
        return -0.75j * self.wavenumbers.cpu()

    def _pointwise_(self, fine: torch.Tensor) -> torch.Tensor:
        return fine.square_()

    def initial_state(self, amplitude: torch.Tensor, spread: torch.Tensor) -> torch.Tensor:
        """The initial pulses for given amplitudes and spreads (``[n]`` each) -> ``[n, n_state]``."""
        x = self.coordinates - 0.5 * self.domain_length
        return amplitude[:, None] / torch.cosh(x[None, :] / spread[:, None])

    def _sample_init_state(self, n: int) -> torch.Tensor:
        amp = self._uniform(n, self.init_amplitude_mean, self.init_amplitude_width)
        spread = self._uniform(n, self.init_spread_mean, self.init_spread_width)
        return self.initial_state(amp, spread)
