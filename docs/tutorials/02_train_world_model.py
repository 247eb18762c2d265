"""
Train a time-aware world model in your own TorchRL script
=========================================================

The pieces of this package drop into a TorchRL training script where TD-MPC2's go: the
environment gains :class:`~torchrl_tawm.VariableDtTransform`, :func:`~torchrl_tawm.make_tawm`
builds the world model, the :class:`~torchrl_tawm.TAWMPlanner` and the
:class:`~torchrl_tawm.TAWMLoss`, and everything
else is TorchRL's: the :class:`~torchrl.collectors.Collector`, a replay buffer with a
:class:`~torchrl.data.replay_buffers.samplers.SliceSampler`, and the
:class:`~torchrl.trainers.algorithms.TdMpc2Trainer`.

This page trains for a few hundred steps with the ``tiny`` preset so that it runs in a minute
when the site is built: enough to see every piece work, far from a trained agent. The recipe
(``examples/train.py``, on the same trainer) trains the ``cpu`` preset for 8000 steps.
"""

# %%
# The environment
# ---------------
#
# Pendulum with a Δt drawn per episode, uniformly in [0.01, 0.2] s, each episode 10 s of
# physical time. TD-MPC2 plans actions in [-1, 1], so :class:`~torchrl.envs.ActionScaling` maps
# them to Pendulum's [-2, 2]. Gymnasium's 200-decision limit is lifted: ``max_time`` ends the
# episodes.
import torch
from torchrl.envs import (
    ActionScaling,
    Compose,
    DoubleToFloat,
    GymEnv,
    InitTracker,
    StepCounter,
    TransformedEnv,
)

from torchrl_tawm import UniformDt, VariableDtTransform

torch.manual_seed(0)
env = TransformedEnv(
    GymEnv("Pendulum-v1", max_episode_steps=10**9),
    Compose(
        ActionScaling(),
        VariableDtTransform(UniformDt(0.01, 0.2), max_time=10.0),
        DoubleToFloat(),
        StepCounter(),
        InitTracker(),  # the planner resets its warm start where an episode begins
    ),
)
env.set_seed(0)

# %%
# The model, planner and loss
# ---------------------------
#
# :func:`~torchrl_tawm.make_tawm` reads the observation and action sizes from the specs and
# returns the parts, which share their modules: the planner plans with the networks the loss
# trains. ``episode_length`` sets the discount by TD-MPC2's heuristic, for an episode at the
# default Δt of 0.05 s (200 decisions). The planner keeps its warm-start state in the
# environment's tensordict, which its primer adds.
from torchrl_tawm import make_tawm

parts = make_tawm(env, preset="tiny", integrator="euler", episode_length=200)
planner, loss = parts.planner, parts.loss
env.append_transform(planner.make_tensordict_primer())
print(type(planner).__name__, type(loss).__name__, "discount", planner.discount)

# %%
# Collector and replay buffer
# ---------------------------
#
# TorchRL's collector runs the planner (after ``init_random_frames`` random actions). The
# loss learns from sub-trajectories of ``horizon`` transitions, which a
# :class:`~torchrl.data.replay_buffers.samplers.SliceSampler` cuts along the collector's
# trajectory ids; every transition carries its ``"dt"``.
from torchrl.collectors import Collector

total_frames = 300
collector = Collector(
    env,
    planner,
    frames_per_batch=50,
    total_frames=total_frames,
    init_random_frames=100,
    trust_policy=True,  # the planner's modules are the learner's: no weights to copy
)
replay_buffer = parts.replay_buffer(total_frames)

# %%
# TorchRL's trainer
# -----------------
#
# :class:`~torchrl.trainers.algorithms.TdMpc2Trainer` extends the buffer with every batch,
# samples it and runs TD-MPC2's update order (model and Q, then the policy prior, then the
# target Qs) with the optimizers :meth:`~torchrl_tawm.TAWMParts.optimizers` makes. Once the
# collector's 100 random steps are in, 10 updates follow each batch of 50 steps.
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper, TdMpc2Trainer

stepper = TdMpc2OptimizationStepper(loss, *parts.optimizers())
trainer = TdMpc2Trainer(
    collector=collector,
    total_frames=total_frames,
    loss_module=loss,
    planner=planner,
    optimization_stepper=stepper,
    replay_buffer=replay_buffer,
    optim_steps_per_batch=10,
    progress_bar=False,
)

# %%
# A hook sees every collected batch: here it prints the Δt of the episodes the batch touched.
seen = []


def log_dt(batch):
    seen.append(batch["dt"].unique().tolist())
    return batch


trainer.register_op("batch_process", log_dt)
trainer.train()
print("updates:", stepper.update_count, "frames:", trainer.collected_frames)
print("Δt per batch:", [[round(dt, 3) for dt in batch] for batch in seen])

# %%
# Using the model at any Δt
# -------------------------
#
# The planner reads Δt from the environment's ``"dt"``, so the same model plans at any control
# rate: set the transform's Δt and run an episode with
# :func:`~torchrl_tawm.run_episodes`. After 300 steps the numbers say little about
# quality (the results page has trained models), but the episode lengths show the physical-time
# episodes: 10 s at every Δt.
from torchrl_tawm import run_episodes

planner.eval()
for dt in (0.1, 0.2):
    env.transform[1].set_dt(dt)
    (episode,) = run_episodes(env, planner, max_steps=1000)
    print(
        f"Δt = {dt} s: {episode['steps']} decisions, time-averaged reward "
        f"{episode['time_avg_reward']:.2f}"
    )
env.close()
