"""The training recipe and the Δt sweep, run for real at the ``tiny`` preset."""

import os
import re
import shutil
import signal
import subprocess
import time
from types import SimpleNamespace

import pytest
import torch
from helpers import (
    STUDY_CONFIG,
    compose_cfg,
    run_example,
    run_main_job,
    run_train,
    start_training,
    stderr_tail,
)
from torchrl.checkpoint import Checkpoint, resolve_checkpoint_path


def test_recipe_trains_and_writes_checkpoint_and_log(tmp_path):
    result = run_train("total_steps=120", "checkpoint.interval=60", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    path = resolve_checkpoint_path(tmp_path / "run" / "checkpoints")
    state = Checkpoint.read_component(path, "run_state")
    assert state["collected_frames"] == 120
    # one update per step from the 50th (the last seed step) on, plus the burst of 10
    assert state["updates"] == (120 - 50 + 1) + 10
    logs = list((tmp_path / "run").rglob("*.csv"))
    by_name = {p.relative_to(tmp_path / "run").as_posix(): p for p in logs}
    episode_log = by_name["logs/scalars/train/episode_return.csv"]
    assert len(episode_log.read_text().strip().splitlines()) >= 1  # at least one 2-s episode
    assert "logs/scalars/train/loss_consistency.csv" in by_name


def test_killed_run_resumes(tmp_path):
    from recipe.training import TrainingRun

    run_dir = tmp_path / "run"
    proc = start_training(run_dir, "total_steps=200", "checkpoint.interval=60")
    checkpoints = run_dir / "checkpoints"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if checkpoints.is_dir() and any(
            p.name.startswith("checkpoint") for p in checkpoints.iterdir()
        ):
            break
        time.sleep(0.2)
    assert proc.poll() is None, stderr_tail(proc)
    proc.send_signal(signal.SIGKILL)  # no chance to save anything more
    proc.wait()
    saved_path = resolve_checkpoint_path(checkpoints)
    saved_step = Checkpoint.read_component(saved_path, "run_state")["collected_frames"]
    assert 60 <= saved_step < 200

    cfg = compose_cfg(
        "total_steps=200", "checkpoint.interval=60", f"run_dir={run_dir}", "resume=true"
    )
    run = TrainingRun(cfg)
    assert run.run_state["collected_frames"] == saved_step
    fresh = TrainingRun(compose_cfg("total_steps=200", f"run_dir={tmp_path / 'other'}"))
    Checkpoint(loss_module=fresh.loss).load(saved_path, components={"loss_module"})
    resumed, reloaded = run.loss.state_dict(), fresh.loss.state_dict()
    assert resumed.keys() == reloaded.keys()
    for key in resumed:
        torch.testing.assert_close(resumed[key], reloaded[key], rtol=0, atol=0, msg=key)
    summary = run.run()
    assert summary["collected_frames"] == 200
    final = resolve_checkpoint_path(checkpoints)
    assert Checkpoint.read_component(final, "run_state")["collected_frames"] == 200


def test_resume_errors(tmp_path):
    from recipe.training import TrainingRun

    with pytest.raises(FileNotFoundError, match="no checkpoint to resume"):
        TrainingRun(compose_cfg(f"run_dir={tmp_path / 'none'}", "resume=true"))
    result = run_train("total_steps=60", "checkpoint.interval=30", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    before = sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir())
    with pytest.raises(FileExistsError, match="already holds checkpoints"):
        TrainingRun(compose_cfg(f"run_dir={tmp_path / 'run'}"))
    with pytest.raises(ValueError, match="another model or environment.*model.preset"):
        TrainingRun(compose_cfg(f"run_dir={tmp_path / 'run'}", "resume=true", "model.preset=cpu"))
    assert sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir()) == before


def test_sweep_writes_csv_and_plot(tmp_path, monkeypatch):
    import recipe.sweep
    from recipe.sweep import sweep

    from torchrl_tawm import read_csv

    for model in ("tawm", "baseline"):
        result = run_train(f"model={model}", "total_steps=60", f"run_dir={model}", cwd=tmp_path)
        assert result.returncode == 0, result.stderr[-3000:]
    rows = sweep(
        [str(tmp_path / "tawm"), str(tmp_path / "baseline")],
        tmp_path / "out",
        eval_dts=[0.05, 0.2],
        episodes=3,
        num_envs=2,
        progress=False,
        echo=False,
    )
    models = {r["model"] for r in rows}
    assert models == {"tawm-euler", "baseline-repeat", "baseline-adjusted"}
    assert len(rows) == 3 * 2 * 3
    assert (tmp_path / "out" / "sweep.png").stat().st_size > 10_000
    report = (tmp_path / "out" / "sweep.md").read_text()
    assert report.startswith("# Pendulum-v1 Δt sweep\n")
    table, acting = report.split("## Claims")[0].split("How hard each model acts")
    for cells in (table, acting):  # the metric's table, then action_rms's
        assert sum(line.count("(n=3)") for line in cells.splitlines() if line.startswith("|")) == 6
    # the claims: 0.2 s above the training Δt against both variants; at 0.05 s the two
    # variants are one policy on the same episodes, one claim
    assert report.count("| 0.2 | tawm-euler | baseline-") == 2
    assert report.count("| 0.05 (train) | tawm-euler | baseline-adjusted = baseline-repeat |") == 1
    assert "dev initial states" in report
    assert {(r["role"], r["episode_set"]) for r in rows} == {
        ("time-aware", "dev"), ("fixed-dt", "dev")
    }  # fmt: skip
    steps = {(r["model"], float(r["dt"])): int(r["steps"]) for r in rows}
    assert steps[("tawm-euler", 0.05)] == 40 and steps[("tawm-euler", 0.2)] == 10
    assert not (tmp_path / "out" / "sweep.csv.partial").exists()

    # a sweep cut short keeps its episodes under another name: a CSV at the sweep's own name
    # is always whole, so a study that finds it there skips the run
    run_agents = recipe.sweep.run_agents

    def cut_short(*args, on_record, **kwargs):
        seen = []

        def record(row):
            on_record(row)
            seen.append(row)
            if len(seen) == 2:
                raise KeyboardInterrupt

        return run_agents(*args, on_record=record, **kwargs)

    monkeypatch.setattr(recipe.sweep, "run_agents", cut_short)
    with pytest.raises(KeyboardInterrupt):
        sweep([str(tmp_path / "tawm")], tmp_path / "cut", eval_dts=[0.05, 0.2], episodes=3,
              num_envs=1, progress=False, echo=False)  # fmt: skip
    assert not (tmp_path / "cut" / "sweep.csv").exists()
    assert len(read_csv(tmp_path / "cut" / "sweep.csv.partial")) == 2
    monkeypatch.undo()

    # at the training Δt both baseline variants are one policy, run once for both
    def returns(model, dt):
        return [r["return"] for r in rows if r["model"] == model and float(r["dt"]) == dt]

    assert returns("baseline-repeat", 0.05) == returns("baseline-adjusted", 0.05)
    # evaluate.py --baseline-plan-steps: the baseline plans with two model steps per action
    result = run_example(
        "evaluate.py", "baseline", "--out", "far", "--dts", "0.05", "--episodes", "2",
        "--num-envs", "2", "--baseline-variants", "adjusted", "--baseline-plan-steps", "2",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    far = read_csv(tmp_path / "far" / "sweep.csv")
    assert {r["model"] for r in far} == {"baseline-adjusted-plan_steps2"}
    assert [r["return"] for r in far] != returns("baseline-adjusted", 0.05)[:2]
    for bad in ("0", "two"):
        result = run_example(
            "evaluate.py", "baseline", "--out", "bad", "--baseline-plan-steps", bad, cwd=tmp_path
        )
        assert result.returncode == 2
        assert f"expected a positive integer, got '{bad}'" in result.stderr
    assert not (tmp_path / "bad").exists()


def test_run_plans_with_its_plan_dt_and_the_sweep_can_change_it(tmp_path):
    from recipe.models import load_run
    from recipe.sweep import sweep

    result = run_train("total_steps=60", "run_dir=run", cwd=tmp_path)  # Pendulum: plan_dt 0.1
    assert result.returncode == 0, result.stderr[-3000:]
    cfg, parts, _ = load_run(tmp_path / "run")
    assert cfg.model.plan_dt == 0.1 and parts.planner.plan_dt == 0.1

    def returns(**kwargs):
        rows = sweep(
            [str(tmp_path / "run")], tmp_path / "out", eval_dts=[0.01], episodes=2,
            num_envs=2, progress=False, echo=False, **kwargs,
        )  # fmt: skip
        return {r["model"] for r in rows}, [r["return"] for r in rows]

    own, with_own = returns()
    off, without = returns(plan_dt="off")
    other, _ = returns(plan_dt=0.03)
    assert (own, off, other) == (
        {"tawm-euler"},
        {"tawm-euler-plan_dt-off"},
        {"tawm-euler-plan_dt0.03"},
    )
    assert with_own != without  # the run's plan_dt reaches the planner at 0.01 s
    # acting with training's exploration noise: recorded apart, other actions, reproducible
    exploring, noisy = returns(exploration="random")
    assert exploring == {"tawm-euler-exploring"}
    assert noisy != with_own and returns(exploration="random")[1] == noisy
    with pytest.raises(ValueError, match="exploration must be one of"):
        returns(exploration="greedy")
    result = run_example("evaluate.py", "run", "--out", "x", "--plan-dt", "fast", cwd=tmp_path)
    assert result.returncode == 2 and "expected seconds or 'off', got 'fast'" in result.stderr
    assert not (tmp_path / "x").exists()


def test_the_sweep_evaluates_under_other_deployment_timing(tmp_path):
    from recipe.models import load_run
    from recipe.sweep import deploy_timing, sweep

    late = ("timing.latency=[0.2,0.6]", "model.name=tawm-late", "run_dir=late")
    for overrides in (("run_dir=plain",), late):
        result = run_train("total_steps=60", *overrides, cwd=tmp_path)
        assert result.returncode == 0, result.stderr[-3000:]

    def rows(runs, **kwargs):
        out = sweep(
            [str(tmp_path / run) for run in runs], tmp_path / "out", eval_dts=[0.05],
            episodes=2, num_envs=2, progress=False, echo=False, **kwargs,
        )  # fmt: skip
        grouped = {}
        for row in out:
            grouped.setdefault(row["model"], []).append(row["return"])
        return grouped

    nominal = rows(["plain", "late"], planner_latency="off")
    delayed = rows(["plain", "late"], latency=0.5, jitter=0.1)
    assert set(nominal) == {"tawm-euler", "tawm-late-planner-latency-off"}
    assert set(delayed) == {"tawm-euler", "tawm-late"}  # auto: as each was trained
    assert delayed["tawm-euler"] != nominal["tawm-euler"]  # the evaluation env is late
    forced = rows(["plain"], latency=0.5, jitter=0.1, planner_latency="on")
    assert set(forced) == {"tawm-euler-planner-latency-on"}
    assert forced["tawm-euler-planner-latency-on"] != delayed["tawm-euler"]
    # what deploy_timing sets: the nominal Δt under jitter, the latency as asked
    cfg, parts, _ = load_run(tmp_path / "late")
    assert parts.planner.latency and cfg.timing.latency == [0.2, 0.6]
    deploy_timing(cfg, parts, {"jitter": 0.1, "latency": None, "latency_per_step": False})
    assert parts.planner.control_dt_key == "dt_nominal" and not parts.planner.latency
    with pytest.raises(ValueError, match="planner_latency must be 'auto', 'on' or 'off'"):
        sweep([str(tmp_path / "plain")], tmp_path / "bad", planner_latency="yes")


def test_sweep_errors(tmp_path):
    from recipe.sweep import sweep

    with pytest.raises(FileNotFoundError, match="No run or checkpoint"):
        sweep([str(tmp_path / "missing")], tmp_path / "out", episodes=1)
    result = run_train("total_steps=60", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    with pytest.raises(ValueError, match="outside the range"):
        sweep([str(tmp_path / "run")], tmp_path / "out", eval_dts=[5.0], episodes=1)
    assert not (tmp_path / "out" / "sweep.csv").exists()


@pytest.mark.parametrize(
    "env_overrides",
    [
        ["env=pde-wave", "num_envs=2"],
        ["env=metaworld", "env.task=assembly"],
        ["env=dmc-cartpole-swingup", "env.episode_time=2.0"],
    ],
    ids=["pde-wave", "metaworld", "dmc-cartpole"],
)
def test_recipe_runs_on_other_environments(tmp_path, env_overrides):
    result = run_train(
        *env_overrides,
        "total_steps=60",
        "seed_steps=40",
        "seed_updates=2",
        "run_dir=run",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    state = Checkpoint.read_component(
        resolve_checkpoint_path(tmp_path / "run" / "checkpoints"), "run_state"
    )
    assert state["collected_frames"] >= 60 and state["updates"] > 0


def test_configure_torch_flushes_denormals():
    from recipe.runtime import configure_torch

    torch.set_flush_denormal(False)  # a TrainingRun built earlier in this process set it
    denormal = torch.tensor([1e-39])  # stored as 0 if made while flushing
    assert (denormal * 1.0).item() > 0.0
    try:
        configure_torch(None)
        assert (denormal * 1.0).item() == 0.0
    finally:
        torch.set_flush_denormal(False)


def test_configure_torch_threads_by_preset():
    from recipe.runtime import configure_torch

    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        configure_torch(None, "1M")  # torch's default is kept for the large presets
        assert torch.get_num_threads() == 2
        configure_torch(None, "cpu")  # one thread is faster for the small ones
        assert torch.get_num_threads() == 1
        configure_torch(2, "cpu")  # an explicit count wins
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
        torch.set_flush_denormal(False)


def test_main_job_trains_sweeps_and_writes_the_verdict(tmp_path):
    import csv

    from torchrl_tawm import read_csv

    result = run_main_job(
        "--steps", "120",
        "--preset", "tiny",
        "--episodes", "2",
        "--out", str(tmp_path / "out"),
        "--runs", str(tmp_path / "runs"),
        "seed_steps=50", "seed_updates=10", "batch_size=16", "env.episode_time=1.0",
        "progress=false",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    with (tmp_path / "out" / "sweep.csv").open() as file:
        rows = list(csv.DictReader(file))
    models = {"tawm-euler", "baseline-repeat", "baseline-adjusted"}
    assert {r["model"] for r in rows} == models
    assert len(rows) == len(models) * 5 * 2  # five evaluation Δt, two episodes each
    report = (tmp_path / "out" / "sweep.md").read_text()
    assert report.startswith("# Pendulum-v1 Δt sweep\n")
    assert "## Claims" in report and "| 0.05 (train) | tawm-euler |" in report
    assert "120 environment steps" in report and "uniform" in report
    assert "from the dev initial states" in report and "Margin of the claims" in report
    claims = [line for line in report.split("## Claims")[1].splitlines() if line.startswith("| 0")]
    # seven claims: 0.1 and 0.2 s above against both variants, then 0.05 s at the training Δt,
    # 0.01 and 0.02 s below it, where the variants are one policy (one claim each)
    assert [line.split(" | ")[0] for line in claims] == [
        "| 0.1", "| 0.1", "| 0.2", "| 0.2", "| 0.05 (train)", "| 0.01", "| 0.02",
    ]  # fmt: skip
    # one trained model per method: the episodes are the unit, and the summary says so
    assert all(" 2 episodes |" in line for line in claims)
    assert "speaks for those models only" in report
    assert (tmp_path / "out" / "sweep.png").stat().st_size > 0
    # both budgets of each run, and its data by Δt, beside the sweep and in its report
    coverage = tmp_path / "out" / "coverage"
    with (coverage / "budgets.csv").open() as file:
        budgets = {r["run"]: r for r in csv.DictReader(file)}
    assert sorted(budgets) == ["baseline-seed0", "tawm-euler-seed0"]
    assert {r["steps"] for r in budgets.values()} == {"120"}
    assert (coverage / "tawm-euler-seed0.csv").exists() and (coverage / "coverage.png").exists()
    episodes = sorted(p.name for p in (coverage / "episodes").glob("*.csv"))
    assert episodes == ["baseline-seed0.csv", "tawm-euler-seed0.csv"]
    assert (coverage / "learning.png").stat().st_size > 0
    assert "The training runs' budgets" in report and "| tawm-euler | 1 | 120 |" in report
    # the run that made the records, in the history a report over later sessions reads
    (made,) = read_csv(tmp_path / "out" / "history.csv")
    assert made["runs"] == "baseline-seed0 tawm-euler-seed0"
    assert made["command"].startswith("python examples/main_job.py --steps 120 ")
    assert f"Commit: `{made['commit']}`. Wall time: {made['wall_time_s']} s." in report
    assert "Its records were made by" not in report  # this run made them all

    # run again with --resume: the runs are finished and their sweeps whole, so both are kept
    sweeps = sorted((tmp_path / "out" / "runs").glob("*.csv"))
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sweeps}
    resume = (
        "--steps", "120", "--preset", "tiny", "--episodes", "2",
        "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs"), "--resume",
        "seed_steps=50", "seed_updates=10", "batch_size=16", "env.episode_time=1.0",
        "progress=false",
    )  # fmt: skip
    again = run_main_job(*resume, cwd=tmp_path)
    assert again.returncode == 0, again.stderr[-3000:]
    assert re.findall(r"\[sweep-(\S+)\] kept", again.stdout) == [
        "baseline-seed0",
        "tawm-euler-seed0",
    ]
    assert "evaluate.py" not in again.stdout
    assert {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sweeps} == before
    with (tmp_path / "out" / "sweep.csv").open() as file:
        assert list(csv.DictReader(file)) == rows

    # a fresh clone of the results: no runs, the sweeps and coverage on record; both are kept
    shutil.rmtree(tmp_path / "runs")
    fresh = run_main_job(*resume, cwd=tmp_path)
    assert fresh.returncode == 0, fresh.stderr[-3000:]
    assert re.findall(r"\[(\S+)\] kept: its sweep and coverage are on record", fresh.stdout) == [
        "baseline-seed0",
        "tawm-euler-seed0",
    ]
    assert "train.py" not in fresh.stdout and "evaluate.py" not in fresh.stdout
    assert {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sweeps} == before
    with (tmp_path / "out" / "sweep.csv").open() as file:
        assert list(csv.DictReader(file)) == rows
    report = (tmp_path / "out" / "sweep.md").read_text()
    assert "| tawm-euler | 1 | 120 |" in report
    # neither later run made a record: the history keeps one row, the report names it
    assert read_csv(tmp_path / "out" / "history.csv") == [made]
    assert (
        f"Its records were made by 1 run (history.csv: their commands): baseline and "
        f"tawm-euler, seed 0 at `{made['commit']}` in {made['wall_time_s']} s." in report
    )


def _sweep_rows(models, dts, episodes):
    return [
        {"model": m, "integrator": "none", "seed": 0, "dt": dt, "episode": e,
         "time_avg_reward": -1.0}
        for m in models for dt in dts for e in range(episodes)
    ]  # fmt: skip


def test_finished_sweep_is_whole_and_newer_than_the_runs_last_checkpoint(tmp_path):
    from recipe.study import finished_sweep

    from torchrl_tawm import write_csv

    run = tmp_path / "run"
    (run / "checkpoints" / "checkpoint-000000000100").mkdir(parents=True)
    dts, variants = [0.01, 0.05, 0.2], ["baseline-repeat", "baseline-adjusted"]
    path = write_csv(_sweep_rows(variants, dts, 3), tmp_path / "sweep.csv")
    assert finished_sweep(path, run, dts, episodes=3, models=2)
    assert not finished_sweep(path, run, dts, episodes=4, models=2)  # other episodes
    assert not finished_sweep(path, run, [*dts, 0.5], episodes=3, models=2)  # a Δt missing
    assert not finished_sweep(path, run, dts, episodes=3, models=1)  # other models
    assert not finished_sweep(tmp_path / "none.csv", run, dts, episodes=3, models=2)
    assert not finished_sweep(path, tmp_path / "untrained", dts, episodes=3, models=2)
    cut = write_csv(_sweep_rows(variants, dts, 3)[:-1], tmp_path / "cut.csv")  # interrupted
    assert not finished_sweep(cut, run, dts, episodes=3, models=2)
    # a checkpoint written after the sweep: the sweep is of older weights
    newer = run / "checkpoints" / "checkpoint-000000000200"
    newer.mkdir()
    os.utime(newer, ns=(path.stat().st_mtime_ns + 10**9,) * 2)
    assert not finished_sweep(path, run, dts, episodes=3, models=2)


def test_committed_run_needs_a_whole_sweep_its_coverage_and_no_run_to_resume(tmp_path):
    from recipe.study import committed_run

    from torchrl_tawm import write_csv

    dts, out, run = [0.01, 0.05], tmp_path / "out", tmp_path / "runs" / "tawm-euler-seed3"
    (out / "coverage").mkdir(parents=True)
    write_csv(_sweep_rows(["tawm-euler"], dts, 2), out / "runs" / "tawm-euler-seed3.csv")
    assert not committed_run(out, "tawm-euler-seed3", run, dts, episodes=2, models=1)  # no coverage
    (out / "coverage" / "tawm-euler-seed3.csv").write_text("octave,transitions\n")
    assert committed_run(out, "tawm-euler-seed3", run, dts, episodes=2, models=1)
    # of the study's steps, by its row of budgets.csv
    (out / "coverage" / "budgets.csv").write_text("run,steps\ntawm-euler-seed3,120\n")
    assert committed_run(out, "tawm-euler-seed3", run, dts, episodes=2, models=1, steps=120)
    assert not committed_run(out, "tawm-euler-seed3", run, dts, episodes=2, models=1, steps=240)
    # a sweep cut short (evaluate.py writes its CSV as episodes finish) is not on record
    write_csv(_sweep_rows(["tawm-euler"], dts, 2)[:-1], out / "runs" / "tawm-euler-seed3.csv")
    assert not committed_run(out, "tawm-euler-seed3", run, dts, episodes=2, models=1)
    write_csv(_sweep_rows(["tawm-euler"], dts, 2), out / "runs" / "tawm-euler-seed3.csv")
    # a run that left a checkpoint resumes from it instead
    (run / "checkpoints" / "checkpoint-000000000100").mkdir(parents=True)
    assert not committed_run(out, "tawm-euler-seed3", run, dts, episodes=2, models=1)


def test_a_report_over_several_sessions_names_the_run_that_made_each_record(tmp_path):
    from recipe.study import describe_history, record_history

    runs = [f"{v}-seed{s}" for v in ("tawm-euler", "baseline") for s in (200, 201, 202, 204)]
    # records kept from runs before any history: said, not invented
    assert describe_history(tmp_path, runs) == (
        " history.csv names no run that made those of baseline and tawm-euler, seeds 200–202, 204."
    )
    record_history(tmp_path, "python a.py", runs[:2] + runs[4:6], 1516, "b201153", note="by hand")
    record_history(tmp_path, "python b.py", ["tawm-euler-seed202", "other-seed9"], 830, "5584c24")
    said = describe_history(tmp_path, runs, made=["tawm-euler-seed202"])
    assert said == (
        " Its records were made by 2 runs (history.csv: their commands): baseline and "
        "tawm-euler, seeds 200–201 at `b201153` in 1516 s (by hand); tawm-euler, seed 202 at "
        "`5584c24` in 830 s. history.csv names no run that made those of baseline, seeds "
        "202, 204; tawm-euler, seed 204."
    )
    # a report whose every run this invocation made says so in its own commit and wall time
    assert describe_history(tmp_path, runs, made=runs) == ""
    with pytest.raises(ValueError, match="runs is empty"):
        record_history(tmp_path, "python c.py", [], 1.0)


def test_main_job_skip_training_without_runs_writes_nothing(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "sweep.md").write_text("an earlier report\n")
    result = run_main_job(
        "--skip-training", "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "no"),
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode != 0
    assert "FileNotFoundError" in result.stderr
    assert re.search(r"hold no checkpoints: .*baseline-seed0", result.stderr)
    assert (tmp_path / "out" / "sweep.md").read_text() == "an earlier report\n"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["sweep.md"]


def test_main_job_trains_a_held_out_sets_own_seeds_by_default(tmp_path):
    # --episode-set durations: config.yaml's durations_seeds, not the final set's or the test's
    result = run_main_job(
        "--skip-training", "--episode-set", "durations", "--runs", str(tmp_path / "no"),
        "--out", str(tmp_path / "out"), cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode != 0
    assert re.search(r"hold no checkpoints: .*baseline-seed300\b", result.stderr)
    assert "seed200" not in result.stderr and "seed100" not in result.stderr


def test_main_job_takes_the_task_from_an_env_config(tmp_path):
    # the runs' and results' default folders are named after the env config; Hydra
    # overrides may come before and after the options
    result = run_main_job("env=pde-wave", "--skip-training", "num_envs=2", cwd=tmp_path)
    assert result.returncode != 0
    assert "unrecognized arguments" not in result.stderr
    assert re.search(r"FileNotFoundError: .*runs/pde-wave_main/tawm-euler-seed0", result.stderr)
    assert not (tmp_path / "results").exists()


def test_study_notes_say_how_each_model_drew_and_plans_at_dt():
    from recipe.config import compose_config
    from recipe.study import describe_training

    models = {v: compose_config([f"model={v}"]) for v in ("tawm-euler", "baseline")}
    assert describe_training(models, 0.05, (0.01, 0.2)) == (
        "tawm-euler trained with Δt ~ uniform per episode in [0.01, 0.2] s; fixed-Δt models at "
        "0.05 s; tawm-euler planning with model steps of at least 0.1 s (plan_dt) (the "
        "environment's default Δt: 0.05 s)."
    )
    models = {
        v: compose_config([f"model={v}", STUDY_CONFIG])
        for v in ("tawm-euler-no-plan-dt", "baseline")
    }
    assert "plan_dt" not in describe_training(models, 0.05, (0.01, 0.2))


def test_study_budget_is_stated_against_the_published_one():
    from recipe.config import compose_config
    from recipe.study import describe_budget

    dmc = compose_config(["env=dmc-cartpole-swingup"]).env
    assert describe_budget(dmc, 8000) == (
        " Budget: 8000 environment steps per model, 0.20% of the 4,000,000 of TD-MPC2 on DMC "
        "(its results/tdmpc2/*.csv run to 4M steps)."
    )
    assert "0.80% of the 1,000,000 of the TAWM paper on Wave" in describe_budget(
        compose_config(["env=pde-wave"]).env, 8000
    )
    assert describe_budget(compose_config().env, 8000) == ""  # Pendulum: no published budget


# The study's models as the main job trained them before they were model configs (Hydra
# overrides of model=tawm or model=baseline): the entries that differ from TAWM-Euler's, and
# the Δt sampler of the time-aware ones. Each config must compose to the same settings, with
# make_tawm's defaults (dt_encoding, simnorm, discount_dt_ref) left null; since issue 13 the
# time-aware ones plan with Pendulum's plan_dt (0.1 s since its second change) unless they say
# otherwise.
PREVIOUS_VARIANTS = {
    "tawm-euler": ({}, "uniform"),
    "tawm-rk4": ({"integrator": "rk4"}, "uniform"),
    "tawm-euler-loguniform": ({}, "loguniform"),
    "tawm-euler-simnorm-increment": ({"simnorm": "increment"}, "uniform"),
    "tawm-euler-dt-tau": ({"dt_encoding": "tau"}, "uniform"),
    "tawm-euler-discount-rate": ({"discount_dt_ref": 0.05}, "uniform"),
    "tawm-euler-no-plan-dt": ({"plan_dt": None}, "uniform"),
    "tawm-euler-plan-dt0.05": ({"plan_dt": 0.05}, "uniform"),
    "baseline": (
        {"time_aware": False, "integrator": "none", "fixed_dt": 0.05, "plan_dt": None},
        None,
    ),
    "oracle-dt0.1": (
        {"time_aware": False, "integrator": "none", "fixed_dt": 0.1, "plan_dt": None},
        None,
    ),
}


@pytest.mark.parametrize("variant", sorted(PREVIOUS_VARIANTS))
def test_model_configs_are_the_main_jobs_models(variant):
    from recipe.config import compose_config, config_dirs
    from recipe.envs import make_sampler
    from recipe.study import model_variants

    from torchrl_tawm import FixedDt, LogUniformDt, UniformDt

    assert variant in model_variants(config_dirs([STUDY_CONFIG]))
    cfg = compose_config([f"model={variant}", STUDY_CONFIG])
    assert cfg.total_steps == 8000 and cfg.eval_episodes == 30
    assert cfg.model.name == variant and cfg.model.preset == "cpu"
    differs, sampler = PREVIOUS_VARIANTS[variant]
    expected = dict(
        time_aware=True, integrator="euler", dt_encoding=None, simnorm=None,
        discount_dt_ref=None, fixed_dt=None, plan_dt=0.1,
    )  # fmt: skip
    expected.update(differs)
    assert {key: cfg.model.get(key) for key in expected} == expected
    classes = {"uniform": UniformDt, "loguniform": LogUniformDt, None: FixedDt}
    assert type(make_sampler(cfg, 0)) is classes[sampler]
    assert bool(cfg.model.get("reference", False)) == (variant == "oracle-dt0.1")


def test_default_config_is_the_main_jobs_and_dt_follows_the_env():
    from recipe.config import compose_config

    cfg = compose_config()
    assert (cfg.model.name, cfg.dt.kind, cfg.total_steps) == ("tawm-euler", "uniform", 8000)
    wave = compose_config(["env=pde-wave"]).dt  # chosen by results/pde-wave/coverage
    assert (wave.kind, wave.segment_time, wave.balanced) == ("loguniform", 1.0, True)
    assert "segment_time" not in compose_config(["env=pde-burgers"]).dt  # the paper's draw
    assert compose_config(["dt=loguniform"]).dt.kind == "loguniform"  # the command line wins


def test_make_model_passes_only_the_options_a_config_sets(monkeypatch):
    from recipe import models
    from recipe.config import compose_config

    calls = []
    # the parts' planner only receives the training range: a namespace stands in for it
    built = SimpleNamespace(planner=SimpleNamespace())
    monkeypatch.setattr(models, "make_tawm", lambda env, **kwargs: calls.append(kwargs) or built)
    models.make_model(compose_config(["model=tawm-euler-dt-tau", STUDY_CONFIG]), env=None)
    models.make_model(compose_config(["model=baseline"]), env=None)
    tawm, baseline = calls
    assert tawm["dt_encoding"] == "tau" and tawm["integrator"] == "euler"
    assert "simnorm" not in tawm and "discount_dt_ref" not in tawm
    assert tawm["plan_dt"] == 0.1  # Pendulum's env config
    assert baseline["integrator"] == "none" and baseline["time_aware"] is False
    assert "dt_encoding" not in baseline and "simnorm" not in baseline
    assert "plan_dt" not in baseline


def test_episode_steps_follows_the_library_rule():
    from recipe.config import compose_config
    from recipe.envs import episode_steps

    from torchrl_tawm.dt import episode_steps as rule

    cfg = compose_config()
    assert [episode_steps(cfg, dt) for dt in (0.03, 0.05, 0.2)] == [334, 200, 50]
    assert episode_steps(cfg, 0.03) == rule(0.03, 10.0)
    wave = compose_config(["env=pde-wave"])
    assert [episode_steps(wave, dt) for dt in (0.01, 0.03, 1.0)] == [500, 334, 100]


def test_gym_actions_are_scaled_by_torchrl():
    from recipe.config import compose_config
    from recipe.envs import make_base_env
    from torchrl.envs import ActionScaling

    from torchrl_tawm import FixedDt

    env = make_base_env(compose_config(), FixedDt(0.05), seed=0)
    assert any(isinstance(t, ActionScaling) for t in env.transform)
    assert env.action_spec.space.low.item() == -1.0 and env.action_spec.space.high.item() == 1.0
    td = env.reset()
    td["action"] = torch.tensor([0.5])
    env.step(td)
    # Pendulum's torque bound is 2: the planner's 0.5 is a torque of 1.0
    assert env.base_env._env.unwrapped.last_u == pytest.approx(1.0)
    env.close()


def test_recipe_trains_a_few_hundred_steps_on_dmc(tmp_path):
    # DeepMind Control cartpole-swingup, Δt drawn per episode in [0.01, 0.16] s, 2-s episodes
    result = run_train(
        "env=dmc-cartpole-swingup",
        "env.episode_time=2.0",
        "total_steps=300",
        "seed_steps=100",
        "seed_updates=10",
        "run_dir=run",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    path = resolve_checkpoint_path(tmp_path / "run" / "checkpoints")
    state = Checkpoint.read_component(path, "run_state")
    assert state["collected_frames"] == 300
    assert state["updates"] == (300 - 100 + 1) + 10
    assert state["episodes"] >= 2


def test_a_simulated_time_budget_is_the_steps_whose_data_span_it(tmp_path):
    from recipe.coverage import run_coverage, run_episodes, steps_for_simulated_time

    cfg = compose_cfg("seed=3")  # TAWM, Δt uniform per 2-s episode in [0.01, 0.2] s
    steps = steps_for_simulated_time(cfg, 9.0)
    result = run_train("seed=3", f"total_steps={steps}", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    budget, bins = run_coverage(tmp_path / "run")
    # the run's own data: the steps asked for, spanning 9 s to within its last decision
    assert budget["steps"] == budget["buffer_transitions"] == steps
    assert 9.0 <= budget["simulated_time"] < 9.0 + 0.2
    assert steps_for_simulated_time(cfg, budget["simulated_time"]) == steps
    assert sum(b["transitions"] for b in bins) == steps
    assert sum(b["time"] for b in bins) == pytest.approx(budget["simulated_time"], abs=1e-3)
    assert [(b["dt_low"], b["dt_high"]) for b in bins] == [
        (0.01, 0.02), (0.02, 0.04), (0.04, 0.08), (0.08, 0.16), (0.16, 0.2)
    ]  # fmt: skip
    # its training episodes: every transition in one, in the order they were collected
    episodes = run_episodes(tmp_path / "run")
    assert len(episodes) == budget["episodes"]
    assert sum(e["steps"] for e in episodes) == steps
    assert [e["last_step"] for e in episodes] == sorted(e["last_step"] for e in episodes)
    assert episodes[-1]["last_step"] == steps - 1
    assert sum(e["steps"] * e["dt"] for e in episodes) == pytest.approx(9.0, abs=0.2)
    assert all(e["dt_low"] <= e["dt"] <= e["dt_high"] for e in episodes)
    assert {e["success"] for e in episodes} == {""}  # Pendulum has no success
    # another seed draws other Δt: other steps for the same time
    assert steps_for_simulated_time(compose_cfg("seed=4"), 9.0) != steps
    # a fixed-Δt baseline needs time / Δt
    assert steps_for_simulated_time(compose_cfg("model=baseline"), 9.0) == 180
    with pytest.raises(ValueError, match="seconds must be positive"):
        steps_for_simulated_time(cfg, 0.0)
    with pytest.raises(ValueError, match="counted for one environment in one process"):
        steps_for_simulated_time(compose_cfg("num_envs=2"), 9.0)
    result = run_main_job("--steps", "10", "--simulated-time", "9", cwd=tmp_path)
    assert result.returncode == 2 and "two budgets: give one" in result.stderr


def test_meta_world_decision_span_is_the_simulators_clock():
    pytest.importorskip("metaworld")
    from recipe.coverage import steps_for_simulated_time
    from recipe.envs import decision_span, make_env, make_sampler

    from torchrl_tawm.envs.metaworld import simulated_time

    cfg = compose_cfg("env=metaworld", "env.task=reach", "model=baseline")
    env = make_env(cfg, make_sampler(cfg, 0), 0)
    td = env.reset()
    start = simulated_time(env)
    env.rollout(4, auto_reset=False, tensordict=td)
    # the MuJoCo clock advances decision_span x Δt per decision, which the records count
    assert simulated_time(env) - start == pytest.approx(4 * decision_span(cfg.env) * 0.0025)
    env.close()
    assert steps_for_simulated_time(cfg, 4.99) == 200  # 25 ms a decision at 2.5 ms
    assert decision_span(compose_cfg().env) == 1.0
    with pytest.raises(ValueError, match="decision_span must be positive"):
        decision_span(compose_cfg("+env.decision_span=0").env)


def test_dmc_workers_whose_episodes_end_at_different_steps_step_on():
    from recipe.envs import make_env, make_sampler

    # jitter: the two episodes of 0.3 s take different numbers of decisions, so the SerialEnv
    # steps one worker while the other waits (its float64 observations are cast in the worker)
    cfg = compose_cfg(
        "env=dmc-cartpole-swingup",
        "num_envs=2",
        "env.episode_time=0.3",
        "timing.jitter=0.5",
        "timing.jitter_bound=1.9",
        "model.fixed_dt=0.02",
    )
    env = make_env(cfg, make_sampler(cfg, 0), 0)
    td = env.rollout(40, break_when_any_done=False, break_when_all_done=True)
    ends = [int(d.nonzero()[0, 0]) for d in td["next", "done"].squeeze(-1)]
    assert ends[0] != ends[1]
    assert td["next", "observation"].dtype == torch.float32


def test_dt_configs_for_balanced_and_within_episode_draws(tmp_path):
    from recipe.coverage import run_coverage, steps_for_simulated_time
    from recipe.envs import make_env, make_sampler
    from recipe.resume import dt_transforms

    def transform(env):
        (found,) = dt_transforms(env)
        return found

    from torchrl_tawm import LogUniformDt, TransitionBalancedDt

    # the paper's per-episode draw is kept as it is
    plain = compose_cfg("dt=loguniform")
    assert type(make_sampler(plain, 0)) is LogUniformDt
    assert transform(make_env(plain, make_sampler(plain, 0), 0)).redraws is False
    # balanced per episode: weighed by the env config's episode (2 s here)
    cfg = compose_cfg("dt=loguniform-balanced")
    sampler = make_sampler(cfg, 0)
    assert isinstance(sampler, TransitionBalancedDt) and sampler.limits["max_time"] == 2.0
    assert 0.01 <= make_env(cfg, sampler, 0).reset()["dt"].item() <= 0.2
    # within-episode redraws: every decision, or segments of a span, balanced over it
    cfg = compose_cfg("dt=loguniform-segments")
    env = make_env(cfg, make_sampler(cfg, 0), 0)
    assert transform(env).segment_steps == 1
    dt = env.rollout(5)["dt"].flatten()
    assert (dt[1:] != dt[:-1]).all()
    cfg = compose_cfg(
        "dt=loguniform-segments", "dt.segment_steps=null", "dt.segment_time=0.5", "dt.balanced=true"
    )
    sampler = make_sampler(cfg, 0)
    assert sampler.limits == {"max_time": 0.5, "min_steps": None, "max_steps": None}
    assert transform(make_env(cfg, sampler, 0)).segment_time == 0.5
    with pytest.raises(ValueError, match="every 1 decision"):
        cfg = compose_cfg("dt=loguniform-segments", "dt.balanced=true")
        make_env(cfg, make_sampler(cfg, 0), 0)
    with pytest.raises(ValueError, match="episode_decisions"):
        make_sampler(compose_cfg("env=metaworld", "dt=loguniform-balanced"), 0)
    with pytest.raises(ValueError, match="redraws Δt within episodes"):
        steps_for_simulated_time(compose_cfg("dt=loguniform-segments"), 9.0)
    # a run with segments trains, and its coverage counts its transitions
    result = run_train(
        "dt=loguniform-segments", "dt.segment_steps=7", "total_steps=120", "run_dir=run",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    budget, bins = run_coverage(tmp_path / "run")
    assert budget["steps"] == sum(b["transitions"] for b in bins) == 120


@pytest.mark.parametrize(
    "variant, kind, segment_steps, segment_time, balanced",
    [
        ("tawm-euler-loguniform-balanced", "loguniform", None, None, True),
        ("tawm-euler-loguniform-per-step", "loguniform", 1, None, False),
        ("tawm-euler-loguniform-segments", "loguniform", None, 1.0, True),
        ("tawm-euler-uniform-per-step", "uniform", 1, None, False),
    ],
)
def test_coverage_arm_configs(variant, kind, segment_steps, segment_time, balanced):
    from recipe.config import compose_config
    from recipe.envs import make_env, make_sampler, redraws

    from torchrl_tawm import LogUniformDt, TransitionBalancedDt, UniformDt

    cfg = compose_config(["env=dmc-cartpole-swingup", f"model={variant}", STUDY_CONFIG])
    assert cfg.model.name == variant and cfg.model.time_aware and cfg.model.fixed_dt is None
    assert cfg.dt.kind == kind
    assert redraws(cfg.dt) == {
        "per_step": False, "segment_steps": segment_steps, "segment_time": segment_time
    }  # fmt: skip
    sampler = make_sampler(cfg, 0)
    target = {"loguniform": LogUniformDt, "uniform": UniformDt}[kind]
    assert type(sampler) is (TransitionBalancedDt if balanced else target)
    if balanced:  # each draw weighed by the decisions of what it lasts
        assert sampler.limits["max_time"] == (segment_time or float(cfg.env.episode_time))
    cfg = compose_config(
        [f"model={variant}", STUDY_CONFIG]
    )  # on Pendulum too (an episode of 200 decisions)
    dt = make_env(cfg, make_sampler(cfg, 0), 0).rollout(12)["dt"].flatten()
    assert ((dt >= cfg.env.dt_min) & (dt <= cfg.env.dt_max)).all()
    assert bool((dt[1:] != dt[:-1]).all()) == (segment_steps == 1)


def test_pde_action_limit_maps_the_planners_range_onto_it():
    from recipe.config import compose_config
    from recipe.envs import make_env, make_sampler

    def rollout(limit, action):
        cfg = compose_config(["env=pde-wave", f"env.action_limit={limit}", "num_envs=2"])
        env = make_env(cfg, make_sampler(cfg, 0), 0)
        assert (env.action_spec.space.low == -1).all() and (env.action_spec.space.high == 1).all()
        env.set_seed(0)
        return env.rollout(3, lambda td: td.set("action", torch.full((2, 8), action)))

    small, full = rollout(0.1, 1.0), rollout(1.0, 0.1)  # the planner's 1 is 0.1 of force
    assert torch.allclose(small["next", "observation"], full["next", "observation"], atol=1e-6)
    assert torch.allclose(small["next", "reward"], full["next", "reward"], rtol=1e-5)
    clipped = rollout(1.0, 1.0)
    assert (clipped["next", "reward"] < small["next", "reward"]).all()
    with pytest.raises(ValueError, match="env.action_limit must be positive, got 0.0"):
        cfg = compose_config(["env=pde-wave", "env.action_limit=0"])
        make_env(cfg, make_sampler(cfg, 0), 0)


def test_scaled_seed_actions_put_small_actions_in_the_data(tmp_path):
    from recipe.coverage import training_data
    from recipe.training import TrainingRun

    rms = {}
    for scale in ("null", "uniform"):
        TrainingRun(
            compose_cfg("env=pde-wave", f"seed_action_scale={scale}", "total_steps=120",
                        "seed_steps=100", "seed_updates=2", f"run_dir={tmp_path / scale}")
        ).run()  # fmt: skip
        _, _, data = training_data(tmp_path / scale)
        rms[scale] = data["action"].pow(2).mean(-1).sqrt()
    seeded, scaled = rms["null"][:100], rms["uniform"][:100]
    # TD-MPC2's uniform draws in 8 dimensions: rms near 1/√3, none small
    assert abs(float(seeded.mean()) - 3**-0.5) < 0.05 and float(seeded.min()) > 0.25
    # scaled by u ~ U(0, 1): half the size on average, and small ones among them
    assert abs(float(scaled.mean()) - 0.5 * 3**-0.5) < 0.06 and float((scaled < 0.1).sum()) >= 5
    assert float(scaled.abs().max()) <= 1.0
    # the planner acts after the seed phase either way
    assert float(rms["uniform"][100:].mean()) > 0


def test_scaled_random_actions_need_bounds_symmetric_about_zero():
    from recipe.envs import ScaledRandomActions
    from torchrl.data import Bounded

    from torchrl_tawm.envs import WaveEnv

    env = WaveEnv()
    env.action_spec = Bounded(low=0.0, high=1.0, shape=env.action_spec.shape)
    with pytest.raises(ValueError, match=r"bounds symmetric about it, got low \[\[0.0"):
        ScaledRandomActions(env)


def test_plot_learning_draws_training_episodes_and_refuses_none(tmp_path):
    from recipe.coverage import EPISODE_FIELDS, plot_learning

    with pytest.raises(FileNotFoundError, match="holds no training episodes"):
        plot_learning(tmp_path)
    (tmp_path / "episodes").mkdir()
    for run, model, dt, low, high in [
        ("a-seed0", "a", 0.0025, 0.002, 0.004),
        ("b-seed0", "b", 0.03, 0.016, 0.032),
    ]:
        rows = [",".join(EPISODE_FIELDS)]
        rows += [f"{run},{model},0,{k},{100 * k + 99},100,{dt},{low},{high},1.5,{k % 2}"
                 for k in range(20)]  # fmt: skip
        (tmp_path / "episodes" / f"{run}.csv").write_text("\n".join(rows) + "\n")
    path = plot_learning(tmp_path, windows=4)
    assert path == tmp_path / "learning.png" and path.stat().st_size > 0


def test_the_recipes_time_aware_planner_warns_outside_its_training_range():
    from recipe.config import compose_config
    from recipe.envs import make_env, make_sampler
    from recipe.models import make_model

    from torchrl_tawm import FixedDt

    cfg = compose_config(["model.preset=tiny"])
    env = make_env(cfg, make_sampler(cfg, 0), 0)
    parts = make_model(cfg, env)
    assert parts.planner.train_dt_range == (0.01, 0.2)  # env/pendulum.yaml's dt_min, dt_max
    baseline = make_model(compose_config(["model=baseline", "model.preset=tiny"]), env)
    assert baseline.planner.train_dt_range is None  # it reads no Δt
    far = make_env(cfg, FixedDt(0.5), 0)
    with pytest.warns(UserWarning, match=r"plans at Δt = 0.5 s, outside the model's training"):
        parts.planner(far.reset())


def test_the_main_job_compares_its_default_run_with_its_record(tmp_path, monkeypatch, capsys):
    import main_job
    from recipe.config import compose_config

    record = tmp_path / "results" / "pendulum" / "main"
    record.mkdir(parents=True)
    (record / "sweep.csv").write_text("model,return\nbaseline,-1.5\ntawm,-0.5\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.csv").write_text("model,return\nbaseline,-1.5\ntawm,-0.5\n")
    monkeypatch.setattr(main_job, "RECORDS", tmp_path / "results")
    study = SimpleNamespace(cfg=compose_config([]), out=out)
    assert main_job.compare_with_record(study) is True
    assert "same bytes as the committed record results/pendulum/main/sweep.csv" in (
        capsys.readouterr().out
    )
    (out / "sweep.csv").write_text("model,return\nbaseline,-1.5\ntawm,-0.4\n")
    assert main_job.compare_with_record(study) is False
    assert "NOT the committed record results/pendulum/main/sweep.csv: 1 of 3 lines differ" in (
        capsys.readouterr().out
    )
    other = SimpleNamespace(cfg=compose_config(["env=pde-wave"]), out=out)
    assert main_job.compare_with_record(other) is None  # no record of that task's main job


def test_per_seed_states_give_each_training_seed_its_own_episodes(monkeypatch):
    from recipe import sweep as sweep_module
    from recipe.config import episode_seed

    seen = []
    monkeypatch.setattr(
        sweep_module, "dt_sweep", lambda *args, env_seed, **kwargs: seen.append(env_seed) or []
    )

    def base_of(seed, states, model="model=tawm-euler"):
        seen.clear()
        sweep_module.run_agents(
            compose_cfg(model, f"seed={seed}"), [], [0.05], episodes=1, num_envs=1,
            episode_set="test", states=states,
        )  # fmt: skip
        return seen[0]

    assert base_of(0, "shared") == base_of(1, "shared") == episode_seed("test")
    own = {seed: base_of(seed, "per-seed") for seed in (0, 1, 2)}
    assert len(set(own.values())) == 3 and episode_seed("test") not in own.values()
    # TAWM and TD-MPC2 of one training seed start from the same states: still paired
    assert base_of(1, "per-seed", "model=baseline") == own[1] == episode_seed("test", 1)
    with pytest.raises(ValueError, match="states must be one of"):
        base_of(0, "crossed")


def test_main_job_equal_updates_gives_a_simulated_time_budget_the_steps_budgets_updates(tmp_path):
    import csv

    result = run_main_job(
        "--simulated-time", "9", "--equal-updates", "--preset", "tiny", "--episodes", "1",
        "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs"),
        "total_steps=120", "seed_steps=50", "seed_updates=10", "batch_size=16",
        "env.episode_time=1.0", "progress=false",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    with (tmp_path / "out" / "coverage" / "budgets.csv").open() as file:
        budgets = {r["model"]: r for r in csv.DictReader(file)}
    # both span 9 s of simulated time, in their own steps, with the updates of 120 steps
    assert {r["updates"] for r in budgets.values()} == {str(10 + 71)}
    assert budgets["baseline"]["steps"] == "180"  # 9 s at its 0.05 s
    assert int(budgets["tawm-euler"]["steps"]) < 180
    assert (
        "with the updates of a run of config.yaml's total_steps"
        in (tmp_path / "out" / "sweep.md").read_text()
    )
    refused = run_main_job("--equal-updates", cwd=tmp_path)
    assert refused.returncode == 2 and "over a --simulated-time one" in refused.stderr


def test_a_records_commit_is_dirty_for_changed_code_not_for_records_being_written(tmp_path):
    from recipe.study import current_commit

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    assert current_commit(tmp_path) == "unknown"  # not a repository
    git("init", "-q")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "sweep.csv").write_text("a\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    head = current_commit(tmp_path)
    assert len(head) == 7 and not head.endswith("-dirty")
    # a study resuming over its committed records rewrites them: the code is still the commit's
    (tmp_path / "results" / "sweep.csv").write_text("a\nb\n")
    assert current_commit(tmp_path) == head
    assert current_commit(tmp_path / "results") == head  # from any folder of the repository
    (tmp_path / "code.py").write_text("x = 2\n")
    assert current_commit(tmp_path) == f"{head}-dirty"
