"""Behaviour fingerprints: short runs of the recipe whose checksums are committed.

    python tests/fingerprints/record.py --check            # recompute every fingerprint, compare
    python tests/fingerprints/record.py --write NAME ...   # re-record some (all without NAME)

Each fingerprint trains one model with ``examples/train.py`` (past the seed phase, so
that the planner collects and the updates run), sweeps it with ``examples/evaluate.py``
over two Δt, and hashes what shows behaviour: the final checkpoint's ``loss_module``
tensors (names, dtypes, shapes and bytes, read through ``torchrl.checkpoint`` so that a
change of file layout alone does not count), the training episodes' returns and the
sweep rows' returns. Both scripts run in subprocesses from this checkout, one thread
each, as a study's runs do. ``fingerprints.json`` beside this file holds, per
fingerprint, its overrides, its checksum and the commit and date it was recorded at.

A changed checksum is a change of behaviour: the records under ``results/`` made before
it cannot be made again at this commit. Re-record with ``--write`` and add a CHANGELOG
line naming those records (docs/reliability.md, "Behaviour fingerprints").
"""

from __future__ import annotations

import argparse
import csv
import datetime
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import torch
from torchrl.checkpoint import Checkpoint, resolve_checkpoint_path

ROOT = Path(__file__).resolve().parents[2]
RECORDS = Path(__file__).resolve().parent / "fingerprints.json"
sys.path.insert(0, str(ROOT / "examples"))
from recipe.study import environment  # noqa: E402

# What every fingerprint shares: the study's seed and threads, a seed phase of 200
# random steps (the cpu preset's batch of 64 sub-trajectories needs 192 transitions) and
# a burst of 100 updates, then 100 steps collected by the planner with one update each.
# The presets, samplers and plan_dt are each env and model config's own.
COMMON = [
    "seed=100",
    "threads=1",
    "seed_steps=200",
    "seed_updates=100",
    "total_steps=300",
    "log=csv",
    "progress=false",
]

#: name -> (train.py overrides, evaluate.py options): the families and options the studies use
FINGERPRINTS: dict[str, tuple[list[str], list[str]]] = {
    # TAWM-Euler at the cpu preset, Δt ~ U[0.01, 0.2] per episode, planning with plan_dt 0.1
    "pendulum-tawm-euler": (
        ["env=pendulum", "model=tawm-euler", "env.episode_time=2.0"],
        ["--dts", "0.02", "0.2"],
    ),
    # TD-MPC2 at 0.05 s, swept as both baseline variants (repeat, adjusted)
    "pendulum-baseline": (
        ["env=pendulum", "model=baseline", "env.episode_time=2.0"],
        ["--dts", "0.02", "0.2", "--baseline-variants", "repeat", "adjusted"],
    ),
    # TAWM-Euler with the balanced per-episode draw (TransitionBalancedDt), DMControlDtAdapter
    "dmc-cartpole-swingup-tawm-euler": (
        ["env=dmc-cartpole-swingup", "model=tawm-euler", "env.episode_time=2.0"],
        ["--dts", "0.02", "0.16"],
    ),
    # TAWM-Euler on faucet-open as its study ran it (no Δt_max schedule), decisions of 10·Δt
    "metaworld-faucet-open-tawm-euler": (
        [
            "env=metaworld",
            "env.task=faucet-open",
            "env.dt_max_schedule=null",
            "model=tawm-euler",
            "env.episode_decisions=50",
        ],
        ["--dts", "0.0025", "0.02"],
    ),
    # TAWM-RK4 (the PDE studies' integrator) on Wave with its 1-s segment draw
    "pde-wave-tawm-rk4": (
        ["env=pde-wave", "model=tawm-rk4", "env.episode_time=2.0", "env.episode_min_steps=2"],
        ["--dts", "0.05", "0.5"],
    ),
}


def _run(command: list[str], log: Path) -> None:
    """Run one recipe script from this checkout; raise with the end of its log if it fails."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    with open(log, "w") as out:
        done = subprocess.run(command, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)
    if done.returncode != 0:
        tail = "".join(log.read_text().splitlines(keepends=True)[-30:])
        raise RuntimeError(f"{' '.join(command)} exited {done.returncode}:\n{tail}")


def _returns(path: Path) -> list[str]:
    """The ``return`` column of a recipe CSV (sweep rows), or a logger scalar's values, as written."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if rows and "return" in rows[0]:
        i = rows[0].index("return")
        key = [rows[0].index(k) for k in ("model", "dt", "episode")]
        return [",".join([*(r[k] for k in key), r[i]]) for r in rows[1:]]
    return [",".join(r) for r in rows]  # logger CSV: step,value


def behaviour_digest(run_dir: Path, sweep_csv: Path) -> str:
    """SHA-256 over a run's final ``loss_module`` tensors, its training returns and its sweep rows."""
    h = hashlib.sha256()
    state = Checkpoint.read_component(
        resolve_checkpoint_path(run_dir / "checkpoints"), "loss_module"
    )
    for key in sorted(state):
        value = state[key]
        if isinstance(value, torch.Tensor):
            value = value.detach().cpu().contiguous()
            h.update(f"{key} {value.dtype} {tuple(value.shape)}\n".encode())
            h.update(value.numpy().tobytes())
        else:
            h.update(f"{key} {value!r}\n".encode())
    for line in _returns(run_dir / "logs" / "scalars" / "train" / "episode_return.csv"):
        h.update(f"train {line}\n".encode())
    for line in _returns(sweep_csv):
        h.update(f"sweep {line}\n".encode())
    return h.hexdigest()


def fingerprint(name: str, workdir: Path) -> str:
    """Train and sweep fingerprint ``name`` under ``workdir``; its checksum."""
    overrides, sweep_options = FINGERPRINTS[name]
    run_dir = workdir / name
    run_dir.mkdir(parents=True)
    train = [sys.executable, "examples/train.py", *COMMON, *overrides, f"run_dir={run_dir}"]
    _run(train, workdir / f"{name}-train.log")
    evaluate = [
        sys.executable, "examples/evaluate.py", str(run_dir), "--out", str(workdir / "sweeps"),
        "--name", name, "--episodes", "1", "--num-envs", "1", "--threads", "1",
        "--episode-set", "test", *sweep_options,
    ]  # fmt: skip
    _run(evaluate, workdir / f"{name}-sweep.log")
    return behaviour_digest(run_dir, workdir / "sweeps" / f"{name}.csv")


def read_records(path: Path = RECORDS) -> dict[str, dict]:
    """The committed fingerprints (``{}`` before the first is recorded)."""
    return json.loads(path.read_text()) if path.exists() else {}


def mismatch_message(name: str, recorded: dict, sha: str, found: dict | None = None) -> str:
    """What a changed fingerprint means and what to do about it.

    ``found`` is this environment (:func:`recipe.study.environment`); where it differs from the
    recorded one, the message says so first: the same code in another environment trains
    other weights (docs/reliability.md), so the records are then not for the code to answer.

    Examples:
        >>> recorded = {"sha256": "ab" * 32, "commit": "d1ac208", "date": "2026-12-24",
        ...             "overrides": ["env=pendulum"], "environment": {"numpy": "2.2.6"}}
        >>> print(mismatch_message("pendulum-tawm-euler", recorded, "cd" * 32).split(", this")[0])
        Fingerprint 'pendulum-tawm-euler' changed: recorded abababababababab at commit d1ac208 (2026-12-24)
        >>> print(mismatch_message("p", recorded, "cd" * 32, {"numpy": "2.3.0"}).split(":")[0])
        The environment differs from the one fingerprint 'p' was recorded in
    """
    recorded_env = recorded.get("environment", {})
    differs = sorted(
        f"{k} {recorded_env.get(k, 'absent')} -> {found.get(k, 'absent')}"
        for k in set(recorded_env) | set(found or {})
        if found is not None and recorded_env.get(k) != found.get(k)
    )
    first = (
        f"The environment differs from the one fingerprint {name!r} was recorded in: "
        f"{'; '.join(differs)}. Make the environment the recorded one (the README's commands), "
        "or, if the new one is to stay, re-record and say so in CHANGELOG.md. "
        if differs
        else ""
    )
    return first + (
        f"Fingerprint {name!r} changed: recorded {recorded['sha256'][:16]} at commit "
        f"{recorded['commit']} ({recorded['date']}), this checkout gives {sha[:16]}. The recipe's "
        f"behaviour changed (train.py {' '.join(recorded['overrides'])}): records under results/ "
        f"made before this change cannot be made again. If the change is intended, re-record "
        f"with `python tests/fingerprints/record.py --write {name}` and add a CHANGELOG.md line "
        f"saying what changed and which records under results/ (their sweep.md `Commit:`) were "
        f"made before it; if not, find the change that did it (docs/reliability.md, "
        f"'Behaviour fingerprints')."
    )


def _commit() -> str:
    out = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    )
    return out.stdout.strip() or "unknown"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="compare with fingerprints.json")
    mode.add_argument("--write", action="store_true", help="record into fingerprints.json")
    parser.add_argument("names", nargs="*", help=f"default: all of {sorted(FINGERPRINTS)}")
    parser.add_argument("--keep", default=None, help="keep the runs under this folder")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.names) - set(FINGERPRINTS))
    if unknown:
        parser.error(f"unknown fingerprints {unknown}; known: {sorted(FINGERPRINTS)}")
    names = args.names or list(FINGERPRINTS)
    records = read_records()
    failed = []
    with tempfile.TemporaryDirectory(prefix="fingerprints-") as tmp:
        workdir = Path(args.keep or tmp)
        for name in names:
            sha = fingerprint(name, workdir)
            print(f"{name} {sha}", flush=True)
            if args.write:
                records[name] = {
                    "overrides": [*COMMON, *FINGERPRINTS[name][0]],
                    "sweep": FINGERPRINTS[name][1],
                    "sha256": sha,
                    "commit": _commit(),
                    "date": datetime.date.today().isoformat(),
                    "environment": environment(),
                }
            elif name not in records:
                failed.append(f"Fingerprint {name!r} is not recorded: run --write {name}.")
            elif records[name]["sha256"] != sha:
                failed.append(mismatch_message(name, records[name], sha, environment()))
    if args.write:
        RECORDS.write_text(json.dumps(records, indent=2, sort_keys=True) + "\n")
    for message in failed:
        print(message, file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
