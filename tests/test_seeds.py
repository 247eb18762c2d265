"""seeds=[...]: K seeds' runs in one process, each its solo run but for the batched kernels' rounding."""

import shutil

import numpy as np
import pytest
import torch
from helpers import (
    compose_cfg,
    kill_after_a_new_checkpoint,
    run_main_job,
    run_train,
    start_training,
)
from omegaconf import OmegaConf
from torchrl.checkpoint import Checkpoint, resolve_checkpoint_path

SEEDS = [0, 1]


def _seeds_run(tmp_path, *overrides, name="batched"):
    from recipe.seeds import SeedsRun

    run_dir = f"run_dir={tmp_path / name}" + "-s${seed}"
    return SeedsRun(compose_cfg(f"seeds={SEEDS}", run_dir, *overrides))


def _solo_run(tmp_path, seed, *overrides):
    from recipe.training import TrainingRun

    return TrainingRun(
        compose_cfg(f"seed={seed}", f"run_dir={tmp_path / 'solo'}-s{seed}", *overrides)
    )


def _final(run_dir):
    final = resolve_checkpoint_path(run_dir / "checkpoints")
    return {
        name: Checkpoint.read_component(final, name)
        for name in ("loss_module", "run_state", "rng", "environments")
    }


def _transitions(buffer):
    return buffer[: len(buffer)].to_dict()


def _flat(state, prefix=""):
    """The tensors of a nested state, by dotted name."""
    if isinstance(state, np.ndarray):
        state = torch.from_numpy(state)
    if isinstance(state, torch.Tensor):
        return {prefix: state}
    if isinstance(state, dict):
        items = state.items()
    elif isinstance(state, (list, tuple)):
        items = enumerate(state)
    else:
        return {prefix: state}
    found = {}
    for key, value in items:
        found.update(_flat(value, f"{prefix}.{key}" if prefix else str(key)))
    return found


def _assert_equal(a, b, what):
    a, b = _flat(a), _flat(b)
    assert a.keys() == b.keys(), what
    differ = [
        k
        for k in a
        if (torch.is_tensor(a[k]) and not torch.equal(a[k], b[k]))
        or (not torch.is_tensor(a[k]) and a[k] != b[k])
    ]
    assert differ == [], f"{what}: {len(differ)} of {len(a)} entries differ: {differ[:5]}"


def test_each_seed_draws_what_its_solo_run_draws_and_learns_its_weights(tmp_path):
    # 50 random seed steps, then the burst of 10 seed updates and one: every draw of the seed
    # phase and of the 11 updates (replay samples, loss noise) from the seed's own stream
    settings = ("total_steps=50", "checkpoint.interval=1000")
    seeds_run = _seeds_run(tmp_path, *settings)
    seeds_run.run()
    for index, seed in enumerate(SEEDS):
        solo_run = _solo_run(tmp_path, seed, *settings)
        solo_run.run()
        solo, batched = _final(tmp_path / f"solo-s{seed}"), _final(tmp_path / f"batched-s{seed}")
        for name in ("run_state", "rng", "environments"):
            _assert_equal(batched[name], solo[name], f"seed {seed}'s {name}")
        _assert_equal(
            _transitions(seeds_run.runs[index].replay_buffer),
            _transitions(solo_run.replay_buffer),
            f"seed {seed}'s transitions",
        )
        assert batched["run_state"]["updates"] == 11
        weights_solo, weights = _flat(solo["loss_module"]), _flat(batched["loss_module"])
        assert weights.keys() == weights_solo.keys()
        for key, tensor in weights_solo.items():
            torch.testing.assert_close(weights[key], tensor, rtol=1e-5, atol=1e-6, msg=key)


def test_the_seeds_plan_in_one_search_as_their_solo_planners_do(tmp_path):
    # 20 planned steps after the seed phase: each seed's planner draws from its own stream in
    # the one stacked search, so every draw is its solo run's; the actions (and so the data and
    # the weights) differ from the solo run's only by the batched kernels' rounding
    settings = ("total_steps=70", "checkpoint.interval=1000")
    seeds_run = _seeds_run(tmp_path, *settings)
    assert seeds_run.stacked_planning
    seeds_run.run()
    # each collector's construction runs its policy once to see its outputs (the solo run's
    # does too); every step after the seed phase was planned by the stacked search
    assert [policy.planned_alone for policy in seeds_run.policies] == [1, 1]
    for index, seed in enumerate(SEEDS):
        solo_run = _solo_run(tmp_path, seed, *settings)
        solo_run.run()
        solo, batched = _final(tmp_path / f"solo-s{seed}"), _final(tmp_path / f"batched-s{seed}")
        for name in ("run_state", "rng"):
            _assert_equal(batched[name], solo[name], f"seed {seed}'s {name}")
        mine = _flat(_transitions(seeds_run.runs[index].replay_buffer))
        theirs = _flat(_transitions(solo_run.replay_buffer))
        assert mine.keys() == theirs.keys()
        for key, tensor in theirs.items():
            torch.testing.assert_close(mine[key], tensor, rtol=1e-4, atol=1e-5, msg=key)
        weights_solo, weights = _flat(solo["loss_module"]), _flat(batched["loss_module"])
        for key, tensor in weights_solo.items():
            torch.testing.assert_close(weights[key], tensor, rtol=1e-4, atol=1e-5, msg=key)


def test_a_stopped_and_resumed_seeds_run_ends_where_the_run_straight_through_does(tmp_path):
    # 100 steps straight; and 80 steps (checkpoints at 40 and 80) with seed 1's newest
    # checkpoint lost, as a run stopped between two seeds' writes leaves it, resumed to 100:
    # both seeds go back to step 40 and end bit for bit where the straight run does
    common = ("checkpoint.interval=40", "buffer_size=200")
    straight_run = _seeds_run(tmp_path, "total_steps=100", *common, name="straight")
    straight_run.run()
    _seeds_run(tmp_path, "total_steps=80", *common, name="stopped").run()
    lost = resolve_checkpoint_path(tmp_path / "stopped-s1" / "checkpoints")
    assert lost.name.endswith("80")
    shutil.rmtree(lost)
    resumed = _seeds_run(tmp_path, "total_steps=100", *common, "resume=true", name="stopped")
    assert resumed.runs[0].run_state["collected_frames"] == 40
    assert (tmp_path / "stopped-s0" / "checkpoints" / "checkpoint-000000000080.ahead").is_dir()
    resumed.run()
    for seed in SEEDS:
        straight, again = (
            _final(tmp_path / f"straight-s{seed}"),
            _final(tmp_path / f"stopped-s{seed}"),
        )
        for name, state in straight.items():
            _assert_equal(again[name], state, f"seed {seed}'s {name}")


def test_train_py_trains_the_seeds_into_their_own_run_dirs(tmp_path):
    result = run_train("seeds=[3,4]", "total_steps=60", "run_dir=runs/s${seed}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    for seed in (3, 4):
        final = resolve_checkpoint_path(tmp_path / "runs" / f"s{seed}" / "checkpoints")
        config = OmegaConf.create(Checkpoint.read_component(final, "config"))
        assert (config.seed, config.seeds) == (seed, None)  # the solo run's configuration
        assert Checkpoint.read_component(final, "run_state")["collected_frames"] == 60
    # resumed when every seed is done: nothing trains, and each seed says where it is
    again = run_train(
        "seeds=[3,4]", "total_steps=60", "run_dir=runs/s${seed}", "resume=true", cwd=tmp_path
    )
    assert again.returncode == 0, again.stderr[-3000:]
    assert "already reached 60 >= total_steps=60" in again.stdout
    assert all(f"runs/s{seed}" in again.stdout for seed in (3, 4))


@pytest.mark.parametrize(
    "overrides, error, match",
    [
        (["seeds=[1,1]"], ValueError, "holds a seed twice"),
        (["seeds=[]"], ValueError, "non-empty list"),
        (["seeds=[0,1]", "run_dir=runs/one"], ValueError, r"put \$\{seed\} in it"),
        (
            ["seeds=[0,1]", "collector=multi", "collector.workers=2"],
            ValueError,
            "single collector",
        ),
    ],
)
def test_seeds_that_cannot_run_together_are_refused(overrides, error, match):
    from recipe.seeds import seed_configs

    with pytest.raises(error, match=match):
        seed_configs(compose_cfg(*overrides))


def test_main_job_batch_seeds_trains_each_variant_in_one_process(tmp_path):
    import csv

    result = run_main_job(
        "--batch-seeds", "--seeds", "0", "1",
        "--steps", "100", "--preset", "tiny", "--episodes", "1",
        "--out", str(tmp_path / "out"), "--runs", str(tmp_path / "runs"),
        "seed_steps=50", "seed_updates=10", "batch_size=16", "env.episode_time=1.0",
        "progress=false",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    logs = sorted(p.name for p in (tmp_path / "runs" / "logs").glob("*.log"))
    training = [name for name in logs if not name.startswith("sweep-")]
    assert training == ["baseline-seeds0-1.log", "tawm-euler-seeds0-1.log"]
    with (tmp_path / "out" / "coverage" / "budgets.csv").open() as file:
        budgets = {r["run"]: r["steps"] for r in csv.DictReader(file)}
    assert budgets == {f"{m}-seed{s}": "100" for m in ("baseline", "tawm-euler") for s in (0, 1)}
    assert "--batch-seeds" in (tmp_path / "out" / "sweep.md").read_text()


def test_main_job_refuses_batch_seeds_with_a_simulated_time_budget(tmp_path):
    result = run_main_job("--batch-seeds", "--simulated-time", "9", cwd=tmp_path)
    assert result.returncode == 2 and "drop one of them" in result.stderr


def test_a_killed_seeds_run_resumed_ends_bit_for_bit_where_the_run_straight_through_does(
    tmp_path,
):
    settings = ("seeds=[0,1]", "total_steps=200", "checkpoint.interval=60", "buffer_size=200")
    straight = run_train(*settings, "run_dir=straight-s${seed}", cwd=tmp_path)
    assert straight.returncode == 0, straight.stderr[-3000:]
    killed = tmp_path / "killed-s${seed}"
    proc = start_training(killed, *settings)
    kill_after_a_new_checkpoint(proc, tmp_path / "killed-s0" / "checkpoints", set())
    result = run_train(*settings, f"run_dir={killed}", "resume=true", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    for seed in SEEDS:
        a, b = _final(tmp_path / f"straight-s{seed}"), _final(tmp_path / f"killed-s{seed}")
        for name, state in a.items():
            _assert_equal(b[name], state, f"seed {seed}'s {name}")


def test_one_seed_of_a_seeds_run_resumes_alone_as_a_solo_run(tmp_path):
    # its checkpoints are the solo run's: train.py seed=s resume=true continues it
    _seeds_run(tmp_path, "total_steps=60", name="batched").run()
    result = run_train(
        "seed=1", "total_steps=80", f"run_dir={tmp_path / 'batched-s1'}", "resume=true",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    final = _final(tmp_path / "batched-s1")
    assert final["run_state"]["collected_frames"] == 80
    assert final["run_state"]["updates"] == 11 + 30
