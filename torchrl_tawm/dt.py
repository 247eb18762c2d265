"""Time steps (Δt): the log-time map, Δt validation and an episode's decisions.

This module imports nothing else from :mod:`torchrl_tawm`: every other piece
builds on it. The Δt samplers are :mod:`torchrl_tawm.samplers`.
"""

from __future__ import annotations

import math
from numbers import Real

import torch

__all__ = [
    "log_time",
    "check_dt",
    "check_seconds",
    "check_positive_int",
    "DT_RTOL",
    "same_dt",
    "episode_steps",
]

#: Relative slack for comparing a float32 Δt with a boundary or a multiple of a step:
#: float32 rounds to 6e-8 relative, and an episode's sum of Δt drifts further, so
#: 1e-6 tells a rounded value from a genuinely different one.
DT_RTOL = 1e-6


def same_dt(a: float, b: float) -> bool:
    """Whether two Δt in seconds are the same within :data:`DT_RTOL` (relative to the larger).

    Examples:
        >>> same_dt(0.05, float(torch.tensor(0.05))), same_dt(0.05, 0.1)
        (True, False)
    """
    return math.isclose(a, b, rel_tol=DT_RTOL)


#: The offset of the log-time map: ``log_time(dt) = max(0, log10(dt) + LOG_TIME_OFFSET)``.
LOG_TIME_OFFSET = 5.0


def log_time(dt: torch.Tensor | float) -> torch.Tensor:
    """The paper's log-time map ``τ(Δt) = max(0, log10(Δt) + 5)``: the span of one dynamics step.

    The TAWM dynamics advances the latent by ``τ(Δt) · d(z, a, Δt)`` (Euler), so
    ``τ`` is zero for ``dt <= 1e-5`` s (the dynamics is the identity there) and
    grows by one per decade of ``dt``. (The paper writes it ``τ``; it is named
    for what it is here, since TorchRL's ``tau`` is the Polyak coefficient.)

    Args:
        dt (torch.Tensor or float): time steps in seconds, all positive.

    Returns:
        A tensor with the shape (and floating dtype) of ``dt``.

    Examples:
        >>> import torch
        >>> from torchrl_tawm import log_time
        >>> log_time(torch.tensor([1e-6, 1e-5, 0.01, 1.0]))
        tensor([0., 0., 3., 5.])
    """
    dt = torch.as_tensor(dt)
    if not dt.is_floating_point():
        dt = dt.to(torch.get_default_dtype())
    return (torch.log10(dt) + LOG_TIME_OFFSET).clamp_min(0.0)


def is_vmapped(value: torch.Tensor) -> bool:
    """Whether ``value`` is a tensor batched by :func:`torch.vmap` (seen inside the vmapped function).

    Checks of values (``.item()``, a Python ``if`` on a tensor) cannot run there; the
    code that vmaps runs them on the stacked tensors first.

    Examples:
        >>> import torch
        >>> from torchrl_tawm.dt import is_vmapped
        >>> is_vmapped(torch.ones(2)), bool(torch.vmap(lambda x: torch.tensor(is_vmapped(x)))(torch.ones(2)).all())
        (False, True)
    """
    return isinstance(value, torch.Tensor) and torch._C._functorch.is_batchedtensor(value)


def check_dt(dt: torch.Tensor | float, name: str = "dt") -> torch.Tensor:
    """Check that every entry of ``dt`` is a finite, positive number of seconds.

    Args:
        dt (torch.Tensor or float): the time steps to check.
        name (str, optional): the name used in the error message. Defaults to ``"dt"``.

    Returns:
        ``dt`` as a tensor.

    Raises:
        TypeError: if ``dt`` is a tensor of integers or booleans, or a ``bool``:
            a time step is a floating-point number of seconds (``True`` is not one
            second). Python ``int`` values are accepted as seconds.
        ValueError: if an entry is NaN, infinite, zero or negative. The message
            names the offending value.

    Examples:
        >>> import torch
        >>> from torchrl_tawm import check_dt
        >>> check_dt(0.05)
        tensor(0.0500)
        >>> check_dt(torch.tensor([0.01, 0.0]), "eval_dts")
        Traceback (most recent call last):
            ...
        ValueError: eval_dts must be finite and positive (in seconds), got 0.0.
    """
    if isinstance(dt, bool) or (isinstance(dt, torch.Tensor) and not dt.is_floating_point()):
        dtype = type(dt).__name__ if isinstance(dt, bool) else dt.dtype
        raise TypeError(
            f"{name} must hold floating-point seconds, got {dtype}; cast it first, e.g. "
            f"{name}.float()."
        )
    dt = torch.as_tensor(dt)
    if not dt.is_floating_point():
        dt = dt.to(torch.get_default_dtype())
    # under torch.vmap a value check cannot run (``.item()``): the caller that vmaps
    # (StackedTAWM) checks the stacked values before it
    if dt.numel() == 0 or is_vmapped(dt):
        return dt
    low, high = torch.aminmax(dt)  # NaN propagates to both; one kernel on the common path
    if not (low.item() > 0 and high.item() < math.inf):
        bad = ~torch.isfinite(dt) | (dt <= 0)
        value = dt[bad].flatten()[0].item()
        raise ValueError(
            f"{name} must be finite and positive (in seconds), got {value!r}"
            f"{' among ' + str(int(bad.sum())) + ' bad entries' if bad.sum() > 1 else ''}."
        )
    return dt


def episode_steps(
    dt: float,
    max_time: float,
    min_steps: int | None = None,
    max_steps: int | None = None,
) -> int:
    """The decisions of an episode of ``max_time`` seconds at ``dt``: ``clip(ceil(T/Δt), min, max)``.

    This is the count :class:`~torchrl_tawm.VariableDtTransform` truncates at
    (the episode ends at the first decision whose elapsed time reaches
    ``max_time`` within :data:`DT_RTOL`), so a Δt that divides ``max_time`` up
    to rounding gives ``T/Δt`` decisions and any other one rounds up.

    Args:
        dt (float): the time step in seconds.
        max_time (float): the episode's physical duration in seconds.
        min_steps (int, optional): the least number of decisions. Defaults to ``None``.
        max_steps (int, optional): the most. Defaults to ``None``.

    Examples:
        >>> from torchrl_tawm.dt import episode_steps
        >>> episode_steps(0.05, 10.0), episode_steps(0.03, 10.0), episode_steps(0.5, 10.0, 100, 500)
        (200, 334, 100)
    """
    dt = float(check_dt(dt))
    steps = math.ceil(float(max_time) / dt * (1 - DT_RTOL))
    if min_steps is not None:
        steps = max(steps, int(min_steps))
    if max_steps is not None:
        steps = min(steps, int(max_steps))
    return steps


def check_real(name: str, value: float, expected: str) -> float:
    """``value`` as a float, refused unless it is a real number (``bool`` and strings included).

    ``float()`` would take ``"0.1"`` and ``True``: a setting read from text or a flag passed
    in the wrong place would run as a number.

    Raises:
        TypeError: naming the argument, the value and its type, and ``expected``.

    Examples:
        >>> from torchrl_tawm.dt import check_real
        >>> check_real("jitter", 0.1, "the relative spread of Δt")
        0.1
        >>> check_real("jitter", "0.1", "the relative spread of Δt")
        Traceback (most recent call last):
            ...
        TypeError: jitter must be a real number (the relative spread of Δt), got '0.1' (str).
    """
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(
            f"{name} must be a real number ({expected}), got {value!r} ({type(value).__name__})."
        )
    return float(value)


def check_seconds(name: str, value: float) -> float:
    """A scalar duration (a Δt bound, a reference Δt) as a float, checked finite and positive.

    Raises:
        TypeError: if ``value`` is not a real number (``bool`` included).
        ValueError: if it is not finite or not positive; the message names it.

    Examples:
        >>> from torchrl_tawm.dt import check_seconds
        >>> check_seconds("dt_min", 0.01)
        0.01
    """
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(f"{name} must be a real number of seconds, got {value!r}.")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}.")
    if value <= 0:
        raise ValueError(f"{name} must be positive (in seconds), got {value!r}.")
    return value


def check_positive_int(name: str, value: int) -> int:
    """A count (steps, sizes, repeats) checked to be a positive ``int``, ``bool`` refused.

    Raises:
        ValueError: if it is not a positive integer; the message names it.

    Examples:
        >>> from torchrl_tawm.dt import check_positive_int
        >>> check_positive_int("plan_steps", 2)
        2
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}.")
    return value
