"""The main job: TAWM against TD-MPC2 on Pendulum when the control rate changes.

    python examples/main_job.py                     # ~20 minutes on two CPU cores

1. trains TAWM-Euler (Δt ~ log-uniform in [0.01, 0.2] s) and the TD-MPC2 baseline
   (Δt = 0.05 s) at the ``cpu`` preset, side by side, one core each, with the same
   number of environment steps and updates;
2. runs the Δt sweep (0.01 … 0.2 s) for TAWM and for both baseline variants
   (``repeat`` and ``adjusted``);
3. writes ``sweep.csv``, ``sweep.png``, ``sweep.md`` and ``command.txt`` under ``--out``
   and prints the table and the verdict.

Training logs and checkpoints go to ``--runs``; a killed job continues where it
stopped when run again with ``--resume``.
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


def _run_parallel(commands: dict[str, list[str]], logs: Path, poll: float = 20.0) -> None:
    """Run the commands side by side, printing each one's last progress line now and then."""
    logs.mkdir(parents=True, exist_ok=True)
    procs = {}
    for name, cmd in commands.items():
        log = logs / f"{name}.log"
        print(f"[{name}] {shlex.join(cmd)}\n        log: {log}", flush=True)
        procs[name] = (subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT), log)
    try:
        while any(p.poll() is None for p, _ in procs.values()):
            time.sleep(poll)
            for name, (proc, log) in procs.items():
                state = "running" if proc.poll() is None else f"exit {proc.returncode}"
                print(f"[{name}] {state}: {_last_line(log)[:150]}", flush=True)
    except KeyboardInterrupt:
        for proc, _ in procs.values():
            proc.terminate()  # train.py checkpoints on SIGTERM before it exits
        for proc, _ in procs.values():
            proc.wait()
        raise
    failed = {n: log for n, (p, log) in procs.items() if p.returncode != 0}
    if failed:
        raise RuntimeError("failed: " + ", ".join(f"{n} (see {log})" for n, log in failed.items()))


def verdict(rows: list[dict], train_dt: float, high_dt: float = 0.1) -> list[str]:
    """The claims of the main job, checked on the sweep's rows."""
    from torchrl_tawm.evaluation import summarize

    summary = summarize(rows)
    by = {(s["model"], s["dt"]): s for s in summary}
    models = sorted({s["model"] for s in summary})
    tawm = [m for m in models if m.startswith("tawm")]
    baselines = [m for m in models if m.startswith("baseline")]
    lines = []
    for t in tawm:
        for dt in sorted({s["dt"] for s in summary}):
            if dt < high_dt:
                continue
            a = by[(t, dt)]
            for b in baselines:
                s = by[(b, dt)]
                gap = a["mean"] - s["mean"]
                clear = gap > a["ci95"] + s["ci95"]
                lines.append(
                    f"Δt={dt:g}: {t} {a['mean']:.3f}±{a['ci95']:.3f} vs {b} "
                    f"{s['mean']:.3f}±{s['ci95']:.3f}: "
                    + ("clearly above" if clear else "NOT clearly above")
                )
        a = by.get((t, train_dt))
        for b in baselines:
            s = by.get((b, train_dt))
            if a is None or s is None:
                continue
            within = abs(a["mean"] - s["mean"]) <= a["ci95"] + s["ci95"]
            lines.append(
                f"Δt={train_dt:g} (training): {t} {a['mean']:.3f}±{a['ci95']:.3f} vs {b} "
                f"{s['mean']:.3f}±{s['ci95']:.3f}: "
                + ("within noise" if within else ("above" if a["mean"] > s["mean"] else "BELOW"))
            )
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8000, help="environment steps per model")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default="cpu")
    parser.add_argument("--episodes", type=int, default=10, help="episodes per model and Δt")
    parser.add_argument("--out", default="results/pendulum_main")
    parser.add_argument("--runs", default="runs/pendulum_main")
    parser.add_argument("--resume", action="store_true", help="continue killed training runs")
    parser.add_argument("--skip-training", action="store_true", help="evaluate existing runs")
    parser.add_argument("overrides", nargs="*", help="extra Hydra overrides for train.py")
    args = parser.parse_args(argv)

    out, runs = Path(args.out), Path(args.runs)
    out.mkdir(parents=True, exist_ok=True)
    (out / "command.txt").write_text(shlex.join([sys.executable, *sys.argv]) + "\n")
    started = time.perf_counter()
    run_dirs = {
        "tawm": runs / f"tawm-euler-seed{args.seed}",
        "baseline": runs / f"baseline-seed{args.seed}",
    }
    if not args.skip_training:
        common = [
            f"seed={args.seed}",
            f"total_steps={args.steps}",
            "threads=1",
            "progress=true",
            f"model.preset={args.preset}",
            *(["resume=true"] if args.resume else []),
            *args.overrides,
        ]
        commands = {
            name: [
                sys.executable,
                str(HERE / "train.py"),
                f"model={'tawm' if name == 'tawm' else 'baseline'}",
                f"run_dir={run_dir}",
                *common,
            ]
            for name, run_dir in run_dirs.items()
        }
        _run_parallel(commands, runs / "logs")
        print(f"training done in {time.perf_counter() - started:.0f} s", flush=True)

    sweep_commands = {
        f"sweep-{name}": [
            sys.executable,
            str(HERE / "evaluate.py"),
            str(run_dir),
            "--out",
            str(out),
            "--episodes",
            str(args.episodes),
            "--name",
            f"sweep-{name}",
            "--threads",
            "1",
        ]
        for name, run_dir in run_dirs.items()
    }
    _run_parallel(sweep_commands, runs / "logs")

    from torchrl_tawm.evaluation import markdown_table, plot_sweep, read_csv, write_csv

    rows = [row for name in run_dirs for row in read_csv(out / f"sweep-{name}.csv")]
    write_csv(rows, out / "sweep.csv")
    plot_sweep(
        rows,
        out / "sweep.png",
        title="Pendulum-v1: time-averaged reward vs Δt",
        train_dt=(0.01, 0.2),
    )
    table = markdown_table(rows)
    lines = verdict(rows, train_dt=0.05)
    (out / "sweep.md").write_text(
        f"# Pendulum-v1 Δt sweep\n\nCommand: `{shlex.join(sys.argv)}`\n\n"
        f"{args.steps} environment steps per model, preset `{args.preset}`, seed {args.seed}, "
        f"{args.episodes} episodes per Δt; time-averaged reward, mean ± 95% CI (n episodes).\n\n"
        + table
        + "\n"
        + "\n".join(f"- {line}" for line in lines)
        + "\n"
    )
    print(table)
    print("\n".join(lines))
    print(f"wrote {out}/sweep.csv, sweep.png, sweep.md in {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
