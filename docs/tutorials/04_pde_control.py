"""
PDE control as batched torch environments
=========================================

TAWM's PDE tasks are control-gym's Burgers, Allen-Cahn and Wave equations on a periodic 1-D
domain: 8 actuators, 10 noisy sensors, a quadratic cost. :mod:`torchrl_tawm.envs.pde` writes them
in torch as native TorchRL environments: batched (``batch_size=[N]``), on any device, and with a
sample time Δt *per batch element*, read at every step. One environment can therefore run N
equations at N different control rates in one call.
"""

# %%
# Building one
# ------------
#
# :func:`~torchrl_tawm.envs.pde.make_pde_env` builds a task by name and returns the bare
# simulator: no Δt transform, no episode limit. ``integration_time`` (the solver step ``h``) is
# a physics argument; this page passes a coarse one so that it runs in seconds.
import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from torchrl_tawm.envs.pde import PDE_TASKS, make_pde_env

print(list(PDE_TASKS))
burgers = make_pde_env("burgers", num_envs=4, seed=0, integration_time=1e-3)
print(burgers.batch_size, burgers.observation_spec["observation"].shape, burgers.action_spec.shape)
print("sample time per element:", burgers.sample_time.squeeze(-1))
check_env_specs(burgers)

# %%
# A Δt per element
# ----------------
#
# :class:`~torchrl_tawm.VariableDtTransform` on a batched PDE environment draws one Δt per
# element at every reset and sets it through the environment's ``sample_time`` (the adapter
# ``"auto"`` picks). The episodes follow the paper: 10 s of physical time, clipped to
# [100, 500] decisions, which the three constants of the package spell out.
from torchrl_tawm import LogUniformDt, VariableDtTransform
from torchrl_tawm.envs.pde import (
    PDE_EPISODE_MAX_STEPS,
    PDE_EPISODE_MIN_STEPS,
    PDE_EPISODE_TIME,
    episode_steps,
)

env = TransformedEnv(
    burgers,
    VariableDtTransform(
        LogUniformDt(0.02, 0.1),
        max_time=PDE_EPISODE_TIME,
        min_steps=PDE_EPISODE_MIN_STEPS,
        max_steps=PDE_EPISODE_MAX_STEPS,
    ),
)
env.set_seed(0)
td = env.rollout(4)
print(td.shape)  # [elements, decisions]
print("Δt per element:", td["dt"][:, 0].squeeze(-1))
print("the environment's sample times:", burgers.sample_time.squeeze(-1))

# %%
# Each element's episode ends after ``episode_steps(Δt)`` decisions, at the first step where
# 10 s have passed (but not before 100 decisions nor after 500). On the Wave equation, whose
# steps are cheap, a rollout runs until the first element's episode is truncated:
from torchrl_tawm import ChoiceDt, FixedDt

wave_env = TransformedEnv(
    make_pde_env("wave", num_envs=3, seed=0),
    VariableDtTransform(
        ChoiceDt([0.02, 0.05, 0.2], seed=0),
        max_time=PDE_EPISODE_TIME,
        min_steps=PDE_EPISODE_MIN_STEPS,
        max_steps=PDE_EPISODE_MAX_STEPS,
    ),
)
wave_env.set_seed(0)
rollout = wave_env.rollout(1000)
dts = [round(float(dt), 3) for dt in rollout["dt"][:, 0]]
print("Δt:", dts, "-> episode lengths", [episode_steps(dt) for dt in dts])
print(
    "rollout stopped after",
    rollout.shape[-1],
    "decisions; truncated:",
    rollout["next", "truncated"][:, -1].squeeze(-1).tolist(),
)

# %%
# The cost, and the other two equations
# -------------------------------------
#
# The reward is ``-(xᵀQx + aᵀRa)`` on the state after the step. Allen-Cahn is integrated like
# Burgers (ETDRK4 in Fourier space); time-averaged over an episode, the reward of the zero
# controller is the reference a learned one has to beat, and a random controller does worse.
allen_cahn = TransformedEnv(
    make_pde_env("allen_cahn", num_envs=4, seed=0), VariableDtTransform(FixedDt(0.05))
)
zero_action = allen_cahn.action_spec.zero()
for name, policy in (("zero", lambda td: td.set("action", zero_action)), ("random", None)):
    allen_cahn.set_seed(0)  # the same initial states for both controllers
    rollout = allen_cahn.rollout(50, policy)
    print(f"{name:>6} action: time-averaged reward {rollout['next', 'reward'].mean():.2f}")

# %%
# Wave is linear and advanced with its exact propagator ``expm(L Δt)``, computed once per
# distinct Δt and cached, so that a batch at several control rates costs one matrix product
# per rate.
wave = make_pde_env("wave", num_envs=3, seed=0)
env = TransformedEnv(wave, VariableDtTransform(LogUniformDt(0.01, 0.5)))
env.set_seed(1)
td = env.rollout(5)
print("Δt:", [round(float(dt), 3) for dt in td["dt"][:, 0]])
print("reward at the last step:", [round(float(r), 1) for r in td["next", "reward"][:, -1]])

# %%
# Δt as data
# ----------
#
# The environment also reads ``"dt"`` from the tensordict passed to ``reset``, so a caller that
# wants particular control rates per element can pass them directly, without a sampler:
td = wave.reset(wave.reset().set("dt", torch.tensor([[0.01], [0.1], [1.0]])))
print("wave sample times:", wave.sample_time.squeeze(-1))
td = wave.rand_step(td)
print(td["next", "observation"].shape)
