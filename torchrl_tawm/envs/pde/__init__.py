"""control-gym's PDE control tasks as batched TorchRL environments.

Burgers, Allen-Cahn and Wave on a periodic 1-D domain, with the physics and
defaults of `control-gym <https://github.com/xiangyuan-zhang/controlgym>`_ 1.0.0
(8 actuators, 10 noisy sensors, quadratic cost), written in torch:

- batched (``batch_size=[N]``) and on any device;
- each batch element has its own sample time Δt (:attr:`PDEControlEnv.sample_time`),
  read at every step;
- Burgers and Allen-Cahn are integrated with ETDRK4 in Fourier space with 3/2
  anti-aliasing (:mod:`~torchrl_tawm.envs.pde.etdrk4`); a Δt that is not a multiple of
  the integration step ``h`` is integrated as ``floor(Δt / h)`` steps plus one partial
  step, and a Δt that is a multiple within rounding (:data:`~torchrl_tawm.dt.DT_RTOL`,
  which covers float32-rounded values) takes exactly ``round(Δt / h)`` steps
  (control-gym's ``int(Δt // h)`` drops a step for, e.g., Δt = 0.01 with h = 1e-4);
- Wave is advanced with its exact propagator ``expm(L Δt)``, computed per distinct
  Δt and cached (control-gym computes it once at construction, so a later change of
  its sample time has no effect on its physics).

The modules, each importing only those before it:

- :mod:`~torchrl_tawm.envs.pde.etdrk4`: the ETDRK4 scheme;
- :mod:`~torchrl_tawm.envs.pde.base`: :class:`PDEControlEnv`; :mod:`~torchrl_tawm.envs.pde.spectral`: :class:`SpectralPDEEnv`;
- :mod:`~torchrl_tawm.envs.pde.burgers`, :mod:`~torchrl_tawm.envs.pde.allen_cahn`,
  :mod:`~torchrl_tawm.envs.pde.wave`: one equation each;
- :mod:`~torchrl_tawm.envs.pde.factory`: :func:`make_pde_env`, :data:`PDE_TASKS` and the
  paper's episode lengths (:func:`episode_steps`);
- :mod:`~torchrl_tawm.envs.pde.family`: :class:`~torchrl_tawm.envs.pde.family.PDEFamily`, the
  ``pde`` simulator family (registered on import: ``adapter="auto"`` and the recipe read it).

Of the rest of :mod:`torchrl_tawm`, only :mod:`torchrl_tawm.dt` is imported, and
:mod:`torchrl_tawm.adapters` and :mod:`torchrl_tawm.simulators` by the family.
"""

from torchrl_tawm.envs.pde.allen_cahn import AllenCahnEnv
from torchrl_tawm.envs.pde.base import PDEControlEnv
from torchrl_tawm.envs.pde.burgers import BurgersEnv
from torchrl_tawm.envs.pde.factory import (
    PDE_EPISODE_MAX_STEPS,
    PDE_EPISODE_MIN_STEPS,
    PDE_EPISODE_TIME,
    PDE_TASKS,
    episode_steps,
    make_pde_env,
)
from torchrl_tawm.envs.pde.family import PDEFamily
from torchrl_tawm.envs.pde.spectral import SpectralPDEEnv
from torchrl_tawm.envs.pde.wave import WaveEnv

__all__ = [
    "PDEControlEnv",
    "SpectralPDEEnv",
    "BurgersEnv",
    "AllenCahnEnv",
    "WaveEnv",
    "PDEFamily",
    "make_pde_env",
    "episode_steps",
    "PDE_TASKS",
    "PDE_EPISODE_TIME",
    "PDE_EPISODE_MIN_STEPS",
    "PDE_EPISODE_MAX_STEPS",
]
