"""
Evaluate across Δt
==================

The claim of a time-aware world model is about control rates it was not trained at, so the
evaluation is a *sweep*: every model runs the same episodes at each evaluation Δt.
:mod:`torchrl_tawm.evaluation` runs it with the paper's protocol, and :mod:`torchrl_tawm.report`
turns its records into intervals, paired differences, a verdict and a plot.

The first half runs a sweep end to end on Pendulum with two *untrained* tiny models, so that it
takes seconds when this page is built: the mechanics, not a result. The second half reads the
records of the study in ``results/pendulum/main/`` (two models trained for 8000 steps, 30
episodes per Δt) and analyses them with the same functions.
"""

# %%
# The agents
# ----------
#
# A sweep runs :class:`~torchrl_tawm.SweepAgent` objects. The time-aware model is one agent:
# its planner reads the evaluation Δt from ``"dt"`` and takes one model step per decision
# (:func:`~torchrl_tawm.time_aware_agent`). A fixed-Δt baseline, trained at ``dt_train``, is two
# (:func:`~torchrl_tawm.fixed_dt_agents`):
#
# - ``repeat`` takes one model step per decision whatever Δt is, its action held over the
#   whole decision (what TD-MPC2 does when the control rate changes under it);
# - ``adjusted`` takes ``ceil(Δt / dt_train)`` model steps per decision, one per training step
#   the decision spans, so that its plan covers the decision's whole interval.
#
# At or below ``dt_train`` both take one step, so the sweep runs those episodes once for both.
import torch
from torchrl.envs import (
    ActionScaling,
    Compose,
    DoubleToFloat,
    GymEnv,
    InitTracker,
    SerialEnv,
    StepCounter,
    TransformedEnv,
)

from torchrl_tawm import (
    FixedDt,
    VariableDtTransform,
    dt_sweep,
    fixed_dt_agents,
    make_tawm,
    time_aware_agent,
)


def pendulum(dt, max_time=2.0):
    """Pendulum at the fixed time step ``dt``, episodes of ``max_time`` seconds."""
    return TransformedEnv(
        GymEnv("Pendulum-v1", max_episode_steps=10**9),
        Compose(ActionScaling(), VariableDtTransform(FixedDt(dt), max_time=max_time)),
    )


def make_env(dt, seed):
    """Three episodes side by side: the planner plans for all three in one call."""
    env = TransformedEnv(
        SerialEnv(3, lambda: pendulum(dt)),
        Compose(DoubleToFloat(), StepCounter(), InitTracker()),
    )
    env.append_transform(tawm.planner.make_tensordict_primer())
    env.set_seed(seed)  # the workers get seed, seed + 1, seed + 2
    return env


torch.manual_seed(0)
specs = pendulum(0.05)
tawm = make_tawm(specs, preset="tiny", integrator="euler", episode_length=200)
baseline = make_tawm(specs, preset="tiny", time_aware=False, episode_length=200)
agents = [
    time_aware_agent("tawm-euler", tawm.planner, integrator="euler"),
    *fixed_dt_agents("baseline", baseline.planner, dt_train=0.05),
]
print([agent.name for agent in agents])

# %%
# The sweep
# ---------
#
# :func:`~torchrl_tawm.dt_sweep` calls ``make_env(dt, seed)`` for each Δt. The seed of episode
# ``i`` at a Δt is the same for every agent, and it also seeds torch's generator while the
# episodes run: every model meets the same initial states and the same random draws. The
# environment is batched, so the three episodes of a Δt run side by side; each lasts 2 s of
# physical time, so its length in decisions follows Δt.
records = dt_sweep(
    make_env,
    agents,
    eval_dts=[0.05, 0.2],
    episodes=3,
    max_steps=lambda dt: round(2.0 / dt),
    env_seed=0,
    progress=False,
)
for record in records[:4]:
    print(record)

# %%
# The records are plain rows: :func:`~torchrl_tawm.write_csv` writes them and
# :func:`~torchrl_tawm.read_csv` reads them back, so a sweep can be analysed anywhere.
import tempfile
from pathlib import Path

from torchrl_tawm import read_csv, write_csv

path = write_csv(records, Path(tempfile.mkdtemp()) / "sweep.csv")
print(path.name, len(read_csv(path)), "rows")

# %%
# A trained study
# ---------------
#
# ``python examples/main_job.py`` trains TAWM-Euler (Δt drawn uniformly in [0.01, 0.2] s per
# episode) and TorchRL's TD-MPC2 (at 0.05 s) on Pendulum, sweeps Δt from 0.01 to 0.2 s with 30
# episodes of 10 s each, and writes ``results/pendulum/main/sweep.csv``. Its records (one
# trained model per method, so each model's interval is over its 30 episodes):
from torchrl_tawm.report import markdown_table

candidates = [
    Path("results/pendulum/main/sweep.csv"),
    Path("../../results/pendulum/main/sweep.csv"),
]
study = read_csv(next(p for p in candidates if p.exists()))  # from the repository root or here
print(len(study), "episodes;", sorted({row["model"] for row in study}))
print(markdown_table(study))

# %%
# Paired differences
# ------------------
#
# Each model's own interval is wide, because the initial states differ a lot from episode to
# episode. The sweep ran episode ``i`` from the same initial state for every model, so the
# difference *per episode* removes that spread: :func:`~torchrl_tawm.paired_difference`.
from torchrl_tawm import paired_difference

for dt in (0.05, 0.1, 0.2):
    for reference in ("baseline-repeat", "baseline-adjusted"):
        d = paired_difference(study, "tawm-euler", reference, dt)
        print(
            f"Δt = {dt}: tawm-euler - {reference}: {d['mean']:+.3f} ± {d['ci95']:.3f} "
            f"(n = {d['n']})"
        )

# %%
# The verdict
# -----------
#
# :func:`~torchrl_tawm.verdict` checks the paper's claims on those differences, one
# :class:`~torchrl_tawm.Claim` per time-aware model, baseline and Δt: above the baseline's
# training Δt that the time-aware model is *clearly above* it (a one-sided test of
# difference > 0), at and below it that it is *not below* within a margin δ (difference > −δ;
# Pendulum's env config states 0.118), with Holm's method over the claims. It reads what each
# model is from the records' ``role`` column. With several training seeds each seed's mean
# difference is one observation; this study has one trained model per method, so the episodes
# are the unit and the summary says its claims speak for these two models only.
from torchrl_tawm import verdict

result = verdict(study, train_dt=0.05, margin=0.118)
claim = result.claims[0]
print(claim.dt, claim.baseline, f"{claim.difference:+.3f}", claim.unit, claim.word)
print(result.table())

# %%
# The plot
# --------
#
# :func:`~torchrl_tawm.plot_sweep` draws each model's mean and 95% interval against Δt, with
# the baseline's training Δt dashed and the time-aware model's training range shaded.
# (:func:`~torchrl_tawm.write_report` writes the CSV, this plot and a markdown report with the
# table and the verdict in one call.)
import matplotlib.pyplot as plt

from torchrl_tawm import plot_sweep

png = plot_sweep(
    study,
    Path(tempfile.mkdtemp()) / "sweep.png",
    title="Pendulum-v1",
    train_dt=0.05,
    train_range=(0.01, 0.2),
)
plt.figure(figsize=(6.4, 4.2))
plt.imshow(plt.imread(png))
plt.axis("off")
plt.tight_layout()
