"""Checkpoints and resume: refused settings, identity, extension, leftovers, verification, exactness.

Runs at the ``tiny`` preset with the settings of ``test_recipe.py`` (Pendulum, 2-s episodes).
"""

import hashlib
import json
import shutil
import uuid

import pytest
import torch
from helpers import (
    compose_cfg,
    final_weights,
    kill_after_a_new_checkpoint,
    run_train,
    start_training,
)
from torchrl.checkpoint import Checkpoint, GlobalRNGState, resolve_checkpoint_path
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_tawm import _upstream


@pytest.mark.parametrize(
    "setting",
    [
        "total_steps=-5",
        "total_steps=0",
        "checkpoint.interval=0",
        "seed_steps=-1",
        "updates_per_step=-1",
        "seed_updates=-2",
        "total_steps=1.5",
    ],
)
def test_settings_that_cannot_describe_a_run_are_refused_before_anything_is_written(
    tmp_path, setting
):
    from recipe.training import TrainingRun

    key, value = setting.split("=")
    with pytest.raises(ValueError, match=rf"{key} \(.*got {value}.*the run wrote nothing"):
        TrainingRun(compose_cfg(setting, f"run_dir={tmp_path / 'run'}"))
    assert not (tmp_path / "run").exists()


def test_an_unknown_seed_action_scale_is_refused_before_anything_is_written(tmp_path):
    from recipe.training import TrainingRun

    with pytest.raises(ValueError, match=r"seed_action_scale must be one of \[None, 'uniform'\]"):
        TrainingRun(compose_cfg("seed_action_scale=gaussian", f"run_dir={tmp_path / 'run'}"))
    assert not (tmp_path / "run").exists()


def test_train_py_exits_with_an_error_for_a_negative_step_count(tmp_path):
    result = run_train("total_steps=-5", "run_dir=run", cwd=tmp_path)
    assert result.returncode != 0
    assert "total_steps (environment steps to train) must be a positive integer, got -5" in (
        result.stderr
    )
    assert not (tmp_path / "run").exists()


def test_resume_with_another_seed_is_refused(tmp_path):
    from recipe.training import TrainingRun

    result = run_train("total_steps=60", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    with pytest.raises(ValueError, match="seed: checkpoint has 0, this run 1"):
        TrainingRun(
            compose_cfg("total_steps=60", f"run_dir={tmp_path / 'run'}", "resume=true", "seed=1")
        )
    # the checkpoint holds the episodes in progress of one environment
    with pytest.raises(ValueError, match="num_envs: checkpoint has 1 per worker, this run 2"):
        TrainingRun(
            compose_cfg(
                "total_steps=60", f"run_dir={tmp_path / 'run'}", "resume=true", "num_envs=2"
            )
        )


def test_resume_compares_the_model_by_its_resolved_settings(tmp_path):
    from recipe.training import TrainingRun

    # null in a model config stands for the library's default: raw, as this run says
    result = run_train("total_steps=60", "model.dt_encoding=raw", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    run = TrainingRun(compose_cfg("total_steps=60", f"run_dir={tmp_path / 'run'}", "resume=true"))
    assert run.cfg.model.dt_encoding is None and run.run_state["collected_frames"] == 60
    # another encoding is another model
    with pytest.raises(ValueError, match="model.dt_encoding: checkpoint has 'raw', this run 'tau'"):
        TrainingRun(
            compose_cfg(
                "total_steps=60",
                f"run_dir={tmp_path / 'run'}",
                "resume=true",
                "model.dt_encoding=tau",
            )
        )


def test_a_run_extended_past_its_total_steps_grows_its_buffer(tmp_path):
    first = run_train("total_steps=120", "checkpoint.interval=60", "run_dir=run", cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    # the final checkpoint at 120 is written mid-episode
    first_final = resolve_checkpoint_path(tmp_path / "run" / "checkpoints")
    assert not Checkpoint.read_component(first_final, "run_state")["episode_boundary"]
    # buffer_size follows total_steps: the saved buffer holds up to 120 transitions
    result = run_train("total_steps=200", "resume=true", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "the replay buffer grows from 120 to 200 transitions" in result.stdout
    final = resolve_checkpoint_path(tmp_path / "run" / "checkpoints")
    # the resume continues the episode in progress at 120 under its trajectory id
    assert "restart" not in result.stdout
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(200))
    buffer.load(final / Checkpoint.manifest(final)["components"]["replay_buffer"]["path"])
    ids, done = buffer[:]["collector", "traj_ids"], buffer[:]["next", "done"].squeeze(-1)
    assert ids[120] == ids[119] and not done[119]
    state = Checkpoint.read_component(final, "run_state")
    # one update per step from the 50th on, plus the burst of 10, across the resume
    assert state["collected_frames"] == 200 and state["updates"] == (200 - 50 + 1) + 10
    buffer = final / Checkpoint.manifest(final)["components"]["replay_buffer"]["path"]
    assert json.loads((buffer / "writer" / "metadata.json").read_text())["write_count"] == 200


def _leftover(checkpoints, name):
    # the name torchrl.checkpoint's writer stages in: ".<checkpoint>.stage-<uuid hex>"
    stage = checkpoints / f".{name}.stage-{uuid.uuid4().hex}"
    (stage / "components" / "0000-config").mkdir(parents=True)
    (stage / "components" / "0000-config" / "value.json").write_text("{")
    return stage


def test_a_run_killed_in_its_first_checkpoint_write_starts_again(tmp_path, capfd):
    from recipe.training import TrainingRun

    checkpoints = tmp_path / "run" / "checkpoints"
    checkpoints.mkdir(parents=True)
    stage = _leftover(checkpoints, "checkpoint-000000000060")
    with pytest.raises(FileNotFoundError, match="no checkpoint to resume"):
        TrainingRun(compose_cfg("total_steps=60", f"run_dir={tmp_path / 'run'}", "resume=true"))
    assert not stage.exists()
    assert f"Removing {stage}: left by a checkpoint write that was interrupted" in (
        capfd.readouterr().out
    )
    stage = _leftover(checkpoints, "checkpoint-000000000060")
    run = TrainingRun(compose_cfg("total_steps=60", f"run_dir={tmp_path / 'run'}"))
    assert not stage.exists() and run.run()["collected_frames"] == 60
    assert [p.name for p in checkpoints.iterdir()] == ["checkpoint-000000000060"]


def test_leftovers_beside_checkpoints_are_removed_when_the_run_resumes(tmp_path, capfd):
    from recipe.study import has_checkpoints
    from recipe.training import TrainingRun

    checkpoints = tmp_path / "run" / "checkpoints"
    checkpoints.mkdir(parents=True)
    _leftover(checkpoints, "checkpoint-000000000030")
    assert not has_checkpoints(tmp_path / "run")  # the main job would train this run anew
    result = run_train("total_steps=60", "checkpoint.interval=30", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert has_checkpoints(tmp_path / "run")
    leftovers = [
        _leftover(checkpoints, "checkpoint-000000000090"),
        checkpoints / f".checkpoint-000000000030.delete-{uuid.uuid4().hex}",
    ]
    leftovers[1].mkdir()
    run = TrainingRun(compose_cfg("total_steps=90", f"run_dir={tmp_path / 'run'}", "resume=true"))
    assert run.run_state["collected_frames"] == 60
    assert not any(path.exists() for path in leftovers)
    assert capfd.readouterr().out.count("left by a checkpoint write that was interrupted") == 2


@pytest.fixture(scope="module")
def two_checkpoints(tmp_path_factory):
    """A run of 120 steps with two checkpoints: at 73 (the first episode boundary at or after
    60 steps) and 120 (copy it before damaging it)."""
    cwd = tmp_path_factory.mktemp("verified")
    result = run_train("total_steps=120", "checkpoint.interval=60", "run_dir=run", cwd=cwd)
    assert result.returncode == 0, result.stderr[-3000:]
    return cwd / "run"


def _copy(run_dir, tmp_path):
    shutil.copytree(run_dir, tmp_path / "run")
    previous, latest = sorted((tmp_path / "run" / "checkpoints").iterdir())
    return previous, latest


def _weights_file(checkpoint):
    record = Checkpoint.manifest(checkpoint)["components"]["loss_module"]
    state = checkpoint / record["path"]
    largest = max(state.rglob("*.memmap"), key=lambda p: p.stat().st_size)
    return largest, largest.relative_to(checkpoint).as_posix()


def _resume(tmp_path, total_steps=120):
    from recipe.training import TrainingRun

    return TrainingRun(
        compose_cfg(f"total_steps={total_steps}", f"run_dir={tmp_path / 'run'}", "resume=true")
    )


def test_checkpoints_carry_the_size_and_sha256_of_each_file(two_checkpoints):
    from recipe.checkpoints import CHECKSUMS, checkpoint_problem

    for checkpoint in (two_checkpoints / "checkpoints").iterdir():
        files = json.loads((checkpoint / CHECKSUMS).read_text())["files"]
        listed = {
            p.relative_to(checkpoint).as_posix() for p in checkpoint.rglob("*") if p.is_file()
        }
        assert set(files) == listed - {CHECKSUMS} and "manifest.json" in files
        assert checkpoint_problem(checkpoint) is None


def test_a_checkpoint_without_its_checksums_is_damaged(two_checkpoints, tmp_path):
    from recipe.checkpoints import CHECKSUMS, checkpoint_problem

    _, latest = _copy(two_checkpoints, tmp_path)
    (latest / CHECKSUMS).unlink()
    assert checkpoint_problem(latest) == f"its {CHECKSUMS} is missing"


def test_a_truncated_tensor_file_is_named_and_the_run_resumes_from_the_one_before(
    two_checkpoints, tmp_path, capfd
):
    previous, latest = _copy(two_checkpoints, tmp_path)
    weights, name = _weights_file(latest)
    size = weights.stat().st_size
    with weights.open("r+b") as file:
        file.truncate(size // 2)  # loaded as is, the missing half would read as zeros
    run = _resume(tmp_path)
    assert run.resume_path == previous and run.run_state["collected_frames"] == 73
    err = capfd.readouterr().err
    assert (
        f"checkpoint {latest} is damaged (file {name}: expected {size} bytes, got {size // 2}); "
        f"resuming from {previous}; it is set aside as {latest.name}.damaged." in err
    )
    assert not latest.exists() and latest.with_name(latest.name + ".damaged").is_dir()


def test_a_changed_byte_is_found_by_its_checksum(two_checkpoints, tmp_path, capfd):
    previous, latest = _copy(two_checkpoints, tmp_path)
    weights, name = _weights_file(latest)
    data = bytearray(weights.read_bytes())
    data[len(data) // 2] ^= 0xFF
    weights.write_bytes(bytes(data))
    assert _resume(tmp_path).resume_path == previous
    err = capfd.readouterr().err
    assert f"checkpoint {latest} is damaged (file {name}: expected sha256 " in err
    assert f", got {hashlib.sha256(data).hexdigest()}); resuming from {previous}" in err


@pytest.mark.parametrize(
    "manifest, problem",
    [
        ("manifest.json", "its manifest.json is unreadable"),
        ("checksums.json", "file checksums.json is unreadable"),
    ],
)
def test_a_corrupt_manifest_is_named_and_the_run_resumes_from_the_one_before(
    two_checkpoints, tmp_path, capfd, manifest, problem
):
    previous, latest = _copy(two_checkpoints, tmp_path)
    text = (latest / manifest).read_text()
    (latest / manifest).write_text(text[: len(text) // 2])
    assert _resume(tmp_path).resume_path == previous
    err = capfd.readouterr().err
    assert f"checkpoint {latest} is damaged ({problem}" in err
    assert f"resuming from {previous}" in err


def test_with_every_checkpoint_damaged_the_resume_names_them_all(two_checkpoints, tmp_path):
    previous, latest = _copy(two_checkpoints, tmp_path)
    for checkpoint in (previous, latest):
        weights, _ = _weights_file(checkpoint)
        weights.write_bytes(weights.read_bytes()[:-4])
    with pytest.raises(ValueError, match="Every checkpoint in .* is damaged") as error:
        _resume(tmp_path)
    message = str(error.value)
    assert f"{previous.name} (file " in message and f"{latest.name} (file " in message
    assert previous.exists() and latest.exists()  # nothing is set aside when nothing resumes


def test_a_checkpoint_with_nan_weights_is_refused_and_named(tmp_path):
    from recipe.training import TrainingRun

    run = TrainingRun(compose_cfg("total_steps=60", f"run_dir={tmp_path / 'run'}"))
    run.run()
    with torch.no_grad():
        next(run.loss.parameters()).view(-1)[0] = float("nan")
    # a checkpoint whose files are intact (their checksums match) but whose weights diverged
    written = run.checkpointer.save(61, force=True)
    with pytest.raises(ValueError, match="non-finite weights") as error:
        _resume(tmp_path, total_steps=90)
    # the encoder's first weight, also reached as part of the world model's full sequence
    assert str(written) in str(error.value) and "world_model.encoder.module.0.weight" in str(
        error.value
    )


@pytest.mark.parametrize(
    "task, kills",
    [
        # Pendulum, 2-s episodes at Δt ~ U[0.01, 0.2]: episodes of 10 to 200 steps
        (["total_steps=240", "checkpoint.interval=40"], 3),
        # two environments whose episodes seldom end together: checkpoints mid-episode
        (["num_envs=2", "collect_chunk=4", "total_steps=160", "checkpoint.interval=8"], 3),
        # Meta-World (MuJoCo): 100 decisions an episode, so boundaries at 100 and 200
        (
            [
                "env=metaworld",
                "env.task=assembly",
                "total_steps=250",
                "checkpoint.interval=50",
                "seed_steps=40",
                "seed_updates=2",
            ],
            2,
        ),
        # Pendulum with a loop that jitters and commands that arrive late, drawn per decision
        (
            [
                "total_steps=240",
                "checkpoint.interval=40",
                "timing.jitter=0.2",
                "timing.latency=[0.1,0.6]",
                "timing.latency_per_step=true",
            ],
            2,
        ),
        # Wave with the seed actions scaled (recipe.envs.ScaledRandomActions), killed at the
        # checkpoint of step 200 (the end of two 100-decision episodes), inside the seed phase
        (
            [
                "env=pde-wave",
                "seed_action_scale=uniform",
                "total_steps=300",
                "seed_steps=250",
                "seed_updates=2",
                "checkpoint.interval=50",
            ],
            1,
        ),
    ],
    ids=[
        "pendulum",
        "pendulum-mid-episode",
        "metaworld",
        "pendulum-jitter-latency",
        "wave-scaled-seed",
    ],
)
def test_a_killed_and_resumed_run_reaches_the_weights_of_the_run_straight_through(
    tmp_path, task, kills
):
    straight = run_train(*task, "run_dir=straight", cwd=tmp_path)
    assert straight.returncode == 0, straight.stderr[-3000:]

    run_dir = tmp_path / "killed"
    checkpoints, seen, steps = run_dir / "checkpoints", set(), []
    for kill in range(kills):
        proc = start_training(run_dir, *task, *(["resume=true"] if kill else []))
        before, seen = seen, kill_after_a_new_checkpoint(proc, checkpoints, seen)
        # the checkpoint the kill waited for: on a fast machine the run may write the next one
        # (the final one at total_steps, mid-episode) in the moment before the kill lands
        new = sorted(seen - before)
        trigger = checkpoints / new[0] if new else resolve_checkpoint_path(checkpoints)
        steps.append(Checkpoint.read_component(trigger, "run_state"))
    assert len({s["collected_frames"] for s in steps}) == kills  # each kill at another moment
    result = run_train(*task, "resume=true", f"run_dir={run_dir}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]

    (final_a, weights_a), (final_b, weights_b) = (
        final_weights(tmp_path / "straight"),
        (final_weights(run_dir)),
    )
    state_a = Checkpoint.read_component(final_a, "run_state")
    assert Checkpoint.read_component(final_b, "run_state") == state_a
    total = next(int(o.split("=")[1]) for o in task if o.startswith("total_steps="))
    assert state_a["collected_frames"] == total
    assert weights_a.keys() == weights_b.keys()
    differ = [key for key in weights_a if not torch.equal(weights_a[key], weights_b[key])]
    assert differ == [], f"{len(differ)} of {len(weights_a)} tensors differ: {differ[:5]}"
    # one environment: each kill left a checkpoint where its episode had just ended; two: the
    # checkpoints the resumes started from were written mid-episode
    boundaries = [s["episode_boundary"] for s in steps]
    assert boundaries == [not any(o.startswith("num_envs=2") for o in task)] * kills, steps


@pytest.mark.parametrize(
    "overrides",
    [
        ["num_envs=1"],
        # a SerialEnv of two Gymnasium environments, each with its own transform
        ["num_envs=2"],
        [
            "num_envs=1",
            "timing.jitter=0.2",
            "timing.latency=[0.1,0.6]",
            "timing.latency_per_step=true",
        ],
        ["env=dmc-cartpole-swingup", "num_envs=1", "env.episode_time=1.0"],
        # Gymnasium on MuJoCo: the attributes of every wrapper and MuJoCo's integration state
        ["env=metaworld", "env.task=assembly", "num_envs=1"],
        ["env=pde-burgers", "num_envs=2"],
        ["env=pde-wave", "num_envs=2"],
    ],
    ids=[
        "pendulum",
        "pendulum-two-envs",
        "pendulum-jitter-latency",
        "dmc",
        "metaworld",
        "burgers",
        "wave",
    ],
)
def test_a_collector_restored_mid_episode_continues_its_episodes_bit_for_bit(tmp_path, overrides):
    from recipe.envs import make_env, make_sampler
    from recipe.resume import CollectorStates
    from recipe.runtime import seed_everything
    from torchrl.collectors import Collector

    cfg = compose_cfg(*overrides)
    num_envs = int(cfg.num_envs)

    def collector():
        env = make_env(cfg, make_sampler(cfg, 0), 0)
        return Collector(env, policy=None, frames_per_batch=3 * num_envs, total_frames=-1)

    def batches(collector, n):
        iterator = iter(collector)
        return [next(iterator) for _ in range(n)]

    seed_everything(0)
    first = collector()
    batches(first, 7)  # 21 steps in: every environment mid-episode
    states = CollectorStates(1, in_process=True)
    states.collector = first
    path = Checkpoint(environments=states, rng=GlobalRNGState()).save(tmp_path / "checkpoint")
    straight = batches(first, 6)
    first.shutdown()

    seed_everything(1)  # another global random state and simulator draws until the load
    second = collector()
    restored, rng = CollectorStates(1, in_process=True), GlobalRNGState()
    Checkpoint(environments=restored, rng=rng).load(path)
    restored.collector = second
    assert restored.apply()
    again = batches(second, 6)
    second.shutdown()
    saved = Checkpoint.read_component(path, "environments")["0"]
    assert all(s is not None for s in saved["simulators"])
    if cfg.env.kind == "gym":  # Pendulum's 2-s episodes: the span crosses a reset as well
        assert any(bool(b["next", "done"].any()) for b in straight)
    for a, b in zip(straight, again, strict=True):
        differ = [k for k in a.keys(True, True) if not torch.equal(a[k], b[k])]
        assert differ == [], differ


def test_without_a_simulators_state_the_episodes_restart_under_new_trajectory_ids():
    from recipe.envs import make_env, make_sampler
    from recipe.resume import collector_state, load_collector_state
    from torchrl.collectors import Collector

    cfg = compose_cfg("num_envs=1")

    def collector():
        env = make_env(cfg, make_sampler(cfg, 0), 0)
        return Collector(env, policy=None, frames_per_batch=3, total_frames=-1)

    first = collector()
    iterator = iter(first)
    for _ in range(7):
        next(iterator)
    state = collector_state(first, rng=False)
    first.shutdown()
    state["simulators"] = [None]  # as for an environment of a family recipe.resume does not know
    second = collector()
    assert not load_collector_state(second, state)
    carrier = _upstream.collector_carrier(second)
    assert int(carrier["step_count"]) == 0  # a new episode
    # its trajectory id is the next of the saved counter, not one the run had given
    assert int(carrier["collector", "traj_ids"]) == int(state["traj_pool"]["traj_id"])
    second.shutdown()


def test_a_damaged_checkpoint_passed_by_name_is_refused_for_evaluation(two_checkpoints, tmp_path):
    from recipe.models import load_run

    _, latest = _copy(two_checkpoints, tmp_path)
    assert load_run(latest)[2] == latest  # intact: loaded
    weights, name = _weights_file(latest)
    with weights.open("r+b") as file:
        file.truncate(weights.stat().st_size // 2)
    with pytest.raises(ValueError, match=rf"checkpoint .* is damaged: file {name}: expected"):
        load_run(latest)
