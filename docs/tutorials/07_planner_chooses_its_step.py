"""
A planner that chooses how long each action lasts
=================================================

A time-aware model predicts a step of any length, so the control rate need not be fixed by
hand: the planner can choose how long to hold each action. Two pieces do it:
``VariableDtTransform(policy_dt=True)`` runs each decision for the Δt the policy leaves under
``"dt"``, and ``TAWMPlanner(durations=DurationSearch(...))`` searches over each step's duration
next to its action.

This page shows both on Pendulum with a tiny model trained for a moment on random actions, so
that it runs in seconds: the numbers show how to read the trade-off between return and
decisions, not how a trained model makes it (:doc:`../transforms`, "Intervals the policy
chooses", has the details).
"""

# %%
# An environment that runs the policy's Δt
# ----------------------------------------
#
# With ``policy_dt=True`` the sampler gives each episode's first Δt; after that each decision
# runs for what the policy writes under ``"dt"`` next to its action, within the sampler's range.
import torch
from torchrl.envs import (
    ActionScaling,
    Compose,
    DoubleToFloat,
    GymEnv,
    InitTracker,
    SerialEnv,
    TransformedEnv,
)

from torchrl_tawm import LogUniformDt, VariableDtTransform


def pendulum(sampler=None, **kwargs):
    """Pendulum with actions in [-1, 1] and episodes of 2 s of simulated time."""
    sampler = LogUniformDt(0.02, 0.2) if sampler is None else sampler
    return TransformedEnv(
        GymEnv("Pendulum-v1", max_episode_steps=10**9),
        Compose(ActionScaling(), VariableDtTransform(sampler, max_time=2.0, **kwargs)),
    )


env = pendulum(policy_dt=True)
env.set_seed(0)
td = env.reset()
td["action"] = torch.zeros(1)
td["dt"] = torch.tensor([0.15])  # the policy's choice
td = env.step(td)
print("ran", td["next", "dt"].item(), "s; the simulator's dt:", env.base_env._env.unwrapped.dt)

# %%
# A choice outside the range is refused, never clamped:
td = env.reset()
td["action"], td["dt"] = torch.zeros(1), torch.tensor([0.5])
try:
    env.step(td)
except ValueError as err:
    print(err)

# %%
# A planner that searches over durations
# --------------------------------------
#
# :class:`~torchrl_tawm.DurationSearch` maps one more search coordinate per planning step onto
# ``[low, high]``, log-uniformly. Plans whose steps last differently are compared by their
# return in time: each step's predicted reward times ``Δt / ref``, discounted by
# ``γ^(Δt / ref)``, with ``ref`` the Δt at which the model's discount is one decision's (here
# 0.05 s, the Pendulum recipe's default). ``decision_cost`` charges each decision: the
# objective "return minus c × decisions".
from torchrl_tawm import DurationSearch, FixedDt, make_tawm, run_episodes

torch.manual_seed(0)
parts = make_tawm(pendulum(), preset="tiny", integrator="euler", episode_length=200)
planner = parts.planner

# %%
# The planner strings steps of different lengths together, so the model is trained on
# irregular intervals: a new Δt at every decision (``per_step=True``). Here 300 random steps and
# a few updates with TorchRL's trainer, as in :doc:`02_train_world_model`.
from torchrl.collectors import Collector
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper, TdMpc2Trainer

train_env = TransformedEnv(pendulum(per_step=True), Compose(DoubleToFloat(), InitTracker()))
train_env.append_transform(planner.make_tensordict_primer())
train_env.set_seed(0)
collector = Collector(
    train_env, planner, frames_per_batch=50, total_frames=300, init_random_frames=300,
    trust_policy=True,
)  # fmt: skip
stepper = TdMpc2OptimizationStepper(parts.loss, *parts.optimizers())
TdMpc2Trainer(
    collector=collector, total_frames=300, loss_module=parts.loss, planner=planner,
    optimization_stepper=stepper, replay_buffer=parts.replay_buffer(300),
    optim_steps_per_batch=15, progress_bar=False,
).train()  # fmt: skip
collector.shutdown()
planner.eval()
print("updates:", stepper.update_count)


def episodes(make_one, seed=0):
    """Two 2-s episodes side by side, measured in simulated time."""
    batched = TransformedEnv(SerialEnv(2, make_one), Compose(DoubleToFloat(), InitTracker()))
    batched.append_transform(planner.make_tensordict_primer())
    batched.set_seed(seed)
    torch.manual_seed(seed)
    results = run_episodes(batched, planner, max_steps=100, dt_key="dt")
    batched.close()
    reward = sum(r["time_avg_reward"] for r in results) / len(results)
    rate = sum(r["decisions_per_second"] for r in results) / len(results)
    return reward, rate


chosen = {}
for cost in (0.0, 1.0, 10.0):
    planner.durations = DurationSearch(0.02, 0.2, ref=0.05, decision_cost=cost)
    chosen[cost] = episodes(lambda: pendulum(policy_dt=True))
    print(f"cost {cost:g}: time-averaged reward {chosen[cost][0]:.3f}, "
          f"{chosen[cost][1]:.1f} decisions per second")  # fmt: skip

# %%
# The same model at fixed rates, for comparison: no search over durations, the environment's
# own Δt.
planner.durations = None
fixed = {}
for dt in (0.05, 0.1, 0.2):
    fixed[dt] = episodes(lambda dt=dt: pendulum(FixedDt(dt)))
    print(f"Δt {dt:g} s: time-averaged reward {fixed[dt][0]:.3f}")

# %%
# Return against decisions
# ------------------------
#
# Each point is a way to run the model: a fixed rate, or the search at a cost per decision. A
# point up and to the left of another earns as much with fewer decisions. A trained model is
# what makes this plot mean something; the study of issue 44 draws it from trained seeds.
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6, 4))
ax.plot([v[1] for v in fixed.values()], [v[0] for v in fixed.values()], "o-", label="fixed Δt")
for dt, (reward, rate) in fixed.items():
    ax.annotate(f"{dt:g} s", (rate, reward), textcoords="offset points", xytext=(4, 4))
ax.plot([v[1] for v in chosen.values()], [v[0] for v in chosen.values()], "s--",
        label="chosen durations")  # fmt: skip
for cost, (reward, rate) in chosen.items():
    ax.annotate(f"c={cost:g}", (rate, reward), textcoords="offset points", xytext=(4, -10))
ax.set(xscale="log", xlabel="decisions per second of simulated time",
       ylabel="time-averaged reward", title=f"A tiny model, {stepper.update_count} updates, on Pendulum")  # fmt: skip
ax.legend()
fig.tight_layout()
