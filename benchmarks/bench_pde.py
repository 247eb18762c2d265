"""Steps per second of the torch PDE environments against control-gym, measured in one run.

For each task this times control-gym 1.0.0's single numpy environment and ours at
batch 1 and batch 64 (environment steps per second summed over the batch), with the
same physics (Burgers at integration step 1e-4, as TAWM) and each task's default Δt,
sensor noise on. It prints the ratios; the targets are ``>= 1x`` at batch 1 and
``>= 100x`` at batch 64.

Needs ``pip install --no-deps controlgym==1.0.0``.

Usage::

    python benchmarks/bench_pde.py                      # all tasks, one thread
    python benchmarks/bench_pde.py --tasks wave --seconds 1 --threads 2
"""

from __future__ import annotations

import os

# one core for both sides: numpy's BLAS (control-gym's noise sampling) would otherwise
# spread over every core; set before numpy is imported
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402
from tensordict import TensorDict  # noqa: E402

from torchrl_tawm.envs import make_pde_env  # noqa: E402

CG_KWARGS = {"burgers": {"integration_time": 1e-4}, "allen_cahn": {}, "wave": {}}


def _rate(step, seconds: float, min_steps: int = 2) -> float:
    step()  # warm-up (plans, caches)
    n, t0 = 0, time.perf_counter()
    while n < min_steps or time.perf_counter() - t0 < seconds:
        step()
        n += 1
    return n / (time.perf_counter() - t0)


def bench_controlgym(task: str, seconds: float) -> float:
    import controlgym

    env = controlgym.make(task, seed=0, **CG_KWARGS[task])
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    return _rate(lambda: env.step(rng.uniform(-1, 1, 8)), seconds)


def bench_ours(
    task: str, batch: int, seconds: float, device: str, physics_dtype: torch.dtype
) -> float:
    env = make_pde_env(task, num_envs=batch, device=device, seed=0, physics_dtype=physics_dtype)
    env.reset()
    td = TensorDict({"action": torch.rand(batch, 8, device=device) * 2 - 1}, [batch], device=device)

    def step():
        env.step(td)
        if device != "cpu":
            torch.cuda.synchronize()

    return batch * _rate(step, seconds)


def fft_floor(task: str, batch: int, seconds: float, physics_dtype: torch.dtype) -> float | None:
    """Environment steps per second if a step did nothing but its FFTs (spectral tasks).

    One ETDRK4 step evaluates the nonlinearity 4 times, each an inverse and a forward real
    FFT on the 3/2 grid; a step at the default Δt takes ``Δt / h`` of them. No
    implementation of that scheme steps faster than this on the machine.
    """
    env = make_pde_env(task, num_envs=1, physics_dtype=physics_dtype)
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["burgers", "allen_cahn", "wave"])
    parser.add_argument("--batches", nargs="+", type=int, default=[1, 64])
    parser.add_argument("--seconds", type=float, default=2.0, help="per measurement")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds, best kept")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--physics-dtype", default="float64", choices=["float64", "float32"])
    args = parser.parse_args()
    physics_dtype = getattr(torch, args.physics_dtype)
    torch.set_num_threads(args.threads)
    print(
        f"torch {torch.__version__}, {args.threads} thread(s), device {args.device}, "
        f"physics {args.physics_dtype}, "
        f"best of {args.rounds} interleaved rounds of {args.seconds} s"
    )
    header = f"{'task':<11} {'control-gym':>12}"
    for b in args.batches:
        header += f" {'ours b' + str(b):>12} {'ratio':>8}"
    print(header + "   (environment steps per second)")
    for task in args.tasks:
        # interleaved rounds, best of each: the machine may be shared
        cg, ours = 0.0, dict.fromkeys(args.batches, 0.0)
        for _ in range(args.rounds):
            cg = max(cg, bench_controlgym(task, args.seconds))
            for b in args.batches:
                rate = bench_ours(task, b, args.seconds, args.device, physics_dtype)
                ours[b] = max(ours[b], rate)
        line = f"{task:<11} {cg:>12.1f}"
        for b in args.batches:
            line += f" {ours[b]:>12.1f} {ours[b] / cg:>7.1f}x"
        print(line, flush=True)
        floor = fft_floor(task, max(args.batches), args.seconds, physics_dtype)
        if floor is not None and args.device == "cpu":
            print(
                f"{'':<11} FFTs alone at batch {max(args.batches)}: {floor:.1f} steps/s = "
                f"{floor / cg:.1f}x control-gym (the ceiling of an ETDRK4 at this h here)"
            )


if __name__ == "__main__":
    main()
