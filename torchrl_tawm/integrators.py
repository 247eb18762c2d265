"""Integrators of the TAWM latent dynamics: pure functions of ``(d, z, a, dt)``.

Each integrator advances a latent state ``z`` under an action ``a`` held fixed
for a time step ``dt``, given the increment network ``d(z, a, dt)``. The span
of one step is ``tau(dt)``, passed in as a function so that this module
imports nothing else of :mod:`torchrl_tawm` (the world model passes
:func:`torchrl_tawm.log_time`, the paper's ``τ``; a test may pass ``lambda dt: dt`` to recover the
ordinary ODE step).

- :func:`euler`: ``z + tau(dt) * d(z, a, dt)``, one evaluation of ``d``.
- :func:`rk4`: the paper's fourth-order scheme, six evaluations of ``d`` (the
  half steps use fresh evaluations at ``dt / 2`` and span ``tau(dt / 2)``).
- :func:`rk4_classic`: the textbook fourth-order Runge-Kutta step, four
  evaluations of ``d``, half steps spanning ``tau(dt) / 2``.
- :func:`none`: ``d(z, a, dt)`` is the next state itself (plain TD-MPC2).
"""

from __future__ import annotations

from collections.abc import Callable

import torch

__all__ = [
    "DEFAULT_INTEGRATOR",
    "INTEGRATORS",
    "euler",
    "get_integrator",
    "none",
    "rk4",
    "rk4_classic",
]

Increment = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
Span = Callable[[torch.Tensor], torch.Tensor]


def none(
    d: Increment, z: torch.Tensor, a: torch.Tensor, dt: torch.Tensor, *, tau: Span
) -> torch.Tensor:
    """No integration: the network's output is the next latent (plain TD-MPC2).

    Examples:
        >>> import torch
        >>> from torchrl_tawm.integrators import none
        >>> d = lambda z, a, dt: 2 * z
        >>> none(d, torch.ones(3), torch.zeros(1), torch.ones(1), tau=lambda dt: dt)
        tensor([2., 2., 2.])
    """
    return d(z, a, dt)


def euler(
    d: Increment, z: torch.Tensor, a: torch.Tensor, dt: torch.Tensor, *, tau: Span
) -> torch.Tensor:
    """One explicit Euler step: ``z + tau(dt) * d(z, a, dt)``.

    Args:
        d (callable): the increment ``d(z, a, dt) -> tensor shaped like z``.
        z (torch.Tensor): latent states, ``[*batch, latent_dim]``.
        a (torch.Tensor): actions, ``[*batch, action_dim]``.
        dt (torch.Tensor): time steps in seconds, ``[*batch, 1]``.

    Keyword Args:
        tau (callable): the span of a step of ``dt``.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.integrators import euler
        >>> d = lambda z, a, dt: -z
        >>> euler(d, torch.ones(2), torch.zeros(1), torch.tensor([0.1]), tau=lambda dt: dt)
        tensor([0.9000, 0.9000])
    """
    return z + tau(dt) * d(z, a, dt)


def rk4(
    d: Increment, z: torch.Tensor, a: torch.Tensor, dt: torch.Tensor, *, tau: Span
) -> torch.Tensor:
    """The paper's fourth-order step (six evaluations of ``d``, action held fixed).

    .. code-block:: text

        k1 = d(z,  a, dt)
        z1 = z + d(z,  a, dt/2) * tau(dt/2);   k2 = d(z1, a, dt)
        z2 = z + d(z1, a, dt/2) * tau(dt/2);   k3 = d(z2, a, dt)
        z3 = z + k3 * tau(dt);                 k4 = d(z3, a, dt)
        z' = z + tau(dt) / 6 * (k1 + 2 k2 + 2 k3 + k4)

    With ``tau(dt) = dt`` and a ``d`` that ignores ``dt`` this is the textbook
    step; with TAWM's log-time ``tau``, ``tau(dt/2) = tau(dt) - log10(2)``.

    Takes the arguments of :func:`euler`.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.integrators import rk4
        >>> d = lambda z, a, dt: -z
        >>> rk4(d, torch.ones(1), torch.zeros(1), torch.tensor([0.1]), tau=lambda dt: dt)
        tensor([0.9048])
    """
    span = tau(dt)
    half_dt = dt / 2
    half_span = tau(half_dt)
    k1 = d(z, a, dt)
    z1 = z + d(z, a, half_dt) * half_span
    k2 = d(z1, a, dt)
    z2 = z + d(z1, a, half_dt) * half_span
    k3 = d(z2, a, dt)
    z3 = z + k3 * span
    k4 = d(z3, a, dt)
    return z + span / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4_classic(
    d: Increment, z: torch.Tensor, a: torch.Tensor, dt: torch.Tensor, *, tau: Span
) -> torch.Tensor:
    """The textbook fourth-order Runge-Kutta step over a span ``tau(dt)`` (four evaluations).

    Takes the arguments of :func:`euler`.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.integrators import rk4_classic
        >>> d = lambda z, a, dt: -z
        >>> rk4_classic(d, torch.ones(1), torch.zeros(1), torch.tensor([0.1]), tau=lambda dt: dt)
        tensor([0.9048])
    """
    span = tau(dt)
    k1 = d(z, a, dt)
    k2 = d(z + span / 2 * k1, a, dt)
    k3 = d(z + span / 2 * k2, a, dt)
    k4 = d(z + span * k3, a, dt)
    return z + span / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


#: The integrators by name, as accepted by :func:`get_integrator`.
INTEGRATORS: dict[str, Callable[..., torch.Tensor]] = {
    "none": none,
    "euler": euler,
    "rk4": rk4,
    "rk4_classic": rk4_classic,
}


#: The integrator of a time-aware model unless told otherwise (Euler was the paper's best on
#: most Meta-World tasks; RK4 on the PDEs).
DEFAULT_INTEGRATOR = "euler"


def get_integrator(name: str) -> Callable[..., torch.Tensor]:
    """Return the integrator called ``name``.

    Raises:
        ValueError: for an unknown name; the message lists the valid ones.

    Examples:
        >>> from torchrl_tawm.integrators import get_integrator
        >>> get_integrator("euler").__name__
        'euler'
    """
    try:
        return INTEGRATORS[name]
    except (KeyError, TypeError):
        raise ValueError(
            f"Unknown integrator {name!r}; expected one of {sorted(INTEGRATORS)}."
        ) from None
