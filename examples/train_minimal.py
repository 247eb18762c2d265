"""Train a time-aware world model (TAWM) on Pendulum: the whole TorchRL loop in one file.

    python examples/train_minimal.py                      # TAWM-Euler, Δt uniform in [0.01, 0.2] s
    python examples/train_minimal.py --fixed-dt 0.05      # TorchRL's TD-MPC2, at Δt = 0.05 s only
    python examples/train_minimal.py --steps 300 --seed-steps 100 --preset tiny   # a smoke run

This is TorchRL's TD-MPC2 loop, written out top to bottom: a Gymnasium environment with
TorchRL's transforms, TorchRL's ``Collector`` with the planner as its policy, a
``TensorDictReplayBuffer`` of sub-trajectories, TorchRL's TD-MPC2 update, then a short
evaluation. A banner, a comment line ``# ---- TAWM: ... ----``, stands above what this package
adds to or changes in a plain TorchRL TD-MPC2 script: inside a bracket, the one line below it;
elsewhere, the lines below it down to the next blank line. Everything else is TorchRL's.

The recipe (``examples/train.py``: this loop inside TorchRL's ``TdMpc2Trainer``, with configs,
checkpoints and exact resume) trains the models of the studies; the tutorials in
``docs/tutorials`` show the pieces one at a time.
"""

from __future__ import annotations

import argparse
import math
import time
from types import SimpleNamespace

import torch
from torchrl.collectors import Collector
from torchrl.envs import (
    ActionScaling,
    Compose,
    DoubleToFloat,
    GymEnv,
    InitTracker,
    RewardSum,
    StepCounter,
    TransformedEnv,
)
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper

# ---- TAWM: the package's pieces ----
from torchrl_tawm import (
    PRESETS,
    DtSampler,
    FixedDt,
    LogUniformDt,
    UniformDt,
    VariableDtTransform,
    fixed_dt_agents,
    make_tawm,
    run_episodes,
    time_aware_agent,
)
from torchrl_tawm.dt import check_dt, episode_steps
from torchrl_tawm.integrators import INTEGRATORS

# ---- TAWM: Pendulum's own Δt, and the samplers a time-aware model trains with ----
#: Gymnasium Pendulum-v1's own control interval (its ``dt``), in seconds
PENDULUM_DT = 0.05
#: how a time-aware model's training episodes draw their Δt (``--dt-sampler``)
SAMPLERS = {"loguniform": LogUniformDt, "uniform": UniformDt}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="seeds torch, the initial states and the Δt draws"
    )
    parser.add_argument("--steps", type=int, default=3000, help="environment steps (decisions)")
    parser.add_argument(
        "--seed-steps",
        type=int,
        default=1000,
        help="random-action steps before learning; as many updates then run in one burst",
    )
    parser.add_argument("--preset", default="cpu", choices=list(PRESETS), help="make_tawm's sizes")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--log-every", type=int, default=250, help="steps between log lines")

    # ---- TAWM: episodes in seconds, the Δt of training and evaluation, TAWM's options ----
    parser.add_argument(
        "--max-time", type=float, default=10.0, help="seconds of physical time per episode"
    )
    parser.add_argument(
        "--dt-range",
        type=float,
        nargs=2,
        default=(0.01, 0.2),
        metavar=("LOW", "HIGH"),
        help="seconds; the range TAWM draws each training episode's Δt in (TAWM only)",
    )
    parser.add_argument(
        "--dt-sampler",
        default="uniform",
        choices=list(SAMPLERS),
        # Episodes last max_time seconds, so an episode at Δt holds max_time / Δt transitions:
        # uniform episodes make the transitions log-uniform in Δt. Uniform is the recipe's
        # Pendulum default, which did better at 0.2 s than the paper's log-uniform draw
        # (docs/decisions.md, "TAWM on Pendulum draws the time step uniformly per episode").
        help="how TAWM draws each training episode's Δt (TAWM only; default: uniform, the "
        "recipe's Pendulum default; loguniform is the paper's)",
    )
    parser.add_argument(
        "--fixed-dt",
        type=float,
        default=None,
        metavar="DT",
        help="train TorchRL's TD-MPC2 (not time-aware) at this one Δt instead of TAWM",
    )
    parser.add_argument(
        "--integrator",
        default="euler",
        choices=[name for name in INTEGRATORS if name != "none"],
        help="how TAWM's dynamics step the latent over Δt (TAWM only)",
    )
    parser.add_argument(
        "--plan-dt",
        type=float,
        default=0.1,
        help="seconds; TAWM's shortest model step when planning (TAWM only; the recipe's Pendulum value)",
    )
    parser.add_argument(
        "--eval-dts",
        type=float,
        nargs="+",
        default=(0.02, 0.05, 0.1, 0.2),
        help="seconds; one evaluation episode at each",
    )

    args = parser.parse_args(argv)

    for name in ("steps", "seed_steps", "log_every", "threads"):
        if getattr(args, name) < 1:
            parser.error(
                f"--{name.replace('_', '-')} must be at least 1, got {getattr(args, name)}."
            )
    if args.seed_steps >= args.steps:
        parser.error(
            f"--seed-steps ({args.seed_steps}) must be below --steps ({args.steps}): no update "
            "runs before the seed phase ends. Lower --seed-steps or raise --steps."
        )
    # ---- TAWM: the package's checks name the wrong value; the flag is named here ----
    for flag, check in (
        ("--dt-range", lambda: SAMPLERS[args.dt_sampler](*args.dt_range)),
        ("--fixed-dt", lambda: args.fixed_dt is None or FixedDt(args.fixed_dt)),
        ("--plan-dt", lambda: check_dt(args.plan_dt, "plan_dt")),
        ("--eval-dts", lambda: check_dt(torch.tensor(args.eval_dts), "eval_dts")),
        ("--max-time", lambda: check_dt(args.max_time, "max_time")),
    ):
        try:
            check()
        except ValueError as err:
            parser.error(f"argument {flag}: {err}")

    return args


def make_env(sampler: DtSampler, max_time: float, seed: int) -> TransformedEnv:
    """Pendulum as TD-MPC2 sees it, with the Δt of each episode drawn from ``sampler``."""
    env = TransformedEnv(
        # ---- TAWM: episodes end after max_time seconds, not after Gymnasium's 200 decisions ----
        GymEnv("Pendulum-v1", max_episode_steps=10**9),
        Compose(
            ActionScaling(),  # TD-MPC2 plans in [-1, 1]; Pendulum's torque is in [-2, 2]
            # ---- TAWM: draw Δt per episode, set Pendulum's dt to it, write it as "dt" ----
            VariableDtTransform(sampler, max_time=max_time),
            DoubleToFloat(),
            StepCounter(),
            InitTracker(),  # the planner restarts its warm start where an episode begins
            RewardSum(),
        ),
    )
    env.set_seed(seed)  # seeds Gymnasium's initial states and the transform's Δt draws
    return env


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    # The cpu preset's small networks ran faster on one thread than on two
    # (examples/recipe/runtime.py). Pre-activations of about -87 and below make Mish's and
    # softmax's exp underflow to denormal floats, 15-30x slower on x86: flush them to zero.
    torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)
    torch.manual_seed(args.seed)  # the seed phase's random actions, the planner's noise, sampling

    # ---- TAWM: TAWM trains over a range of Δt; the baseline over one, as TD-MPC2 does ----
    time_aware = args.fixed_dt is None
    if time_aware:
        sampler = SAMPLERS[args.dt_sampler](*args.dt_range, seed=args.seed)
    else:
        sampler = FixedDt(args.fixed_dt)
    train_dt = PENDULUM_DT if time_aware else args.fixed_dt

    env = make_env(sampler, args.max_time, args.seed)

    # ---- TAWM: the world model, Q ensemble, policy prior, planner and loss, conditioned on Δt ----
    # (time_aware=False builds TorchRL's own TD-MPC2 modules). The discount follows TD-MPC2's
    # heuristic for an episode of max_time seconds at the training Δt (200 decisions at 0.05 s).
    parts = make_tawm(
        env,
        preset=args.preset,
        time_aware=time_aware,
        episode_length=episode_steps(train_dt, args.max_time),
        **(dict(integrator=args.integrator, plan_dt=args.plan_dt) if time_aware else {}),
    )
    planner, loss = parts.planner, parts.loss

    env.append_transform(planner.make_tensordict_primer())  # the planner's warm-start state

    # The planner acts after seed_steps random actions (TD-MPC2's seed phase). Its modules are
    # the ones the loss trains: every decision plans with the latest weights.
    collector = Collector(
        env,
        planner,
        frames_per_batch=1,  # one decision, then one update: TD-MPC2's cadence
        total_frames=args.steps,
        init_random_frames=args.seed_steps,
        trust_policy=True,  # the planner reads and writes a tensordict: run it unwrapped
    )
    # Each update learns from the preset's batch_size sub-trajectories of horizon transitions
    # (horizon + 1 observations: each transition holds its "next"), cut along the collector's
    # trajectory ids. TD-MPC2 keeps every transition of the run. parts.replay_buffer is TorchRL's
    # TensorDictReplayBuffer with a SliceSampler of loss.horizon transitions, batch-major.
    replay_buffer = parts.replay_buffer(args.steps)
    # TorchRL's TD-MPC2 update: the model and the online Qs, then the policy prior on the
    # latents of that update, then the target Qs (Polyak, τ = 0.01). TD-MPC2's optimizers: Adam,
    # lr 3e-4, the encoder's lr x 0.3. The stepper reads the loss and the gradient clipping
    # (norm 20, TD-MPC2's) from the trainer that runs it: here that is this loop.
    stepper = TdMpc2OptimizationStepper(loss, *parts.optimizers(), target_tau=0.01)
    this_loop = SimpleNamespace(loss_module=loss, clip_grad_norm=True, clip_norm=20.0)

    name = f"TAWM-{args.integrator}" if time_aware else f"TD-MPC2 (Δt = {args.fixed_dt} s)"
    print(f"{name}, preset {args.preset!r}: {args.steps} steps, the first {args.seed_steps} random")
    step, episodes, metrics = 0, 0, None
    last_return = last_dt = math.nan
    start = last_log_time = time.perf_counter()
    last_log_step = 0
    for batch in collector:
        step += batch.numel()
        replay_buffer.extend(batch.reshape(-1))
        # No update in the seed phase; at its end, as many updates as it had steps, in one
        # burst; then one update per step.
        updates = 0 if step < args.seed_steps else 1
        if step == args.seed_steps:
            updates += args.seed_steps
        for _ in range(updates):
            metrics = stepper.step(this_loop, replay_buffer.sample())

        done = batch["next", "done"].reshape(-1)
        if done.any():
            episodes += int(done.sum())
            last_return = float(batch["next", "episode_reward"].reshape(-1)[done][-1])
            # ---- TAWM: the episode's Δt ----
            last_dt = float(batch["dt"].reshape(-1)[done][-1])

        if step % args.log_every == 0 or step == args.steps:
            now = time.perf_counter()
            rate = (step - last_log_step) / (now - last_log_time)  # since the last line
            last_log_step, last_log_time = step, now
            losses = (
                "seed phase"
                if metrics is None
                else f"loss_model {float(metrics['loss_model']):.4f}, "
                f"loss_actor {float(metrics['loss_actor']):.4f}"
            )
            print(
                f"step {step:>6}/{args.steps} ({100 * step / args.steps:3.0f}%) | "
                f"{rate:5.1f} steps/s, {now - start:4.0f} s in"
                f" | episodes {episodes}, last return {last_return:8.2f}"
                # ---- TAWM: the last episode's Δt ----
                f" at Δt {last_dt:.3f} s"
                f" | updates {stepper.update_count}, {losses}",
                flush=True,
            )
    collector.shutdown()
    env.close()
    print(f"trained in {time.perf_counter() - start:.0f} s: {stepper.update_count} updates")

    # ---- TAWM: evaluate at several Δt, each held fixed with set_dt ----
    # TAWM is told the Δt ("dt"); the baseline plans with ceil(Δt / its Δt) model steps per
    # decision ("adjusted", the paper's fixed-Δt protocol). Returns sum more rewards at a
    # shorter Δt; the time-averaged reward (return / decisions) compares across Δt.
    agent = (
        time_aware_agent(name, planner, integrator=args.integrator)
        if time_aware
        else fixed_dt_agents("td-mpc2", planner, args.fixed_dt, variants=["adjusted"])[0]
    )
    # seed + 1: initial states apart from the training environment's
    eval_env = make_env(FixedDt(args.eval_dts[0]), args.max_time, args.seed + 1)
    eval_env.append_transform(planner.make_tensordict_primer())
    for dt in args.eval_dts:
        eval_env.transform[1].set_dt(dt)  # transform[1]: the VariableDtTransform
        steps = episode_steps(dt, args.max_time)
        (episode,) = run_episodes(eval_env, agent.policy_for(dt), max_steps=steps)
        print(
            f"eval Δt {dt:.3f} s: return {episode['return']:9.2f}, time-averaged reward "
            f"{episode['time_avg_reward']:7.4f} ({episode['steps']} decisions)"
        )
    eval_env.close()


if __name__ == "__main__":
    main()
