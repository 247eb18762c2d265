"""
A control loop that jitters, and commands that arrive late
===========================================================

At deployment a controller does not tick at exactly its rate, and its commands reach the
actuators late: inference takes tens of milliseconds, so for part of each interval the previous
command is still applied. :class:`~torchrl_tawm.VariableDtTransform` reproduces both on any
simulator it drives, and a time-aware model can account for them.

This tutorial shows the two on Pendulum: what the transform writes, what the simulator runs, and
how the planner is told.
"""

# %%
# Jitter: each decision runs for its own interval
# -----------------------------------------------
#
# With ``jitter=σ`` the sampler's Δt is the *nominal* one, the rate the controller asks for; each
# decision runs for ``nominal × (1 + σ ε)``, ``ε`` a standard normal truncated to ±2. The realized
# interval is written under ``"dt"``, the nominal one under ``"dt_nominal"``.
import matplotlib.pyplot as plt
import torch
from torchrl.envs import GymEnv, TransformedEnv
from torchrl.envs.utils import RandomPolicy

from torchrl_tawm import FixedDt, Latency, UniformDt, VariableDtTransform

env = TransformedEnv(GymEnv("Pendulum-v1"), VariableDtTransform(FixedDt(0.05), jitter=0.25))
env.set_seed(0)
td = env.rollout(200)
print("nominal:", td["dt_nominal"][0].item(), "s")
print(
    f"realized: {td['dt'].mean():.4f} ± {td['dt'].std():.4f} s, "
    f"range [{td['dt'].min():.4f}, {td['dt'].max():.4f}]"
)

# %%
# ``"dt"`` at a decision is the interval about to run, which a real controller does not know in
# advance: a world model trains on it, and the planner plans with the nominal one,
# ``TAWMPlanner(..., control_dt_key="dt_nominal")``.
#
# Latency: the previous action for ℓ, then the new one
# ----------------------------------------------------
#
# With ``latency`` each decision is two steps of the simulator: the action in force for ``ℓ``,
# then the new action for ``Δt - ℓ``. ``"latency"`` holds ``ℓ`` and ``"prev_action"`` the action
# in force when the interval starts (zero after a reset). Here ``ℓ`` is 60 % of each 50 ms
# interval.
late = TransformedEnv(
    GymEnv("Pendulum-v1"),
    VariableDtTransform(FixedDt(0.05), latency=Latency(0.6, relative=True)),
)
late.set_seed(0)
torch.manual_seed(0)
td = late.rollout(12, policy=RandomPolicy(late.action_spec))
print("ℓ:", td["latency"][0].item(), "s")
print("prev_action[1:] is action[:-1]:", bool((td["prev_action"][1:] == td["action"][:-1]).all()))

# %%
# The command the pendulum feels, against the one the controller sent: each new command takes
# effect 30 ms into its interval.
dt, ell = 0.05, td["latency"][0].item()
starts = torch.arange(len(td)) * dt
sent_t, sent_u, felt_t, felt_u = [], [], [], []
for start, previous, action in zip(starts, td["prev_action"], td["action"], strict=True):
    sent_t += [start, start + dt]
    sent_u += [action.item()] * 2
    felt_t += [start, start + ell, start + ell, start + dt]
    felt_u += [previous.item()] * 2 + [action.item()] * 2
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(sent_t, sent_u, label="sent at the decision", alpha=0.6)
ax.plot(felt_t, felt_u, label="applied by the simulator", linestyle="--")
ax.set(xlabel="simulated time (s)", ylabel="torque", title="A command 60 % of an interval late")
ax.legend(loc="upper right")
fig.tight_layout()

# %%
# The reward of a transition is the time-weighted mean of its two phases'. A latency may be
# fixed in seconds (``latency=0.02``), drawn per episode (``Latency(sampler)``), or at every
# decision (``per_step=True``); one that can reach a Δt the transform runs is refused:
try:
    VariableDtTransform(UniformDt(0.01, 0.2), latency=0.02)
except ValueError as err:
    print(err)

# %%
# A time-aware model can use what a fixed-Δt one cannot: ``TAWMLoss(latency=True)`` trains each
# transition as the dynamics applied twice, ``d(d(z, a_prev, ℓ), a, Δt - ℓ)``, and
# ``TAWMPlanner(latency=True)`` starts its search from the model's prediction of the state
# after ``ℓ`` under the action in force. ``make_tawm(latency=True)`` sets both; in the recipe,
# ``python examples/train.py timing.jitter=0.25 timing.latency=[0.1,0.75]`` trains with both
# and plans with them. :doc:`../transforms` has the details.
