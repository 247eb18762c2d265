"""The main job: TAWM against TD-MPC2 on Pendulum when the control rate changes.

    python examples/main_job.py                     # ~16 minutes on two idle CPU cores

1. trains TAWM-Euler (Δt ~ uniform in [0.01, 0.2] s per 10-s episode, so that its
   transitions are log-uniform in Δt) and the TD-MPC2 baseline
   (Δt = 0.05 s) at the ``cpu`` preset, side by side, one core each, with the same
   number of environment steps and updates (8000);
2. runs the Δt sweep (0.01 … 0.2 s) for TAWM and for both baseline variants
   (``repeat`` and ``adjusted``);
3. writes ``sweep.csv``, ``sweep.png``, ``sweep.md`` and ``command.txt`` under ``--out``
   and prints the table and the verdict.

Training logs and checkpoints go to ``--runs``; a killed job continues where it
stopped when run again with ``--resume``. The same script runs the studies recorded
under ``results/``, e.g.

    python examples/main_job.py --variants tawm-euler tawm-rk4 baseline --seeds 0 1 2 \
        --out results/pendulum_seeds --runs runs/pendulum_seeds
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def _last_line(path: Path) -> str:
    if not path.exists():
        return ""
    text = path.read_bytes()[-4000:].decode(errors="replace")
    parts = [p for p in text.replace("\r", "\n").split("\n") if p.strip()]
    return parts[-1].strip() if parts else ""


def _run_pool(commands: dict[str, list[str]], logs: Path, jobs: int, poll: float = 20.0) -> None:
    """Run the commands, ``jobs`` at a time, printing each one's last progress line now and then."""
    logs.mkdir(parents=True, exist_ok=True)
    pending = list(commands.items())
    running: dict[str, tuple[subprocess.Popen, Path]] = {}
    failed: dict[str, Path] = {}
    try:
        while pending or running:
            while pending and len(running) < jobs:
                name, cmd = pending.pop(0)
                log = logs / f"{name}.log"
                print(f"[{name}] {shlex.join(cmd)}\n        log: {log}", flush=True)
                running[name] = (
                    subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT),
                    log,
                )
            time.sleep(poll)
            for name, (proc, log) in list(running.items()):
                state = "running" if proc.poll() is None else f"exit {proc.returncode}"
                print(f"[{name}] {state}: {_last_line(log)[:150]}", flush=True)
                if proc.poll() is not None:
                    del running[name]
                    if proc.returncode != 0:
                        failed[name] = log
    except KeyboardInterrupt:
        for proc, _ in running.values():
            proc.terminate()  # train.py checkpoints on SIGTERM before it exits
        for proc, _ in running.values():
            proc.wait()
        raise
    if failed:
        raise RuntimeError("failed: " + ", ".join(f"{n} (see {log})" for n, log in failed.items()))


#: The models a study can train, as Hydra overrides of examples/train.py. TAWM draws Δt
#: uniformly per episode here: Pendulum's episodes last 10 s, so an episode at Δt holds
#: 10/Δt transitions, and uniform episodes make the *transitions* log-uniform in Δt
#: (results/previous_defaults/pendulum_dt_sampler_seed0: at Δt = 0.2 s, -1.05 ± 0.29
#: against -5.09 ± 0.59 with log-uniform episodes).
VARIANTS = {
    "tawm-euler": ["model=tawm", "model.integrator=euler", "dt=uniform"],
    "tawm-rk4": ["model=tawm", "model.integrator=rk4", "dt=uniform"],
    "baseline": ["model=baseline"],
    "tawm-euler-loguniform": ["model=tawm", "dt=loguniform"],
    "tawm-euler-simnorm-increment": ["model=tawm", "model.simnorm=increment", "dt=uniform"],
    "tawm-euler-dt-tau": ["model=tawm", "model.dt_encoding=tau", "dt=uniform"],
    "tawm-euler-discount-rate": ["model=tawm", "model.discount_dt_ref=0.05", "dt=uniform"],
    # a reference, not a competitor: TD-MPC2 trained at 0.1 s, the best a fixed-rate model
    # does there (named so that the verdict leaves it out)
    "oracle-dt0.1": ["model=baseline", "model.fixed_dt=0.1"],
}


#: a fixed-Δt baseline is swept twice: its action held (repeat), ceil(Δt/Δt_train) model steps
BASELINE_RUNS = ("adjusted", "repeat")


#: the words a verdict line ends with when its claim is not shown
NOT_SHOWN = ("NOT clearly above", "BELOW")


def verdict(rows: list[dict], train_dt: float, high_dt: float = 0.1) -> list[str]:
    """The claims of the main job, checked on the sweep's rows.

    Every model meets the same initial states (episode ``i`` of a Δt is seeded alike),
    so the test is the paired one: TAWM is *clearly above* a baseline at a Δt when the
    95% interval of the per-episode difference lies above zero, and *within noise*
    when it contains zero. Each line also gives both models' own intervals.
    """
    from torchrl_tawm.evaluation import paired_difference, summarize

    by = {(s["model"], s["dt"]): s for s in summarize(rows)}
    models = sorted({model for model, _ in by})
    dts = sorted({dt for _, dt in by})
    tawm = [m for m in models if m.startswith("tawm")]
    baselines = [m for m in models if m.startswith("baseline")]

    def line(t: str, b: str, dt: float, label: str) -> str | None:
        a, s, d = by.get((t, dt)), by.get((b, dt)), paired_difference(rows, t, b, dt)
        if a is None or s is None or d is None:
            return None
        low, high = d["mean"] - d["ci95"], d["mean"] + d["ci95"]
        if label == "high":
            word = "clearly above" if low > 0 else NOT_SHOWN[0]
        else:
            word = "within noise" if low <= 0 <= high else ("above" if low > 0 else NOT_SHOWN[1])
        return (
            f"Δt={dt:g}{' (training)' if label == 'train' else ''}: {t} "
            f"{a['mean']:.3f}±{a['ci95']:.3f} vs {b} {s['mean']:.3f}±{s['ci95']:.3f}; "
            f"paired difference {d['mean']:+.3f}±{d['ci95']:.3f} (n={d['n']}): {word}"
        )

    lines = []
    for t in tawm:
        for dt in dts:
            if dt >= high_dt:
                lines += [line(t, b, dt, "high") for b in baselines]
        lines += [line(t, b, train_dt, "train") for b in baselines]
    return [x for x in lines if x is not None]


def _has_checkpoints(run_dir: Path) -> bool:
    directory = run_dir / "checkpoints"
    return directory.is_dir() and any(directory.iterdir())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8000, help="environment steps per model")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument(
        "--variants", nargs="+", default=["tawm-euler", "baseline"], choices=sorted(VARIANTS)
    )
    parser.add_argument("--preset", default="cpu")
    parser.add_argument("--episodes", type=int, default=30, help="episodes per model and Δt")
    parser.add_argument("--jobs", type=int, default=2, help="processes at a time, one core each")
    parser.add_argument("--out", default="results/pendulum_main")
    parser.add_argument("--runs", default="runs/pendulum_main")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the runs that have checkpoints (killed or finished); start the others",
    )
    parser.add_argument("--skip-training", action="store_true", help="evaluate existing runs")
    parser.add_argument("overrides", nargs="*", help="extra Hydra overrides for train.py")
    args = parser.parse_args(argv)

    out, runs = Path(args.out), Path(args.runs)
    run_dirs = {
        f"{variant}-seed{seed}": (variant, runs / f"{variant}-seed{seed}")
        for variant in args.variants
        for seed in args.seeds
    }
    untrained = [str(d) for _, d in run_dirs.values() if not _has_checkpoints(d)]
    if args.skip_training and untrained:  # refused before anything under --out is written
        raise FileNotFoundError(
            f"--skip-training evaluates trained runs, but these hold no checkpoints: "
            f"{', '.join(untrained)}. Train them first (drop --skip-training) or pass the "
            f"--runs directory that holds them."
        )
    out.mkdir(parents=True, exist_ok=True)
    command = shlex.join(["python", *[a for a in sys.argv]])
    (out / "command.txt").write_text(command + "\n")
    started = time.perf_counter()
    if not args.skip_training:
        commands = {
            name: [
                sys.executable,
                str(HERE / "train.py"),
                *VARIANTS[variant],
                f"model.name={variant}",
                f"seed={name.rsplit('seed', 1)[1]}",
                f"run_dir={run_dir}",
                f"total_steps={args.steps}",
                "threads=1",
                f"model.preset={args.preset}",
                *(["resume=true"] if args.resume and _has_checkpoints(run_dir) else []),
                *args.overrides,
            ]
            for name, (variant, run_dir) in run_dirs.items()
        }
        _run_pool(commands, runs / "logs", args.jobs)
        print(f"training done in {time.perf_counter() - started:.0f} s", flush=True)

    # one sweep per run; a baseline's sweeps both variants (repeat, adjusted) and runs the
    # Δt at or below its training Δt once for both, where they are the same policy. Baselines
    # first: they take longest (the adjusted variant plans with more model steps), so the
    # pool keeps both cores busy to the end.
    sweeps = []
    for name, (variant, run_dir) in run_dirs.items():
        if "model=baseline" in VARIANTS[variant]:
            sweeps.append((name, run_dir, ["--baseline-variants", *BASELINE_RUNS]))
        else:
            sweeps.append((name, run_dir, []))
    sweeps.sort(key=lambda job: not job[2])
    sweep_commands = {
        f"sweep-{name}": [
            sys.executable,
            str(HERE / "evaluate.py"),
            str(run_dir),
            "--out",
            str(out / "runs"),
            "--episodes",
            str(args.episodes),
            "--num-envs",
            str(args.episodes),
            "--name",
            name,
            "--threads",
            "1",
            *extra,
        ]
        for name, run_dir, extra in sweeps
    }
    _run_pool(sweep_commands, runs / "logs", args.jobs)

    from torchrl_tawm.evaluation import markdown_table, plot_sweep, read_csv, write_csv

    rows = [row for name, _, _ in sweeps for row in read_csv(out / "runs" / f"{name}.csv")]
    write_csv(rows, out / "sweep.csv")
    plot_sweep(
        rows,
        out / "sweep.png",
        title="Pendulum-v1: time-averaged reward vs Δt",
        train_dt=(0.01, 0.2),
        train_label="TAWM training Δt range (baseline: 0.05 s)",
    )
    table = markdown_table(rows)
    lines = verdict(rows, train_dt=0.05)
    failed = [line for line in lines if line.endswith(NOT_SHOWN)]
    lines.append(
        f"{len(failed)} of {len(lines)} claims not shown"
        if failed
        else f"every claim shown ({len(lines)} comparisons)"
    )
    elapsed = time.perf_counter() - started
    (out / "sweep.md").write_text(
        f"# Pendulum-v1 Δt sweep\n\nCommand: `{command}`\n\n"
        f"{args.steps} environment steps and updates per model, preset `{args.preset}`, seeds "
        f"{args.seeds}, {args.episodes} episodes per seed and Δt; time-averaged reward, mean ± "
        f"95% CI (n episodes). TAWM trained with Δt ~ uniform [0.01, 0.2] s per episode, the baseline "
        f"at 0.05 s. Wall time {elapsed:.0f} s.\n\n"
        + table
        + "\n"
        + "\n".join(f"- {line}" for line in lines)
        + "\n"
    )
    print(table)
    print("\n".join(lines))
    print(f"wrote {out}/sweep.csv, sweep.png, sweep.md in {elapsed:.0f} s")


if __name__ == "__main__":
    main()
