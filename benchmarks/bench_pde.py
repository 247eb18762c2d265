"""Steps per second of the torch PDE environments against control-gym, measured in one run.

For each task this times control-gym 1.0.0's single numpy environment and ours at
batch 1 and batch 64 (environment steps per second summed over the batch) at each task's
default Δt, sensor noise on, and prints the ratios (medians of interleaved rounds); the
targets are ``>= 1x`` at batch 1 and ``>= 100x`` at batch 64. control-gym runs TAWM's
integration steps (Burgers 1e-4, Allen-Cahn 1e-3); ours runs its default steps (Burgers
1e-3, Allen-Cahn 1e-2, chosen by accuracy: ``--accuracy``) and, for the record, control-gym's.

``--accuracy`` prints instead the error-vs-h tables of ``docs/pde.md``: whole episodes at
every Δt of the paper's grid, for each integration step, against the first one (1e-4).

Needs ``pip install --no-deps controlgym==1.0.0``.

Usage::

    python benchmarks/bench_pde.py                      # all tasks, one thread
    python benchmarks/bench_pde.py --tasks wave --seconds 1 --threads 2
    python benchmarks/bench_pde.py --accuracy --tasks burgers   # about 10 min
"""

from __future__ import annotations

import os

# one core for both sides: numpy's BLAS (control-gym's noise sampling) would otherwise
# spread over every core; set before numpy is imported
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402
from tensordict import TensorDict  # noqa: E402

from torchrl_tawm.envs import make_pde_env  # noqa: E402

#: control-gym's side: Burgers at TAWM's integration step (control-gym's default is 1e-3),
#: Allen-Cahn at control-gym's (and TAWM's) 1e-3
CG_KWARGS = {
    "burgers": {"integration_time": 1e-4},
    "allen_cahn": {"integration_time": 1e-3},
    "wave": {},
}


def _rate(step, seconds: float, min_steps: int = 2) -> float:
    step()  # warm-up (plans, caches)
    n, t0 = 0, time.perf_counter()
    while n < min_steps or time.perf_counter() - t0 < seconds:
        step()
        n += 1
    return n / (time.perf_counter() - t0)


def bench_controlgym(task: str, seconds: float, h: float | None = None) -> float:
    import controlgym

    kwargs = dict(CG_KWARGS[task])
    if h is not None:
        kwargs["integration_time"] = h
    env = controlgym.make(task, seed=0, **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    return _rate(lambda: env.step(rng.uniform(-1, 1, 8)), seconds)


def bench_ours(
    task: str,
    batch: int,
    seconds: float,
    device: str,
    physics_dtype: torch.dtype,
    h: float | None = None,
) -> float:
    kwargs = {} if h is None else {"integration_time": h}
    env = make_pde_env(
        task, num_envs=batch, device=device, seed=0, physics_dtype=physics_dtype, **kwargs
    )
    env.reset()
    td = TensorDict({"action": torch.rand(batch, 8, device=device) * 2 - 1}, [batch], device=device)

    def step():
        env.step(td)
        if device != "cpu":
            torch.cuda.synchronize()

    return batch * _rate(step, seconds)


def fft_floor(
    task: str, batch: int, seconds: float, physics_dtype: torch.dtype, h: float | None = None
) -> float | None:
    """Environment steps per second if a step did nothing but its FFTs (spectral tasks).

    One ETDRK4 step evaluates the nonlinearity 4 times, each an inverse and a forward real
    FFT on the 3/2 grid; a step at the default Δt takes ``Δt / h`` of them. No
    implementation of that scheme steps faster than this on the machine.
    """
    kwargs = {} if h is None else {"integration_time": h}
    env = make_pde_env(task, num_envs=1, physics_dtype=physics_dtype, **kwargs)
    if not hasattr(env, "_n_fine"):
        return None
    n_sub = round(float(env.sample_time.flatten()[0]) / env.integration_time)
    k, m = env._n_fourier, env._n_fine
    cdtype = torch.complex64 if physics_dtype == torch.float32 else torch.complex128
    spectrum = torch.randn(batch, m // 2 + 1, dtype=cdtype)
    spectrum[:, k:] = 0
    fine = torch.empty(batch, m, dtype=physics_dtype)

    def ffts():
        for _ in range(4):
            torch.fft.irfft(spectrum, n=m, dim=-1, out=fine)
            torch.fft.rfft(fine, dim=-1)

    return batch / (n_sub / _rate(ffts, seconds, min_steps=20))


# ---------------------------------------------------------------- accuracy study
#: the paper's evaluation grid of Δt (s)
EVAL_DTS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 0.75, 1.0)
#: the integration steps of the accuracy study (s); the first is the reference
STUDY_STEPS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)


def episode_rollouts(
    task: str,
    h: float,
    dts: tuple[float, ...] = EVAL_DTS,
    n_states: int = 2,
    seed: int = 0,
    decisions: int | None = None,
    physics_dtype: torch.dtype = torch.float64,
) -> dict[float, tuple[torch.Tensor, torch.Tensor]]:
    """Whole episodes at each Δt with integration step ``h``, from seeded states and actions.

    Each Δt gets ``n_states`` initial states drawn from the task's distribution and uniform
    actions in ``[-1, 1]`` held over each decision (both seeded by ``seed`` alone, so every
    ``h`` sees the same ones), sensor noise off, for ``episode_steps(Δt)`` decisions (or
    ``decisions``). The elements of equal episode length run as one batch, each at its Δt.
    Burgers runs at the fixed step ``h`` (``max_courant=None``: the scheme itself, unguarded).

    Returns:
        ``{Δt: (states [T, n_states, n_state] after each decision, returns [n_states])}``,
        the return being the sum of the rewards ``-(|x'|² + |a|²)``, in float64.
    """
    from torchrl_tawm.envs import episode_steps

    groups: dict[int, list[float]] = {}
    for dt in dts:
        groups.setdefault(decisions or episode_steps(dt), []).append(dt)
    out = {}
    for length, group in groups.items():
        n = len(group) * n_states
        env = make_pde_env(
            task,
            num_envs=n,
            seed=seed,
            integration_time=h,
            sensor_noise=False,
            physics_dtype=physics_dtype,
            **({"max_courant": None} if task == "burgers" else {}),
        )
        env.reset()
        x0 = env.state.clone()
        env.set_sample_time(torch.tensor(group, dtype=torch.float64).repeat_interleave(n_states))
        env.reset(TensorDict({"state": x0}, [n]), set_state=True)
        gen = torch.Generator().manual_seed(seed + 1)
        actions = (torch.rand(length, n, env.n_action, generator=gen) * 2 - 1).float()
        states, ret = [], torch.zeros(n, dtype=torch.float64)
        for a in actions:
            env.step(TensorDict({"action": a}, [n]))
            x = env.state.double()
            states.append(x)
            # the reward -(|x'|² + |a|²) in float64 (the reward entry is float32)
            ret -= x.square().sum(-1) + a.double().square().sum(-1)
        states = torch.stack(states)  # [T, n, n_state]
        for i, dt in enumerate(group):
            rows = slice(i * n_states, (i + 1) * n_states)
            out[dt] = (states[:, rows], ret[rows])
    return out


def episode_errors(
    run: dict[float, tuple[torch.Tensor, torch.Tensor]],
    ref: dict[float, tuple[torch.Tensor, torch.Tensor]],
) -> dict[float, tuple[float, float]]:
    """``{Δt: (max relative L2 state error over the episode and the states, max relative
    error of the return)}`` of ``run`` against ``ref`` (both from :func:`episode_rollouts`);
    ``inf`` where ``run`` blew up."""
    errors = {}
    for dt, (x, r) in run.items():
        x_ref, r_ref = ref[dt]
        if not torch.isfinite(x).all():
            errors[dt] = (float("inf"), float("inf"))
            continue
        state_err = ((x - x_ref).norm(dim=-1) / x_ref.norm(dim=-1)).max().item()
        return_err = ((r - r_ref).abs() / r_ref.abs()).max().item()
        errors[dt] = (state_err, return_err)
    return errors


def _median(values: list[float]) -> float:
    return float(np.median(values))


def print_accuracy(tasks: list[str], steps: list[float], n_states: int) -> None:
    """Print the error-vs-h tables of :func:`episode_rollouts` against its first step."""
    for task in tasks:
        ref_h, *others = steps
        t0 = time.perf_counter()
        ref = episode_rollouts(task, ref_h, n_states=n_states)
        print(
            f"\n{task}: whole episodes ({n_states} initial state(s) per Δt, uniform actions, float64, "
            f"noise off) against h = {ref_h:g} ({time.perf_counter() - t0:.0f} s); "
            "max relative L2 state error over the episode / relative error of the return"
        )
        print(f"{'h':>8} " + " ".join(f"{'Δt=' + format(dt, 'g'):>17}" for dt in EVAL_DTS))
        for h in others:
            errors = episode_errors(episode_rollouts(task, h, n_states=n_states), ref)
            cells = (
                "blows up" if math.isinf(s) else f"{s:.1e} / {r:.1e}"
                for s, r in (errors[dt] for dt in EVAL_DTS)
            )
            print(f"{h:>8g} " + " ".join(f"{c:>17}" for c in cells), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["burgers", "allen_cahn", "wave"])
    parser.add_argument("--batches", nargs="+", type=int, default=[1, 64])
    parser.add_argument("--seconds", type=float, default=2.0, help="per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds, median kept")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--physics-dtype", default="float64", choices=["float64", "float32"])
    parser.add_argument(
        "--accuracy",
        action="store_true",
        help="print the error-vs-h tables (whole episodes at every Δt of the grid) instead",
    )
    parser.add_argument("--steps", nargs="+", type=float, default=list(STUDY_STEPS))
    parser.add_argument("--states", type=int, default=2, help="initial states per Δt")
    args = parser.parse_args()
    physics_dtype = getattr(torch, args.physics_dtype)
    torch.set_num_threads(args.threads)
    if args.accuracy:
        print(f"torch {torch.__version__}, {args.threads} thread(s)")
        print_accuracy([t for t in args.tasks if t != "wave"], args.steps, args.states)
        return
    print(
        f"torch {torch.__version__}, {args.threads} thread(s), device {args.device}, "
        f"physics {args.physics_dtype}, "
        f"median of {args.rounds} interleaved rounds of {args.seconds} s"
    )
    header = f"{'task':<18} {'control-gym':>12}"
    for b in args.batches:
        header += f" {'ours b' + str(b):>12} {'ratio':>8}"
    print(header + "   (environment steps per second)")
    for task in args.tasks:
        default_h = getattr(make_pde_env(task), "integration_time", None)
        cg_h = CG_KWARGS[task].get("integration_time", default_h)
        # ours at the default step, and at control-gym's step where that differs
        cases = [(task, None)]
        if cg_h is not None and cg_h != default_h:
            cases.append((f"{task} h={cg_h:g}", cg_h))
        # interleaved rounds, median of each: the machine may be shared
        cg: list[float] = []
        ours = {(label, b): [] for label, _ in cases for b in args.batches}
        for _ in range(args.rounds):
            cg.append(bench_controlgym(task, args.seconds))
            for label, h in cases:
                for b in args.batches:
                    rate = bench_ours(task, b, args.seconds, args.device, physics_dtype, h)
                    ours[label, b].append(rate)
        cg_rate = _median(cg)
        for label, h in cases:
            line = f"{label:<18} {cg_rate:>12.1f}"
            for b in args.batches:
                rate = _median(ours[label, b])
                line += f" {rate:>12.1f} {rate / cg_rate:>7.1f}x"
            print(line, flush=True)
            floor = fft_floor(task, max(args.batches), args.seconds, physics_dtype, h)
            if floor is not None and args.device == "cpu":
                step = h or default_h
                print(
                    f"{'':<18} FFTs alone at batch {max(args.batches)}, h={step:g}: "
                    f"{floor:.1f} steps/s = {floor / cg_rate:.1f}x control-gym"
                )
        if cg_h is not None and cg_h != default_h:
            # the same comparison at equal integration steps, for the record
            cg_same = _median([bench_controlgym(task, args.seconds, default_h) for _ in range(2)])
            best = _median(ours[task, max(args.batches)])
            print(
                f"{'':<18} control-gym at h={default_h:g}: {cg_same:.1f} steps/s "
                f"(ours at batch {max(args.batches)}, same h: {best / cg_same:.1f}x)"
            )


if __name__ == "__main__":
    main()
