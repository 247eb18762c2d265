"""Environments ready for the Δt transform: the PDE tasks and (with the extras) Meta-World and DMC.

The factories share one contract::

    make_pde_env(task, num_envs=1, device="cpu", *, seed=None, default_dt=None, **physics)
    make_metaworld_env(task, *, seed=None, device=None, action_repeat=2)  # envs.metaworld
    make_dmc_env(domain, task, *, seed=None, device=None)                  # envs.dmc

All return the bare simulator as a TorchRL :class:`~torchrl.envs.EnvBase`: no Δt
transform, no ``"dt"`` entry, no :class:`~torchrl.envs.StepCounter` and no episode limit.
``seed``, when given, seeds the environment (as ``env.set_seed(seed)``). The caller adds
:class:`~torchrl_tawm.VariableDtTransform`, whose ``adapter="auto"`` picks the family's
adapter (an :class:`~torchrl_tawm.adapters.AttributeAdapter` on a PDE's ``sample_time``,
:class:`~torchrl_tawm.envs.metaworld.MetaWorldDtAdapter` on Meta-World,
:class:`~torchrl_tawm.envs.dmc.DMControlDtAdapter` on DMC) and refuses a
sampler whose range that adapter cannot honour, and the paper's episode limit:

- PDEs: ``VariableDtTransform(sampler, max_time=PDE_EPISODE_TIME,
  min_steps=PDE_EPISODE_MIN_STEPS, max_steps=PDE_EPISODE_MAX_STEPS)`` (10 s, clipped to
  [100, 500] decisions: :func:`episode_steps`);
- Meta-World: ``VariableDtTransform(sampler, max_steps=EPISODE_DECISIONS)`` (100 decisions,
  :data:`torchrl_tawm.envs.metaworld.EPISODE_DECISIONS`);
- DMC: ``VariableDtTransform(sampler, max_time=default_episode_time(domain, task))``
  (dm_control's own episode length in seconds, 10 s for cartpole: its time limit, a count of
  control steps, is lifted).

Each family is a :class:`~torchrl_tawm.SimulatorFamily` its module registers (see
:mod:`torchrl_tawm.simulators`), which ``adapter="auto"`` and the recipe's ``env.kind`` read:
``gym`` and ``gym-mujoco`` (:mod:`torchrl_tawm.envs.gym`: Gymnasium's classic control and
MuJoCo environments), ``pde`` (:class:`~torchrl_tawm.envs.pde.family.PDEFamily`), ``metaworld``
and ``dmc``.

:mod:`torchrl_tawm.envs.metaworld` needs the ``metaworld`` extra and is imported on its
own. :mod:`torchrl_tawm.envs.dmc` needs the ``dmc`` extra; its public names
(``make_dmc_env``, ``DMControlDtAdapter``, ``default_control_timestep``, ...) can also be
imported from here, which imports dm_control on first use only (they are not in ``__all__``,
so ``from torchrl_tawm.envs import *`` works without the extra).

Examples:
    >>> from torchrl.envs import TransformedEnv
    >>> from torchrl_tawm import FixedDt, VariableDtTransform
    >>> from torchrl_tawm.envs import (
    ...     PDE_EPISODE_MAX_STEPS, PDE_EPISODE_MIN_STEPS, PDE_EPISODE_TIME, episode_steps,
    ...     make_pde_env,
    ... )
    >>> base = make_pde_env("burgers", num_envs=2, seed=0, integration_time=1e-3)
    >>> "dt" in base.observation_spec.keys()
    False
    >>> env = TransformedEnv(
    ...     base,
    ...     VariableDtTransform(
    ...         FixedDt(0.05),
    ...         max_time=PDE_EPISODE_TIME,
    ...         min_steps=PDE_EPISODE_MIN_STEPS,
    ...         max_steps=PDE_EPISODE_MAX_STEPS,
    ...     ),
    ... )
    >>> td = env.rollout(1000)
    >>> td.shape[-1] == episode_steps(0.05) == 200, bool(td["next", "truncated"][:, -1].all())
    (True, True)
"""

from torchrl_tawm.envs.gym import GymnasiumFamily, GymnasiumMuJoCoFamily
from torchrl_tawm.envs.pde import (
    PDE_EPISODE_MAX_STEPS,
    PDE_EPISODE_MIN_STEPS,
    PDE_EPISODE_TIME,
    PDE_TASKS,
    AllenCahnEnv,
    BurgersEnv,
    PDEControlEnv,
    PDEFamily,
    SpectralPDEEnv,
    WaveEnv,
    episode_steps,
    make_pde_env,
)

__all__ = [
    "GymnasiumFamily",
    "GymnasiumMuJoCoFamily",
    "PDE_TASKS",
    "PDE_EPISODE_TIME",
    "PDE_EPISODE_MIN_STEPS",
    "PDE_EPISODE_MAX_STEPS",
    "AllenCahnEnv",
    "BurgersEnv",
    "PDEControlEnv",
    "PDEFamily",
    "SpectralPDEEnv",
    "WaveEnv",
    "episode_steps",
    "make_pde_env",
]

# torchrl_tawm.envs.dmc's names, imported on first use: `import torchrl_tawm.envs` must not
# import dm_control (an extra).
_DMC_NAMES = frozenset(
    {
        "ACTION_REPEAT",
        "TRAIN_DT_FACTORS",
        "EVAL_DT_FACTORS",
        "DMControlDtAdapter",
        "DMControlFamily",
        "FlatDMControlEnv",
        "make_dmc_env",
        "physics_timestep",
        "default_control_timestep",
        "default_episode_time",
        "recipe_dts",
    }
)


def __getattr__(name: str):
    if name in _DMC_NAMES:
        from torchrl_tawm.envs import dmc

        return getattr(dmc, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_DMC_NAMES})
