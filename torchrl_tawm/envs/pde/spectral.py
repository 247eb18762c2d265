"""SpectralPDEEnv: a PDE control environment integrated by ETDRK4 in Fourier space."""

from __future__ import annotations

import abc
import math

import torch

from torchrl_tawm.envs.pde.base import PDEControlEnv, _LRUCache
from torchrl_tawm.envs.pde.etdrk4 import (
    etdrk4_coefficients,
    etdrk4_step,
    plan_substeps,
    run_plan,
)

__all__ = ["SpectralPDEEnv"]


class SpectralPDEEnv(PDEControlEnv):
    """A PDE ``u_t = L u + N(u) + B a`` integrated by ETDRK4 in Fourier space.

    ``L`` is diagonal in Fourier space (:meth:`_fourier_linear_op`), ``N`` is evaluated
    pseudo-spectrally on a grid 3/2 times finer (anti-aliasing), and the actuators'
    forcing ``B a`` is held constant over a step. The ETDRK4 coefficients are computed by
    the contour-integral method of Kassam & Trefethen (32 points), as control-gym does,
    and cached per integration step.

    Keyword Args:
        integration_time (float): the ETDRK4 step ``h``.
        **kwargs: see :class:`PDEControlEnv`.

    Examples:
        >>> from torchrl_tawm.envs.pde import AllenCahnEnv, BurgersEnv, SpectralPDEEnv, WaveEnv
        >>> [issubclass(cls, SpectralPDEEnv) for cls in (BurgersEnv, AllenCahnEnv, WaveEnv)]
        [True, True, False]
    """

    #: batches up to this size evaluate the nonlinearity with dense matrix products
    #: instead of FFT calls when torch runs single-threaded (cheaper when the per-call
    #: overhead dominates: about 25% faster on Burgers at batch 1); 0 disables it
    matmul_max_batch: int = 2
    _matmul_rows: int = 0

    def __init__(self, *, integration_time: float, **kwargs) -> None:
        if not integration_time > 0:
            raise ValueError(f"integration_time must be positive, got {integration_time}.")
        self.integration_time = float(integration_time)
        self._coeff_cache = _LRUCache()
        self._pad_buffers: dict[int, torch.Tensor] = {}
        super().__init__(**kwargs)
        n = self.n_state
        self._n_fourier = n // 2 + 1
        self._n_fine = int(n * 3 / 2)
        dev = self.device
        self.wavenumbers = (
            torch.fft.rfftfreq(n, self.domain_length / n, dtype=torch.float64) * 2 * math.pi
        ).to(dev)
        # Fourier image of the actuators' supports: forcing = action @ _sup_hat, [n_action, K]
        self._sup_hat = torch.fft.rfft(self.control_sup.T, dim=-1)
        self._coeffs = self._etdrk4_coefficients(self.integration_time)
        self._setup_nonlinear()

    @abc.abstractmethod
    def _fourier_linear_op(self) -> torch.Tensor:
        """The linear operator's symbol ``L(k)`` (``[K]``) in ``û_t = L û + N(u)``."""

    def _to_fine_grid(self, v: torch.Tensor) -> torch.Tensor:
        """``irfft(v, n=3/2 n_state)``, zero-padding into a cached buffer.

        (``irfft``'s own padding costs about a third more at batch 64; below a batch of 8
        the extra copy is not worth it.)
        """
        n = v.shape[0]
        if n < 8:
            return torch.fft.irfft(v, n=self._n_fine, dim=-1)
        buf = self._pad_buffers.get(n)
        if buf is None:
            with torch.inference_mode(False):
                buf = torch.zeros(n, self._n_fine // 2 + 1, dtype=v.dtype, device=v.device)
            self._pad_buffers[n] = buf
        buf[:, : self._n_fourier] = v
        return torch.fft.irfft(buf, n=self._n_fine, dim=-1)

    @abc.abstractmethod
    def _pointwise_(self, fine: torch.Tensor) -> torch.Tensor:
        """The nonlinearity on the fine grid, in place (``u²`` for Burgers, ``u³`` for Allen-Cahn)."""

    @abc.abstractmethod
    def _nonlinear_factor(self) -> torch.Tensor:
        """``g`` (complex, ``[K]``) in ``FFT(N(u)) = g · rfft(pointwise(irfft(û, 3n/2)))[:K]``."""

    def _setup_nonlinear(self) -> None:
        k, m = self._n_fourier, self._n_fine
        pdt = self.physics_dtype
        cdt = torch.complex64 if pdt == torch.float32 else torch.complex128
        self._nl_factor = self._nonlinear_factor().to(cdt).to(self.device)
        # the same maps as dense matrices on real views (re, im interleaved), for small
        # batches where a matrix product costs less than an FFT call
        basis = torch.view_as_complex(torch.eye(2 * k, dtype=torch.float64).view(2 * k, k, 2))
        self._to_fine_mat = torch.fft.irfft(basis, n=m, dim=-1).to(self.device, pdt)  # [2K, M]
        back = torch.fft.rfft(torch.eye(m, dtype=torch.float64), dim=-1)[:, :k]
        back = back * self._nonlinear_factor().to(torch.complex128)
        self._from_fine_mat = torch.view_as_real(back).reshape(m, 2 * k).to(self.device, pdt)

    def _nonlinear(self, vr: torch.Tensor, fr: torch.Tensor) -> torch.Tensor:
        """``FFT(N(u)) + forcing`` on real views (``[n, 2K]``) of Fourier coefficients."""
        n = vr.shape[0]
        if n <= self._matmul_rows:
            fine = self._pointwise_(vr @ self._to_fine_mat)
            return torch.addmm(fr, fine, self._from_fine_mat)
        k = self._n_fourier
        v = torch.view_as_complex(vr.view(n, k, 2))
        fine = self._pointwise_(self._to_fine_grid(v))
        x = torch.fft.rfft(fine, dim=-1)[..., :k]
        out = torch.addcmul(torch.view_as_complex(fr.view(n, k, 2)), self._nl_factor, x)
        return torch.view_as_real(out).view(n, 2 * k)

    def _etdrk4_coefficients(self, h: float) -> tuple[torch.Tensor, ...]:
        """The ETDRK4 coefficients of a step ``h`` (cached per step)."""
        key = float(h)
        cached = self._coeff_cache.get(key)
        if cached is not None:
            return cached
        coeffs = etdrk4_coefficients(
            self._fourier_linear_op(), key, device=self.device, dtype=self.physics_dtype
        )
        self._coeff_cache.put(key, coeffs)
        return coeffs

    def _etdrk4_step(
        self, u: torch.Tensor, forcing: torch.Tensor, coeffs: tuple[torch.Tensor, ...]
    ) -> torch.Tensor:
        """One ETDRK4 step of real views ``u``, ``forcing`` (``[n, 2K]``)."""
        return etdrk4_step(u, forcing, coeffs, self._nonlinear)

    def _build_plan(self, dt: torch.Tensor) -> None:
        self._plan = plan_substeps(
            dt.detach().cpu().tolist(),
            self.integration_time,
            self._etdrk4_coefficients,
            device=self.device,
        )
        self._refined_plans = _LRUCache(64)

    def _step_halvings(self, state: torch.Tensor) -> torch.Tensor | None:
        """How many times to halve the integration step of each element for this decision.

        ``None`` (the default) keeps every element at :attr:`integration_time`; a subclass
        returns an integer tensor ``[N]`` (``0`` keeps the step) for states on which that
        step would be unstable.
        """
        return None

    def _refined_plan(self, level: int, rows: torch.Tensor) -> tuple:
        """The plan and full-step coefficients of the rows ``rows`` at ``h / 2**level``."""
        dt = self._plan_dt.index_select(0, rows.to(self._plan_dt.device)).tolist()
        key = (level, tuple(dt))
        cached = self._refined_plans.get(key)
        if cached is None:
            h = self.integration_time / 2**level
            plan = plan_substeps(dt, h, self._etdrk4_coefficients, device=self.device)
            cached = (plan, self._etdrk4_coefficients(h))
            self._refined_plans.put(key, cached)
        return cached

    def _advance(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        n, k = state.shape[0], self._n_fourier
        # tiny matrix products only single-threaded: a multi-threaded GEMM of one row can
        # stall for a scheduler slice on every call when the cores are shared
        self._matmul_rows = self.matmul_max_batch if torch.get_num_threads() == 1 else 0
        # real views (re, im interleaved) of the Fourier coefficients: [N, 2K]
        forcing = torch.view_as_real(action.to(self._sup_hat.dtype) @ self._sup_hat).view(n, 2 * k)
        u = torch.view_as_real(torch.fft.rfft(state, dim=-1)).view(n, 2 * k)
        halvings = self._step_halvings(state)
        if halvings is None or not bool(halvings.any()):
            u = run_plan(u, forcing, self._plan, self._coeffs, self._etdrk4_step)
        else:
            # the elements whose state needs a finer step, by level, each with its own plan
            out = torch.empty_like(u)
            for level in halvings.unique().tolist():
                rows = (halvings == level).nonzero().squeeze(-1)
                plan, coeffs = self._refined_plan(int(level), rows)
                part = run_plan(u[rows], forcing[rows], plan, coeffs, self._etdrk4_step)
                out.index_copy_(0, rows, part)
            u = out
        return torch.fft.irfft(torch.view_as_complex(u.view(n, k, 2)), n=self.n_state, dim=-1)
