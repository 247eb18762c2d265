"""How a recipe process uses the CPU and its random numbers: threads, denormals, seeds."""

from __future__ import annotations

import random

import numpy as np
import torch

#: presets whose operations are too small to gain from several threads: the ``cpu``
#: recipe on Pendulum ran 21.0-23.4 steps/s on one thread and 13.5-18.4 on two (2 cores)
SINGLE_THREAD_PRESETS = ("tiny", "cpu")


def configure_torch(threads: int | None, preset: str | None = None) -> None:
    """Threads per process, and denormal floats flushed to zero.

    ``threads=None`` means one thread for :data:`SINGLE_THREAD_PRESETS` and torch's
    default otherwise.

    A model whose pre-activations reach about -87 makes ``exp`` underflow to denormals
    (Mish and softmax compute it), and x86 arithmetic on denormals is 15-30x slower:
    a Δt sweep was seen to stall on them. Flushing them changes values below 1e-38 only.
    """
    if threads is None and preset in SINGLE_THREAD_PRESETS:
        threads = 1
    if threads:
        torch.set_num_threads(int(threads))
    torch.set_flush_denormal(True)


def seed_everything(seed: int) -> None:
    """Seed Python's, NumPy's and torch's global generators of this process."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
