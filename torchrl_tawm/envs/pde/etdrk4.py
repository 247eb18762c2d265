"""ETDRK4, the exponential time-differencing Runge-Kutta scheme of order 4, for the PDE envs.

For ``û_t = L û + N(u) + f`` with ``L`` diagonal in Fourier space, one step of ``h`` is
Cox & Matthews' ETDRK4 with the coefficients computed by the contour-integral method of
Kassam & Trefethen (2005, 32 points), as control-gym does. Everything here works on
*real views* of complex Fourier coefficients (real and imaginary parts interleaved,
``[n, 2K]``), where the combinations of a step run 2-4x faster on CPU than on complex
tensors.

A decision of Δt takes ``round(Δt / h)`` steps when Δt is a multiple of ``h`` within
:data:`~torchrl_tawm.dt.DT_RTOL` (a float32 ``"dt"`` entry, or 0.05 / 1e-4 =
499.99999999999994), and otherwise ``floor(Δt / h)`` steps plus one partial step of the
remainder (control-gym's ``int(Δt // h)`` drops a step for, e.g., Δt = 0.01 with
h = 1e-4). :func:`plan_substeps` turns a batch of Δt into such a plan and
:func:`run_plan` carries it out, each batch element over its own interval.

This module knows nothing of environments; :class:`~torchrl_tawm.envs.pde.SpectralPDEEnv`
builds on it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch

from torchrl_tawm.dt import DT_RTOL

__all__ = ["etdrk4_coefficients", "etdrk4_step", "SubstepPlan", "plan_substeps", "run_plan"]

#: The nonlinearity of a step: ``(u, forcing) -> FFT(N(u)) + forcing`` on real views ``[n, 2K]``.
Nonlinear = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]
#: One ETDRK4 step: ``(u, forcing, coefficients) -> u after the step``.
Step = Callable[[torch.Tensor, torch.Tensor, tuple[torch.Tensor, ...]], torch.Tensor]

# contour points of the Kassam-Trefethen coefficients
_CONTOUR_POINTS = 32


def etdrk4_coefficients(
    linear: torch.Tensor,
    h: float,
    *,
    device: torch.device | str = "cpu",
    dtype: torch.dtype = torch.float64,
) -> tuple[torch.Tensor, ...]:
    """The ETDRK4 coefficients of a step ``h`` for the diagonal operator ``linear``.

    Args:
        linear (torch.Tensor): the symbol ``L(k)`` of the linear operator, real ``[K]``.
        h (float): the step, in seconds.

    Keyword Args:
        device (torch.device or str, optional): where the coefficients go. Defaults to ``"cpu"``.
        dtype (torch.dtype, optional): their dtype. Defaults to ``torch.float64``.

    Returns:
        ``(E, E2, Q, 2Q, f1, 2f2, f3)``, each ``[2K]``: every real coefficient repeated for
        the real and imaginary parts, to multiply real views.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.envs.pde.etdrk4 import etdrk4_coefficients
        >>> e, e2, *_ = etdrk4_coefficients(torch.tensor([0.0, -1.0], dtype=torch.float64), 0.5)
        >>> e
        tensor([1.0000, 1.0000, 0.6065, 0.6065], dtype=torch.float64)
    """
    lin = linear.cpu()
    m = _CONTOUR_POINTS
    r = torch.exp(1j * math.pi * (torch.arange(1, m + 1, dtype=torch.float64) - 0.5) / m)
    lr = h * lin[:, None] + r[None, :]
    el = torch.exp(lr)
    q = h * torch.mean((torch.exp(lr / 2) - 1) / lr, dim=1).real
    f1 = h * torch.mean((-4 - lr + el * (4 - 3 * lr + lr**2)) / lr**3, dim=1).real
    f2 = h * torch.mean((2 + lr + el * (-2 + lr)) / lr**3, dim=1).real
    f3 = h * torch.mean((-4 - 3 * lr - lr**2 + el * (4 - lr)) / lr**3, dim=1).real
    return tuple(
        c.repeat_interleave(2).to(device, dtype)
        for c in (
            torch.exp(h * lin),  # E
            torch.exp(h * lin / 2),  # E2
            q,
            2 * q,
            f1,
            2 * f2,
            f3,
        )
    )


def etdrk4_step(
    u: torch.Tensor,
    forcing: torch.Tensor,
    coeffs: tuple[torch.Tensor, ...],
    nonlinear: Nonlinear,
) -> torch.Tensor:
    """One ETDRK4 step of the real views ``u`` and ``forcing`` (``[n, 2K]``).

    Args:
        u (torch.Tensor): the Fourier coefficients before the step.
        forcing (torch.Tensor): the forcing's Fourier coefficients, held over the step.
        coeffs (tuple of torch.Tensor): from :func:`etdrk4_coefficients` (``[2K]`` each,
            or ``[n, 2K]`` for one step per row).
        nonlinear (callable): ``(v, forcing) -> FFT(N(v)) + forcing``.

    Returns:
        The coefficients after the step, ``[n, 2K]``.
    """
    e, e2, q, q2, f1, f2x2, f3 = coeffs
    nl = nonlinear
    nu = nl(u, forcing)
    e2u = e2 * u
    a = torch.addcmul(e2u, q, nu)
    na = nl(a, forcing)
    b = torch.addcmul(e2u, q, na)
    nb = nl(b, forcing)
    c = (e2 * a).addcmul_(q2, nb).addcmul_(q, nu, value=-1)
    nc = nl(c, forcing)
    return (e * u).addcmul_(f1, nu).addcmul_(f2x2, na.add_(nb)).addcmul_(f3, nc)


@dataclass
class SubstepPlan:
    """How one decision integrates each batch element (built once per distinct Δt vector).

    Attributes:
        order (torch.Tensor or None): the permutation sorting the elements by their number
            of full steps, most first; ``None`` if already sorted.
        inverse (torch.Tensor or None): its inverse.
        segments (list of (int, int)): ``(k, n)``: ``n`` full steps on the first ``k``
            sorted elements, the widest prefix first.
        partials (tuple or None): the sorted positions of the elements that end with a
            partial step and their ETDRK4 coefficients stacked per element (``[P, 2K]``
            each); ``None`` if there are none.
    """

    order: torch.Tensor | None
    inverse: torch.Tensor | None
    segments: list[tuple[int, int]]
    partials: tuple[torch.Tensor, tuple[torch.Tensor, ...]] | None


def plan_substeps(
    dt: Sequence[float],
    h: float,
    coefficients: Callable[[float], tuple[torch.Tensor, ...]],
    *,
    device: torch.device | str = "cpu",
) -> SubstepPlan:
    """The ETDRK4 steps that span each element's Δt.

    Args:
        dt (sequence of float): one Δt per batch element, in seconds.
        h (float): the integration step.
        coefficients (callable): ``step -> ETDRK4 coefficients``, for the partial steps.

    Keyword Args:
        device (torch.device or str, optional): where the index tensors go. Defaults to ``"cpu"``.

    Examples:
        >>> from torchrl_tawm.envs.pde.etdrk4 import plan_substeps
        >>> plan = plan_substeps([0.002, 0.0045], 1e-3, lambda step: ())
        >>> plan.segments, plan.order.tolist(), plan.partials[0].tolist()
        ([(2, 2), (1, 2)], [1, 0], [0])
    """
    n_full, rem = [], []
    for d in dt:
        q = d / h
        k = round(q)
        if k >= 1 and abs(q - k) <= DT_RTOL * q:
            n_full.append(int(k))
            rem.append(0.0)
        else:
            k = math.floor(q)
            n_full.append(int(k))
            rem.append(d - k * h)
    n_t = torch.tensor(n_full)
    order = torch.argsort(n_t, descending=True, stable=True)
    sorted_n = n_t[order].tolist()
    identity = bool((order == torch.arange(len(order))).all())
    # segments: run (n_i - n_{i+1}) steps on the prefix of elements with >= n_i steps
    segments = []
    distinct = sorted(set(sorted_n), reverse=True)
    for j, level in enumerate(distinct):
        nxt = distinct[j + 1] if j + 1 < len(distinct) else 0
        k = sum(1 for s in sorted_n if s >= level)
        if level - nxt > 0:
            segments.append((k, level - nxt))
    segments.reverse()  # widest prefix first: all elements step together first
    rem_sorted = [rem[i] for i in order.tolist()]
    pos = [p for p, r in enumerate(rem_sorted) if r > 0]
    partials = None
    if pos:
        per_elem = [coefficients(rem_sorted[p]) for p in pos]
        stacked = tuple(torch.stack(cs) for cs in zip(*per_elem, strict=True))
        partials = (torch.tensor(pos, dtype=torch.long, device=device), stacked)
    order_d = None if identity else order.to(device)
    inverse = None if identity else torch.argsort(order).to(device)
    return SubstepPlan(order_d, inverse, segments, partials)


def run_plan(
    u: torch.Tensor,
    forcing: torch.Tensor,
    plan: SubstepPlan,
    coeffs: tuple[torch.Tensor, ...],
    step: Step,
) -> torch.Tensor:
    """Integrate each row of ``u`` (real views ``[n, 2K]``) over its Δt, as ``plan`` says.

    Args:
        u (torch.Tensor): the Fourier coefficients before the decision.
        forcing (torch.Tensor): the forcing's, held over the decision.
        plan (SubstepPlan): from :func:`plan_substeps` for the rows' Δt.
        coeffs (tuple of torch.Tensor): the coefficients of a full step.
        step (callable): one ETDRK4 step, ``(u, forcing, coeffs) -> u``.

    Returns:
        The coefficients after the decision, in the rows' original order.
    """
    if plan.order is not None:
        u = u.index_select(0, plan.order)
        forcing = forcing.index_select(0, plan.order)
    for rows, n_steps in plan.segments:
        if rows == u.shape[0]:
            for _ in range(n_steps):
                u = step(u, forcing, coeffs)
        else:
            head, f_head = u[:rows], forcing[:rows]
            for _ in range(n_steps):
                head = step(head, f_head, coeffs)
            u = torch.cat([head, u[rows:]], 0)
    if plan.partials is not None:
        pos, c = plan.partials
        u = u.index_copy(0, pos, step(u.index_select(0, pos), forcing.index_select(0, pos), c))
    if plan.order is not None:
        u = u.index_select(0, plan.inverse)
    return u
