"""
Run any TorchRL environment at a varying Δt
============================================

A world model that is told the time step can be trained on many control rates and used
at another. The first piece is the environment side: :class:`~torchrl_tawm.VariableDtTransform`
draws a time step Δt per episode from a *sampler*, makes the simulator honour it through an
*adapter*, and writes it under ``"dt"`` so that every transition carries the Δt it was
collected at.

This tutorial covers the samplers, the transform, the adapters that ship with the package,
episodes measured in physical time, and how to write an adapter for a simulator of your own.
"""

# %%
# Samplers: where Δt comes from
# -----------------------------
#
# A sampler draws time steps in seconds. Each owns a :class:`torch.Generator`, so a seeded
# sampler gives the same draws every time. The paper draws Δt log-uniformly (the Pendulum recipe
# draws it uniformly, see the decisions page); :class:`~torchrl_tawm.FixedDt` is what an
# evaluation at one Δt uses.
import torch

from torchrl_tawm import ChoiceDt, FixedDt, LogUniformDt, PiecewiseConstantSchedule, UniformDt

print(LogUniformDt(0.01, 0.2, seed=0).sample((5,)))
print(UniformDt(0.01, 0.2, seed=0).sample((5,)))
print(ChoiceDt([0.01, 0.05, 0.1], seed=0).sample((5,)))
print(FixedDt(0.05).sample((2,)))

# %%
# A schedule widens the range as training goes on: the transform tells the sampler how
# many steps it has run at every reset.
schedule = PiecewiseConstantSchedule({0: 0.02, 1000: 0.05, 2000: 0.2})
sampler = LogUniformDt(0.01, 0.2, schedule=schedule, seed=0)
for progress in (0, 1500, 5000):
    sampler.set_progress(progress)
    print(progress, "steps: Δt up to", sampler.high, "s, a draw:", float(sampler.sample()))

# %%
# The transform
# -------------
#
# :class:`~torchrl_tawm.VariableDtTransform` goes on any TorchRL environment. Gymnasium's
# Pendulum integrates ``dt`` seconds per step, so the transform sets that attribute; the
# adapter is picked from the environment (``adapter="auto"``). The environment is built with
# ``max_episode_steps`` raised, because Gymnasium's ``TimeLimit`` counts *decisions* (200 for
# Pendulum) and would end an episode at Δt = 0.01 s after 2 s.
from torchrl.envs import GymEnv, StepCounter, TransformedEnv

from torchrl_tawm import VariableDtTransform

env = TransformedEnv(
    GymEnv("Pendulum-v1", max_episode_steps=100_000),
    VariableDtTransform(LogUniformDt(0.01, 0.2), max_time=10.0),
)
env.append_transform(StepCounter())
env.set_seed(0)  # seeds the simulator and the sampler

# %%
# ``"dt"`` is part of the observation spec (float32, shape ``[*batch, 1]``, seconds), at the
# root of a reset and under ``"next"`` after every step:
dt_spec = env.observation_spec["dt"]
print(type(dt_spec).__name__, dt_spec.shape, dt_spec.dtype, dt_spec.space.low, dt_spec.space.high)
td = env.rollout(3)
print(td["dt"].squeeze(-1), td["next", "dt"].squeeze(-1))
print(env.transform[0])

# %%
# Episodes in physical time
# -------------------------
#
# ``max_time=10.0`` truncates each episode at the first step where 10 s of simulated time
# have passed, whatever the Δt: 1000 decisions at 0.01 s, 50 at 0.2 s. Here are three
# episodes run one after the other, each with its own Δt:
rollout = env.rollout(3000, break_when_any_done=False)
ends = rollout["next", "done"].squeeze(-1).nonzero().squeeze(-1)
start = 0
for end in ends.tolist()[:3]:
    dt = float(rollout["dt"][start])
    steps = end - start + 1
    print(f"Δt = {dt:.4f} s: {steps} decisions, {steps * dt:.2f} s of physical time")
    start = end + 1

# %%
# To evaluate at one Δt, set it: the next reset starts at that rate and keeps it.
env.transform[0].set_dt(0.1)
print(env.rollout(1000).shape)  # 100 decisions of 0.1 s

# %%
# ``min_steps`` and ``max_steps`` clip the length in decisions,
# ``clip(ceil(max_time / Δt), min_steps, max_steps)``, as TAWM's PDE episodes are
# (:func:`torchrl_tawm.dt.episode_steps` computes it), and ``per_step=True`` draws a new Δt at
# every step instead of every episode (irregular sampling).
from torchrl_tawm.dt import episode_steps

print([episode_steps(dt, 10.0, 100, 500) for dt in (0.01, 0.05, 0.2)])

# %%
# Adapters: how Δt reaches the simulator
# --------------------------------------
#
# The adapter ``"auto"`` picked for Pendulum sets an attribute:
print(env.transform[0].adapter)

# %%
# MuJoCo environments (Gymnasium's, DeepMind Control's, Meta-World's) get
# :class:`~torchrl_tawm.MuJoCoSubstepAdapter`: it keeps the model's stable timestep ``h`` and
# runs ``floor(Δt / (frame_skip·h))`` sub-steps plus one at the remainder, so that one decision
# spans exactly Δt while the integration stays stable.
hopper = TransformedEnv(GymEnv("Hopper-v5"), VariableDtTransform(FixedDt(0.013)))
print(hopper.rollout(2)["next", "dt"].squeeze(-1))
print(hopper.transform.adapter)

# %%
# An adapter refuses what it cannot honour instead of clamping it, and says why. Pendulum's
# attribute takes any Δt in ``[1e-4, 1]`` s by default:
try:
    TransformedEnv(GymEnv("Pendulum-v1"), VariableDtTransform(FixedDt(2.0))).reset()
except ValueError as err:
    print(err)

# %%
# Writing an adapter for your own simulator
# -----------------------------------------
#
# Take a simulator that only advances in whole solver steps of ``h`` seconds: a damped
# oscillator written as a TorchRL environment, whose decision runs ``substeps`` solver steps.
# A Δt must then be a whole number of solver steps.
from tensordict import TensorDict
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase


class Oscillator(EnvBase):
    """``x'' = -x - 0.1 x' + u``, integrated with semi-implicit Euler steps of ``h`` seconds."""

    h = 0.005

    def __init__(self):
        super().__init__(batch_size=())
        self.substeps = 10  # one decision: 10 solver steps, 0.05 s
        self.observation_spec = Composite(observation=Unbounded(2))
        self.action_spec = Bounded(-1.0, 1.0, shape=(1,))
        self.reward_spec = Unbounded(1)

    def _reset(self, tensordict):
        self.state = torch.tensor([1.0, 0.0])
        return TensorDict(observation=self.state.clone())

    def _step(self, tensordict):
        x, v = self.state
        for _ in range(self.substeps):
            v = v + self.h * (-x - 0.1 * v + tensordict["action"][0])
            x = x + self.h * v
        self.state = torch.stack([x, v])
        return TensorDict(
            observation=self.state.clone(),
            reward=-(x**2).reshape(1),
            done=torch.zeros(1, dtype=torch.bool),
        )

    def _set_seed(self, seed):
        return seed


# %%
# An adapter subclasses :class:`~torchrl_tawm.DtAdapter`: :meth:`~torchrl_tawm.DtAdapter.bind`
# attaches it to the base environment (the default finds the simulator: for a native TorchRL
# environment, the environment itself), ``low`` and ``high`` give the range it honours, and
# :meth:`~torchrl_tawm.DtAdapter.apply` makes the next decisions span Δt. A Δt that is not a
# whole number of solver steps is refused, naming the value and the fix.
from torchrl_tawm import DtAdapter


class SubstepCountAdapter(DtAdapter):
    name = "substeps"

    @property
    def low(self):
        return self.sim.h

    @property
    def high(self):
        return 1000 * self.sim.h

    def apply(self, dt, mask=None):
        steps = dt / self.sim.h
        if not torch.allclose(steps, steps.round(), rtol=0, atol=1e-3):
            raise ValueError(
                f"dt={dt.flatten()[0].item()!r} s is not a whole number of solver steps of "
                f"{self.sim.h} s; draw Δt from ChoiceDt over multiples of h."
            )
        self.sim.substeps = int(steps.round().flatten()[0])


oscillator = TransformedEnv(
    Oscillator(),
    VariableDtTransform(ChoiceDt([0.01, 0.05, 0.1], seed=0), adapter=SubstepCountAdapter()),
)
for _ in range(3):
    td = oscillator.rollout(4)
    print(f"Δt = {float(td['dt'][0]):.2f} s -> {oscillator.base_env.substeps} solver steps")

# %%
# Passing the instance works for one environment. To have ``adapter="auto"`` pick it, give the
# class an ``auto_priority`` and a ``detect`` classmethod. A whole simulator family (its adapter,
# factory, checkpoint state and clock) is a :class:`~torchrl_tawm.SimulatorFamily` that its module
# registers, as :mod:`torchrl_tawm.envs.metaworld` and :mod:`torchrl_tawm.envs.dmc` do.
#
# Batched environments
# --------------------
#
# In a :class:`~torchrl.envs.SerialEnv` or :class:`~torchrl.envs.ParallelEnv` the transform goes
# inside each worker, where the simulator is; each worker draws its own Δt (seeded ``seed``,
# ``seed + 1``, ...).
from torchrl.envs import SerialEnv

batched = SerialEnv(
    2,
    lambda: TransformedEnv(
        GymEnv("Pendulum-v1"), VariableDtTransform(LogUniformDt(0.01, 0.2), max_time=1.0)
    ),
)
batched.set_seed(0)
print(batched.rollout(2)["dt"][:, 0].squeeze(-1))
batched.close()
