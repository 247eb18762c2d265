"""The 1-D wave equation (control-gym's ``wave``) as a batched TorchRL environment.

Unlike Burgers and Allen-Cahn it is linear and advanced with its exact propagator
``expm(L Δt)``, computed per distinct Δt and kept in a bounded cache (control-gym computes
it once at construction, so a later change of its sample time has no effect on its
physics).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from torchrl_tawm.envs.pde.base import PDEControlEnv, _LRUCache

__all__ = ["WaveEnv"]


class WaveEnv(PDEControlEnv):
    """The 1-D wave equation ``u_tt = c² u_xx`` (control-gym's ``wave``).

    The state is ``[u, u_t]`` on 100 points each (200 in all) over a periodic domain of
    length 1, c = 0.1, initial displacement a sech pulse (amplitude ``U(0.9, 1.1)``,
    spread ``U(0.04, 0.06)``) at rest. A step is ``x' = A(Δt) x + B a`` with ``A(Δt)``
    the exact propagator (per Fourier mode a rotation of ``(û, û_t)`` at frequency
    ``c |k|``), computed for each distinct Δt and cached; as in control-gym the actuators
    act on ``u_t`` only and ``B`` (their supports) does not scale with Δt. Default Δt 0.1 s.

    Keyword Args:
        wave_speed (float, optional): c. Defaults to 0.1.
        init_amplitude_mean, init_amplitude_width, init_spread_mean, init_spread_width
            (float, optional): default to 1.0, 0.2, 0.05, 0.02.
        **kwargs: see :class:`PDEControlEnv`.

    Examples:
        >>> import torch
        >>> from torchrl.envs.utils import check_env_specs
        >>> from torchrl_tawm.envs import WaveEnv
        >>> env = WaveEnv(batch_size=3, seed=0)
        >>> check_env_specs(env)
        >>> env.sample_time[:] = torch.tensor([0.01, 0.1, 1.0], dtype=torch.float64)
        >>> env.rollout(4)["next", "observation"].shape
        torch.Size([3, 4, 10])
    """

    controlgym_n_steps = 200

    def __init__(
        self,
        *,
        batch_size: int | Sequence[int] = 1,
        device: torch.device | str = "cpu",
        sample_time: float = 0.1,
        domain_length: float = 1.0,
        wave_speed: float = 0.1,
        init_amplitude_mean: float = 1.0,
        init_amplitude_width: float = 0.2,
        init_spread_mean: float = 0.05,
        init_spread_width: float = 0.02,
        n_state: int = 200,
        **kwargs,
    ) -> None:
        if wave_speed < 0:
            raise ValueError(f"wave_speed must be non-negative, got {wave_speed}.")
        self.wave_speed = float(wave_speed)
        self.n_half = n_state // 2
        self.init_amplitude_mean = init_amplitude_mean
        self.init_amplitude_width = init_amplitude_width
        self.init_spread_mean = init_spread_mean
        self.init_spread_width = init_spread_width
        self._propagators = _LRUCache()
        super().__init__(
            batch_size=batch_size,
            device=device,
            sample_time=sample_time,
            domain_length=domain_length,
            n_state=n_state,
            **kwargs,
        )
        self.coordinates = self._domain_coordinates(self.n_half).to(self.device)
        self._sup_t = self.control_sup.T.contiguous()  # [n_action, n_state]

    def _compute_control_sup(self) -> torch.Tensor:
        # actuators act on the velocity half of the state
        return self._support_block(self.n_state // 2, offset=self.n_state // 2)

    def propagator(self, dt: float) -> torch.Tensor:
        """The exact transition matrix ``A(Δt)`` (float64, ``[n_state, n_state]``), cached."""
        key = float(dt)
        a = self._propagators.get(key)
        if a is not None:
            return a
        n = self.n_half
        k = torch.fft.fftfreq(n, self.domain_length / n, dtype=torch.float64) * 2 * math.pi
        w = self.wave_speed * k.abs()
        cos = torch.cos(w * key)
        nz = w > 0
        sinc = torch.where(nz, torch.sin(w * key) / torch.where(nz, w, 1.0), key)  # sin(wt)/w
        msin = -w * torch.sin(w * key)
        eye = torch.eye(n, dtype=torch.complex128)
        dft = torch.fft.fft(eye, dim=0)

        def circulant(symbol: torch.Tensor) -> torch.Tensor:
            return torch.fft.ifft(symbol[:, None] * dft, dim=0).real

        a = torch.cat(
            [
                torch.cat([circulant(cos), circulant(sinc)], 1),
                torch.cat([circulant(msin), circulant(cos)], 1),
            ],
            0,
        ).to(self.device, self.physics_dtype)
        self._propagators.put(key, a)
        return a

    def _build_plan(self, dt: torch.Tensor) -> None:
        values = dt.detach().cpu().tolist()
        distinct = sorted(set(values))
        if len(distinct) == 1:
            self._plan = ("shared", self.propagator(distinct[0]).T.contiguous())
        else:
            mats = torch.stack([self.propagator(v).T for v in values])  # [N, n, n]
            self._plan = ("batched", mats)

    def _advance(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        kind, a_t = self._plan
        if kind == "shared":
            return torch.addmm(action @ self._sup_t, state, a_t)
        return torch.baddbmm((action @ self._sup_t).unsqueeze(1), state.unsqueeze(1), a_t).squeeze(
            1
        )

    def initial_state(self, amplitude: torch.Tensor, spread: torch.Tensor) -> torch.Tensor:
        """Pulses at rest for given amplitudes and spreads (``[n]`` each) -> ``[n, n_state]``."""
        x = self.coordinates - 0.5 * self.domain_length
        u = amplitude[:, None] / torch.cosh(x[None, :] / spread[:, None])
        return torch.cat([u, torch.zeros_like(u)], -1)

    def _sample_init_state(self, n: int) -> torch.Tensor:
        amp = self._uniform(n, self.init_amplitude_mean, self.init_amplitude_width)
        spread = self._uniform(n, self.init_spread_mean, self.init_spread_width)
        return self.initial_state(amp, spread)
