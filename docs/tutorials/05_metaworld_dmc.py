"""
Meta-World and DeepMind Control at every Δt
===========================================

The paper evaluates on Meta-World manipulation tasks, and this package adds the DeepMind
Control Suite (DMC). Both are MuJoCo, but they mean different things by "the time step", so
each family has its own factory and its own adapter, which ``adapter="auto"`` picks. This page
runs both at every Δt of their evaluation grids and checks on the simulators' own clocks what
one decision spans.

Both need their extras: ``pip install -e ".[metaworld,dmc]"``.
"""

# %%
# Meta-World: Δt is the MuJoCo timestep
# -------------------------------------
#
# The paper's convention: ``"dt"`` is MuJoCo's timestep (Meta-World's default is 2.5 ms). A
# decision is two raw Meta-World steps (TD-MPC2's action repeat) of ``frame_skip = 5`` frames,
# so it spans ``10·Δt`` of simulated time, and an episode is 100 decisions at every Δt.
# :class:`~torchrl_tawm.envs.metaworld.MetaWorldDtAdapter` sets the timestep up to 2.5 ms and
# sub-steps at 2.5 ms above it, so integration stays stable.
from torchrl.envs import TransformedEnv

from torchrl_tawm import FixedDt, LogUniformDt, VariableDtTransform
from torchrl_tawm.envs.metaworld import (
    DEFAULT_DT,
    EPISODE_DECISIONS,
    EVAL_DTS,
    PAPER_TASKS,
    make_metaworld_env,
    simulated_time,
)

print("paper tasks:", PAPER_TASKS)
print("evaluation Δt [s]:", EVAL_DTS, "default:", DEFAULT_DT)
env = TransformedEnv(
    make_metaworld_env("reach", seed=0),
    VariableDtTransform(LogUniformDt(0.001, 0.05), max_steps=EPISODE_DECISIONS),
)
env.set_seed(0)  # seeds Meta-World and the Δt sampler
td = env.rollout(1000)  # one episode
print(
    f"Δt = {float(td['dt'][0]):.4f} s, {td.shape[-1]} decisions, "
    f"success at the end: {bool(td['next', 'success'][-1])}"
)
print(env.transform.adapter)

# %%
# At every evaluation Δt, five decisions move MuJoCo's clock by ``5 · 10 · Δt``:
for dt in EVAL_DTS:
    env.transform.set_dt(dt)
    td = env.reset()
    start = simulated_time(env)
    env.rollout(5, auto_reset=False, tensordict=td)
    elapsed = simulated_time(env) - start
    print(f"Δt = {dt:<6} s: 5 decisions span {elapsed:.4f} s (10·Δt·5 = {50 * dt:.4f} s)")

# %%
# Meta-World's reset always runs at the default timestep, so episodes at every Δt start from
# the same distribution of states, and its own 500-step limit is lifted: the transform's
# ``max_steps`` ends the episode (``"truncated"``).
env.transform.set_dt(0.02)
td = env.rollout(1000)
print(td.shape[-1], "decisions, truncated:", bool(td["next", "truncated"][-1]))
env.close()

# %%
# DeepMind Control: Δt is the control interval
# --------------------------------------------
#
# For DMC, ``"dt"`` is the simulated time between two decisions. A task ships a physics
# timestep ``h`` and a control timestep; :class:`~torchrl_tawm.envs.dmc.DMControlDtAdapter`
# sets the action once and integrates ``floor(Δt / h)`` physics steps at ``h`` plus one at the
# remainder, so a decision spans exactly Δt and no step is longer than ``h``. The study's Δt
# follow from the task: the baseline's (the control timestep times an action repeat of 2),
# TAWM's training range (½ to 8 times it) and the evaluation grid.
from torchrl_tawm.envs.dmc import (
    default_episode_time,
    make_dmc_env,
    physics_timestep,
    recipe_dts,
)
from torchrl_tawm.envs.dmc import simulated_time as dmc_time

dts = recipe_dts("cartpole", "swingup")
print(dts, "h =", physics_timestep("cartpole", "swingup"))
env = TransformedEnv(
    make_dmc_env("cartpole", "swingup", seed=0),
    VariableDtTransform(
        LogUniformDt(dts["dt_min"], dts["dt_max"]),
        max_time=default_episode_time("cartpole", "swingup"),
    ),
)
env.set_seed(0)
td = env.rollout(10_000)  # one episode: 10 s of simulated time
dt = float(td["dt"][0])
print(
    f"Δt = {dt:.4f} s: {td.shape[-1]} decisions, {dmc_time(env):.2f} s simulated, "
    f"time-averaged reward {td['next', 'reward'].mean():.3f}"
)
print(env.transform.adapter)

# %%
# At every Δt of the evaluation grid, including ones that are not a multiple of ``h``, a
# decision spans exactly Δt on dm_control's physics clock:
for dt in [*dts["eval_dts"], 0.033]:
    env.transform.set_dt(dt)
    td = env.reset()
    start = dmc_time(env)
    env.rollout(3, auto_reset=False, tensordict=td)
    print(f"Δt = {dt:<5} s: 3 decisions span {dmc_time(env) - start:.4f} s")

# %%
# The episode is 10 s of simulated time at every Δt (dm_control's own limit, a count of control
# steps, is lifted), so returns differ with Δt but the *time-averaged* reward is comparable.
for dt in (dts["dt_min"], dts["dt_max"]):
    env.transform.set_dt(dt)
    td = env.rollout(10_000)
    print(
        f"Δt = {dt} s: {td.shape[-1]} decisions, time-averaged reward "
        f"{td['next', 'reward'].mean():.3f}"
    )
env.close()

# %%
# Walker, with ``h = 2.5`` ms and a 25 ms control timestep, runs the same way. The adapter's range
# follows the task, and a sampler that can draw outside it is refused before anything runs:
walker = TransformedEnv(make_dmc_env("walker", "walk", seed=0), VariableDtTransform(FixedDt(0.05)))
print(walker.rollout(2)["next", "dt"].squeeze(-1), walker.transform.adapter)
try:
    walker.transform.set_sampler(FixedDt(1.0))
except ValueError as err:
    print(err)
walker.close()
