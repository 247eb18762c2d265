"""Viscous Burgers' equation (control-gym's ``burgers``) as a batched TorchRL environment."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from torchrl_tawm.envs.pde.spectral import SpectralPDEEnv

__all__ = ["BurgersEnv"]


class BurgersEnv(SpectralPDEEnv):
    """Viscous Burgers' equation ``u_t = ν u_xx - u u_x + B a`` (control-gym's ``burgers``).

    Periodic domain of length 1 on 256 points, ν = 1e-3, sech-shaped initial pulse of
    amplitude ``U(0.9, 1.1)`` and spread ``U(0.04, 0.06)`` centred in the domain, default
    Δt 0.05 s, ETDRK4 with step ``h = 1e-3`` (control-gym's default; TAWM's code ran 1e-4).

    The step is chosen by accuracy (``docs/pde.md``): over whole episodes at every Δt of the
    paper's grid, ``h = 1e-3`` stays within 4e-6 (relative L2 state error) of the ``h = 1e-4``
    trajectories, 10x faster. ETDRK4 treats the diffusion exactly but the advection
    explicitly, so a step is stable while its Courant number ``h max|u| / Δx`` stays below
    about 1: an element whose state gives more than ``max_courant`` at the start of a
    decision takes that decision with the step halved, as often as needed, up to
    :attr:`max_step_halvings` times (``h / 16``, finer than control-gym's 1e-4 at the
    default ``h``). Pass ``integration_time=1e-4, max_courant=None`` for control-gym's (and
    TAWM's) exact scheme.

    Keyword Args:
        integration_time (float, optional): the ETDRK4 step. Defaults to 1e-3.
        max_courant (float or None, optional): the largest Courant number ``h max|u| / Δx``
            a decision starts with before its step is halved; ``None`` never halves it.
            Defaults to 0.5 (steps blow up at about 1).
        diffusivity_constant (float, optional): ν. Defaults to 1e-3.
        init_amplitude_mean, init_amplitude_width, init_spread_mean, init_spread_width
            (float, optional): the initial pulse's distribution. Default to 1.0, 0.2, 0.05, 0.02.
        **kwargs: see :class:`PDEControlEnv` (``batch_size``, ``device``, ``sample_time``, ...).

    Examples:
        >>> import torch
        >>> from torchrl.envs.utils import check_env_specs
        >>> from torchrl_tawm.envs import BurgersEnv
        >>> env = BurgersEnv(batch_size=4, seed=0)
        >>> env.integration_time, env.max_courant
        (0.001, 0.5)
        >>> check_env_specs(env)
        >>> env.set_sample_time(torch.tensor([0.01, 0.05, 0.1, 0.2]))
        >>> td = env.rollout(3)
        >>> td["next", "observation"].shape
        torch.Size([4, 3, 10])
        >>> exact = BurgersEnv(integration_time=1e-4, max_courant=None)  # control-gym's scheme
    """

    controlgym_n_steps = 100
    #: the most times a decision's step is halved for stability (``h / 16``)
    max_step_halvings: int = 4

    def __init__(
        self,
        *,
        batch_size: int | Sequence[int] = 1,
        device: torch.device | str = "cpu",
        sample_time: float = 0.05,
        integration_time: float = 1e-3,
        max_courant: float | None = 0.5,
        domain_length: float = 1.0,
        diffusivity_constant: float = 1e-3,
        init_amplitude_mean: float = 1.0,
        init_amplitude_width: float = 0.2,
        init_spread_mean: float = 0.05,
        init_spread_width: float = 0.02,
        n_state: int = 256,
        **kwargs,
    ) -> None:
        if max_courant is not None and not max_courant > 0:
            raise ValueError(
                f"max_courant must be positive or None (never halve the step), got {max_courant}."
            )
        self.max_courant = None if max_courant is None else float(max_courant)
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

    def courant_number(self, state: torch.Tensor) -> torch.Tensor:
        """``h max|u| / Δx`` of each state (``[..., n_state]`` -> ``[...]``) at step ``h``."""
        dx = self.domain_length / self.n_state
        return self.integration_time * state.abs().amax(-1) / dx

    def _step_halvings(self, state: torch.Tensor) -> torch.Tensor | None:
        if self.max_courant is None:
            return None
        excess = (self.courant_number(state) / self.max_courant).nan_to_num(nan=1.0)
        # ceil(log2(excess)) halvings bring the Courant number to max_courant or below
        halvings = excess.clamp(1.0, 2.0**self.max_step_halvings).log2().ceil()
        return halvings.to(torch.long)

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
