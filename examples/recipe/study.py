"""The study protocol's processes: training and sweep commands run a few at a time.

``examples/main_job.py`` trains each model of a study with ``examples/train.py``
and sweeps each run with ``examples/evaluate.py``, one process per run and one
core each; this module runs such commands and says how they go.
"""

from __future__ import annotations

import shlex
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from torchrl_tawm import read_csv

from .checkpoints import checkpoints_in
from .checkpoints import has_checkpoints as _has_checkpoints
from .coverage import BUDGETS
from .envs import describe_draw


def has_checkpoints(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a checkpoint (of a finished or killed run).

    The staging folder of a checkpoint write that a kill interrupted is not one.
    """
    return _has_checkpoints(Path(run_dir) / "checkpoints")


def whole_sweep(csv_path: Path, eval_dts: Sequence[float], episodes: int, models: int) -> bool:
    """Whether ``csv_path`` holds a whole sweep: ``models`` models, ``episodes`` at every Δt.

    A sweep of other Δt, episodes or models is not whole, nor one cut short (a CSV
    written as its episodes finished, before ``evaluate.py`` renamed them whole).
    """
    csv_path = Path(csv_path)
    if not csv_path.is_file():
        return False
    episodes_at: dict[tuple[str, float], set[str]] = {}
    for row in read_csv(csv_path):
        episodes_at.setdefault((row["model"], round(float(row["dt"]), 9)), set()).add(
            row["episode"]
        )
    names = {model for model, _ in episodes_at}
    wanted = {(model, round(float(dt), 9)) for model in names for dt in eval_dts}
    return (
        len(names) == models
        and set(episodes_at) == wanted
        and all(len(found) == episodes for found in episodes_at.values())
    )


def finished_sweep(
    csv_path: Path, run_dir: Path, eval_dts: Sequence[float], episodes: int, models: int
) -> bool:
    """Whether ``csv_path`` holds a whole sweep of ``run_dir``'s last checkpoint.

    Whole (:func:`whole_sweep`) and written after the run's newest checkpoint.
    ``main_job.py --resume`` keeps such a sweep instead of running it again; a sweep cut
    short, of other Δt or episodes, or of older weights, runs again.
    """
    csv_path = Path(csv_path)
    saved = checkpoints_in(Path(run_dir) / "checkpoints")
    if not csv_path.is_file() or not saved:
        return False
    if csv_path.stat().st_mtime <= saved[-1].stat().st_mtime:
        return False
    return whole_sweep(csv_path, eval_dts, episodes, models)


def committed_run(
    out: Path,
    name: str,
    run_dir: Path,
    eval_dts: Sequence[float],
    episodes: int,
    models: int,
    steps: int | None = None,
) -> bool:
    """Whether run ``name`` is on record under ``out`` with no run left to resume.

    On record: its whole sweep ``<out>/runs/<name>.csv`` and its coverage
    ``<out>/coverage/<name>.csv``, as a study commits them, of ``steps`` environment steps
    (its row of ``<out>/coverage/budgets.csv``; ``None``: any). With ``run_dir`` holding no
    checkpoint (a fresh clone: ``runs/`` is not in the repository), ``main_job.py --resume``
    keeps such a run as it is instead of training it again; a run that left checkpoints
    resumes from them, and its sweep is judged by :func:`finished_sweep`.
    """
    out = Path(out)
    if has_checkpoints(run_dir) or not (out / "coverage" / f"{name}.csv").is_file():
        return False
    if steps is not None:
        budgets = out / "coverage" / BUDGETS
        rows = read_csv(budgets) if budgets.is_file() else []
        if [int(r["steps"]) for r in rows if r["run"] == name] != [steps]:
            return False
    return whole_sweep(out / "runs" / f"{name}.csv", eval_dts, episodes, models)


def _last_line(path: Path) -> str:
    if not path.exists():
        return ""
    text = path.read_bytes()[-4000:].decode(errors="replace")
    parts = [p for p in text.replace("\r", "\n").split("\n") if p.strip()]
    return parts[-1].strip() if parts else ""


def run_pool(commands: dict[str, list[str]], logs: Path, jobs: int, poll: float = 20.0) -> None:
    """Run the commands, ``jobs`` at a time, printing each one's last progress line every ``poll`` s.

    Each command's output goes to ``<logs>/<name>.log``. Ctrl-C terminates the
    running ones (``train.py`` checkpoints on SIGTERM) and waits for them.

    Raises:
        RuntimeError: naming the commands that failed and their logs.
    """
    logs.mkdir(parents=True, exist_ok=True)
    pending = list(commands.items())
    running: dict[str, tuple[subprocess.Popen, Path]] = {}
    failed: dict[str, Path] = {}
    next_report = time.monotonic() + poll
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
            time.sleep(min(poll, 0.5))  # a finished command's slot is refilled at once
            report = time.monotonic() >= next_report
            if report:
                next_report = time.monotonic() + poll
            for name, (proc, log) in list(running.items()):
                if proc.poll() is None:
                    if report:
                        print(f"[{name}] running: {_last_line(log)[:150]}", flush=True)
                    continue
                print(f"[{name}] exit {proc.returncode}: {_last_line(log)[:150]}", flush=True)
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


#: model configs that the named variants extend, not studies' models of their own
MODEL_BASES = ("tawm",)


def model_variants(config_dirs: Sequence[Path]) -> list[str]:
    """The models a study can train: the ``model`` configs of ``config_dirs``, less :data:`MODEL_BASES`."""
    names = {path.stem for d in config_dirs for path in (Path(d) / "model").glob("*.yaml")}
    return sorted(name for name in names if name not in MODEL_BASES)


def describe_training(models: dict, default_dt: float, dt_range: tuple[float, float]) -> str:
    """One sentence on how the study's models drew Δt, from their composed configs."""
    samplers: dict[str, list[str]] = {}
    for variant, cfg in models.items():
        if cfg.model.time_aware and cfg.model.get("fixed_dt") is None:
            samplers.setdefault(describe_draw(cfg.dt), []).append(variant)
    fixed = sorted(
        {float(cfg.model.fixed_dt) for cfg in models.values() if cfg.model.get("fixed_dt")}
    )
    parts = [
        f"{', '.join(variants)} trained with Δt ~ {kind} in [{dt_range[0]:g}, {dt_range[1]:g}] s"
        for kind, variants in samplers.items()
    ]
    if fixed:
        parts.append(f"fixed-Δt models at {', '.join(f'{dt:g}' for dt in fixed)} s")
    plan_dts: dict[float, list[str]] = {}
    for variant, cfg in models.items():
        if cfg.model.time_aware and cfg.model.get("plan_dt") is not None:
            plan_dts.setdefault(float(cfg.model.plan_dt), []).append(variant)
    parts += [
        f"{', '.join(variants)} planning with model steps of at least {plan_dt:g} s (plan_dt)"
        for plan_dt, variants in sorted(plan_dts.items())
    ]
    return "; ".join(parts) + f" (the environment's default Δt: {default_dt:g} s)."


def command_line(script: str | Path, argv: Sequence[str] | None = None) -> str:
    """The command a report records: ``python <script> <arguments>``, the script's path from the
    repository root (``examples/main_job.py``, or a lab's ``studies/tools/merge_sweeps.py``).

    ``argv`` are the script's arguments (``None``: this process's), so that a script's
    ``main(argv)`` called in-process records what it was given, not its caller's command line.

    Examples:
        >>> command_line("studies/tools/merge_sweeps.py", ["a.csv", "--out", "my results"])
        "python studies/tools/merge_sweeps.py a.csv --out 'my results'"
    """
    arguments = sys.argv[1:] if argv is None else list(argv)
    path = Path(script)
    if path.is_absolute():
        root = Path(__file__).resolve().parents[2]  # examples/recipe/study.py
        path = path.resolve().relative_to(root) if path.resolve().is_relative_to(root) else path
    return shlex.join(["python", path.as_posix(), *arguments])


def current_commit(cwd: str | Path | None = None) -> str:
    """The repository's commit (``git describe --always --abbrev=7``), ``-dirty`` when a tracked
    file outside ``results/`` differs from it, or ``unknown`` outside git.

    A study writes its records into ``results/`` while it runs and resumes over the ones
    committed there, so those are left out of the check: only a change of the code, configs or
    docs makes a record's commit ``-dirty``.
    """

    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            ["git", *args],
            capture_output=True,
            text=True,
            cwd=cwd or Path(__file__).resolve().parent,
        )

    try:
        described = git("describe", "--always", "--abbrev=7")
    except OSError:
        return "unknown"
    if described.returncode:
        return "unknown"
    changed = git("diff", "--quiet", "HEAD", "--", ":(top)", ":(top,exclude)results")
    return described.stdout.strip() + ("-dirty" if changed.returncode else "")


#: the packages whose versions can change a run's numbers (docs/reliability.md: the same
#: commit in another environment trained other weights)
ENVIRONMENT_PACKAGES = (
    "torch", "torchrl", "tensordict", "numpy", "gymnasium", "mujoco", "dm-control", "metaworld",
)  # fmt: skip


def environment() -> dict[str, str]:
    """The Python, the versions of :data:`ENVIRONMENT_PACKAGES` installed, and the CPU.

    Example:
        >>> found = environment()
        >>> found["torch"] == __import__("torch").__version__ and "cpu" in found
        True
    """
    import platform
    from importlib import metadata

    found = {"python": platform.python_version()}
    for package in ENVIRONMENT_PACKAGES:
        try:
            found[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            continue
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as info:
            names = [
                line.split(":", 1)[1].strip() for line in info if line.startswith("model name")
            ]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    found["cpu"] = cpu
    return found


def describe_environment(found: dict[str, str] | None = None) -> str:
    """``environment()`` as the sentence a report keeps beside its commit.

    Example:
        >>> describe_environment({"python": "3.11.7", "torch": "2.13.0", "cpu": "x86_64"})
        'Environment: python 3.11.7, torch 2.13.0; CPU x86_64.'
    """
    found = dict(environment() if found is None else found)
    cpu = found.pop("cpu", "unknown")
    return "Environment: " + ", ".join(f"{k} {v}" for k, v in found.items()) + f"; CPU {cpu}."


def provenance(
    env: str,
    commit: str | None = None,
    wall_time: float | None = None,
    overrides: Sequence[str] = (),
) -> str:
    """The line a study's report starts its notes with: env config, commit and wall time.

    ``overrides`` are the ones of the env config (``env.*``; others are left out).
    ``tests/test_results.py`` reads the env config back to judge the report's claims again.

    Examples:
        >>> provenance("pendulum", commit="abc1234", wall_time=12.3)
        'Env config: `pendulum`. Commit: `abc1234`. Wall time: 12 s.'
        >>> provenance("metaworld", "abc1234", overrides=["env.task=box-close", "seed=3"])
        'Env config: `metaworld` with `env.task=box-close`. Commit: `abc1234`. Wall time: not recorded.'
    """
    env_overrides = [o for o in overrides if o.startswith("env.")]
    with_ = "".join(f" with `{o}`" if i == 0 else f", `{o}`" for i, o in enumerate(env_overrides))
    line = f"Env config: `{env}`{with_}. Commit: `{commit or current_commit()}`."
    return line + (
        " Wall time: not recorded." if wall_time is None else f" Wall time: {wall_time:.0f} s."
    )


#: each invocation of a study that made records under its ``--out``: its commit, wall time,
#: the runs it swept (each after its training) and its command, one row a run, so that a report assembled over several
#: sessions (``--resume`` keeping what earlier ones committed) says where each record came from
HISTORY = "history.csv"
HISTORY_FIELDS = ("commit", "wall_time_s", "runs", "command", "note")


def record_history(
    out: Path,
    command: str,
    runs: Sequence[str],
    wall_time: float,
    commit: str | None = None,
    note: str = "",
) -> Path:
    """Append one row to ``<out>/history.csv``: the runs (``<variant>-seed<seed>``) one
    invocation made, at ``commit`` (default: :func:`current_commit`) in ``wall_time`` seconds.

    Examples:
        >>> import tempfile
        >>> out = Path(tempfile.mkdtemp())
        >>> path = record_history(out, "python examples/main_job.py", ["a-seed1"], 12.3, "abc1234")
        >>> path.read_text().splitlines()[1]
        'abc1234,12,a-seed1,python examples/main_job.py,'
    """
    import csv

    if not runs:
        raise ValueError("record_history records a run that made something: runs is empty.")
    path = Path(out) / HISTORY
    new = not path.is_file()
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=HISTORY_FIELDS, lineterminator="\n")
        if new:
            writer.writeheader()
        writer.writerow(
            {
                "commit": commit or current_commit(),
                "wall_time_s": f"{wall_time:.0f}",
                "runs": " ".join(sorted(runs)),
                "command": command,
                "note": note,
            }
        )
    return path


def _seed_ranges(seeds: Sequence[int]) -> str:
    """``[200, 201, 202, 205]`` -> ``'200–202, 205'``."""
    spans: list[list[int]] = []
    for seed in sorted(set(seeds)):
        if spans and seed == spans[-1][1] + 1:
            spans[-1][1] = seed
        else:
            spans.append([seed, seed])
    return ", ".join(f"{a}" if a == b else f"{a}–{b}" for a, b in spans)


def _describe_runs(names: Sequence[str]) -> str:
    """``['a-seed1', 'b-seed1', 'a-seed2', 'b-seed2']`` -> ``'a and b, seeds 1–2'``."""
    seeds: dict[str, list[int]] = {}
    for name in names:
        variant, seed = name.rsplit("-seed", 1)
        seeds.setdefault(variant, []).append(int(seed))
    by_seeds: dict[str, list[str]] = {}
    for variant, its in seeds.items():
        by_seeds.setdefault(_seed_ranges(its), []).append(variant)
    return "; ".join(
        f"{' and '.join(variants)}, seed{'s' if any(c in s for c in ',–') else ''} {s}"
        for s, variants in by_seeds.items()
    )


def describe_history(out: Path, runs: Sequence[str], made: Sequence[str] = ()) -> str:
    """The sentence a report keeps on the earlier runs that made its records, or ``""``.

    ``runs`` are the report's runs and ``made`` the ones this invocation made; where it
    made them all, its own commit and wall time say it all. Otherwise each row of
    ``<out>/history.csv`` that made some of ``runs`` is listed, oldest first; runs no row
    names (made before the history was kept) are said to be of unknown provenance.

    Examples:
        >>> import tempfile
        >>> out = Path(tempfile.mkdtemp())
        >>> _ = record_history(out, "python x.py", ["a-seed1", "b-seed1"], 100, "abc1234")
        >>> _ = record_history(out, "python x.py", ["a-seed2", "b-seed2"], 90, "def5678")
        >>> describe_history(out, ["a-seed1", "b-seed1", "a-seed2", "b-seed2"])
        ' Its records were made by 2 runs (history.csv: their commands): a and b, seed 1 at `abc1234` in 100 s; a and b, seed 2 at `def5678` in 90 s.'
    """
    wanted, made = set(runs), set(made)
    if made == wanted:
        return ""
    path = Path(out) / HISTORY
    rows = read_csv(path) if path.is_file() else []
    parts, named = [], set()
    for row in rows:
        names = [n for n in row["runs"].split() if n in wanted]
        if not names:
            continue
        named |= set(names)
        note = f" ({row['note']})" if row.get("note") else ""
        parts.append(
            f"{_describe_runs(names)} at `{row['commit']}` in {row['wall_time_s']} s{note}"
        )
    unknown = sorted(wanted - named)
    said = (
        f" Its records were made by {len(parts)} run{'s' if len(parts) > 1 else ''} "
        f"({HISTORY}: their commands): " + "; ".join(parts) + "."
        if parts
        else ""
    )
    if unknown:
        said += f" {HISTORY} names no run that made those of {_describe_runs(unknown)}."
    return said


def describe_budget(env_cfg, steps: int) -> str:
    """One sentence on a study's steps against the task's published budget, if it has one."""
    published = env_cfg.get("published_steps")
    if not published:
        return ""
    return (
        f" Budget: {steps} environment steps per model, {steps / int(published):.2%} of the "
        f"{int(published):,} of {env_cfg.published_by}."
    )
