"""The recipe on TorchRL's MultiSyncCollector and RayCollector (the ``collector`` group).

Runs at the ``tiny`` preset with the settings of ``test_recipe.py``, on Pendulum with episodes of
20 decisions at every Δt, so that with ``collect_chunk=10`` every other batch ends an episode in
every worker: the checkpoints a kill leaves are at episode boundaries, where a resume is exact.
"""

import os
import re
import signal
import subprocess
import sys
import time

import pytest
import torch
from helpers import (
    EXAMPLES,
    compose_cfg,
    final_weights,
    kill_after_a_new_checkpoint,
    run_train,
    start_training,
    with_env,
)
from torchrl.checkpoint import Checkpoint, resolve_checkpoint_path

from torchrl_tawm._upstream import post_step_hooks

# two workers of one Pendulum each; episodes of 20 decisions whatever the Δt
WORKERS = [
    "env=pendulum",
    "env.episode_time=null",
    "+env.episode_decisions=20",
    "collect_chunk=10",
    "total_steps=200",
    "checkpoint.interval=40",
    "seed_steps=40",
]
MULTI = [*WORKERS, "collector=multi"]


@pytest.fixture(scope="module")
def multi_run(tmp_path_factory):
    """A run of 200 steps with collector=multi (2 worker processes), straight through."""
    cwd = tmp_path_factory.mktemp("multi")
    result = run_train(*MULTI, "run_dir=run", cwd=cwd)
    assert result.returncode == 0, result.stderr[-3000:]
    return cwd / "run"


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray of 2 CPUs, started by the test and shut down after it; yields its address."""
    ray = pytest.importorskip("ray")
    from recipe.collectors import local_ray_options

    # as the recipe starts one: its workers at Ray's default priority would starve beside the
    # other tests' processes
    context = ray.init(num_cpus=2, **local_ray_options())
    try:
        yield context.address_info["gcs_address"]
    finally:
        ray.shutdown()


def _replay(checkpoint):
    """The transitions of a checkpoint's replay buffer."""
    from recipe.checkpoints import saved_buffer_size
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    record = Checkpoint.manifest(checkpoint)["components"]["replay_buffer"]
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(saved_buffer_size(checkpoint)))
    buffer.load(checkpoint / record["path"])
    return buffer[:]


def test_multi_trains_and_each_worker_draws_its_own_dt(multi_run):
    final = resolve_checkpoint_path(multi_run / "checkpoints")
    state = Checkpoint.read_component(final, "run_state")
    # updates count every worker's steps: from the batch at 60 (the first whose buffer holds a
    # full batch of 16 slices of 3) one per step, plus the burst of 10
    assert state["collected_frames"] == 200 and state["updates"] == (200 - 60 + 20) + 10
    assert state["episodes"] == 10 and state["episode_boundary"]
    workers = Checkpoint.read_component(final, "environments")
    assert sorted(workers) == ["0", "1"]  # every worker's episodes in progress and random state
    assert all(
        sorted(w) == ["carrier", "rng", "simulators", "traj_pool", "transforms"]
        and all(s is not None for s in w["simulators"])
        for w in workers.values()
    )
    data = _replay(final)
    # worker w's trajectory ids are w modulo the number of workers; 5 episodes each
    worker = data["collector", "traj_ids"] % 2
    episode_dts = [set(data["dt"][worker == w].flatten().tolist()) for w in (0, 1)]
    assert [len(dts) for dts in episode_dts] == [5, 5]
    assert not episode_dts[0] & episode_dts[1], episode_dts  # the workers' Δt streams differ


def test_multi_killed_and_resumed_reaches_the_weights_of_the_run_straight_through(
    multi_run, tmp_path
):
    _assert_same_run(multi_run, _killed_and_resumed(tmp_path, MULTI))


def test_multi_killed_mid_episode_and_resumed_reaches_the_run_straight_through(tmp_path):
    # episodes of 95 decisions, a checkpoint due every 20 steps: the first is written at 40,
    # mid-episode, where each worker's simulators and collector are saved
    args = [*MULTI, "env.episode_decisions=95", "checkpoint.interval=20"]
    straight = run_train(*args, "run_dir=straight", cwd=tmp_path)
    assert straight.returncode == 0, straight.stderr[-3000:]
    _assert_same_run(tmp_path / "straight", _killed_and_resumed(tmp_path, args, boundary=False))


def _killed_and_resumed(tmp_path, args, boundary=True):
    """Start a run, kill it after its first checkpoint, resume it."""
    run_dir = tmp_path / "killed"
    checkpoints = run_dir / "checkpoints"
    proc = start_training(run_dir, *args)
    kill_after_a_new_checkpoint(proc, checkpoints, set())
    saved = Checkpoint.read_component(resolve_checkpoint_path(checkpoints), "run_state")
    assert 40 <= saved["collected_frames"] < 200 and saved["episode_boundary"] == boundary
    result = run_train(*args, "resume=true", f"run_dir={run_dir}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    return run_dir


def _assert_same_run(expected_dir, run_dir):
    (final_a, weights_a), (final_b, weights_b) = (
        final_weights(expected_dir),
        final_weights(run_dir),
    )
    assert Checkpoint.read_component(final_b, "run_state") == Checkpoint.read_component(
        final_a, "run_state"
    )
    assert weights_a.keys() == weights_b.keys()
    differ = [key for key in weights_a if not torch.equal(weights_a[key], weights_b[key])]
    assert differ == [], f"{len(differ)} of {len(weights_a)} tensors differ: {differ[:5]}"


def test_ray_killed_and_resumed_reaches_the_weights_of_the_multi_run(
    multi_run, ray_cluster, tmp_path
):
    # the same two workers as Ray actors on the test's cluster: the same run, bit for bit
    ray_args = [*WORKERS, "collector=ray", f"collector.ray_address={ray_cluster}"]
    _assert_same_run(multi_run, _killed_and_resumed(tmp_path, ray_args))


def test_resume_with_another_collector_is_refused(multi_run):
    from recipe.training import TrainingRun

    for other, named in (
        (["collector=single"], "'single' with 1"),
        (["collector=multi", "collector.workers=3"], "'multi' with 3"),
    ):
        with pytest.raises(ValueError, match=f"collector: checkpoint has 'multi' with 2 workers, "
                           f"this run {named}"):  # fmt: skip
            TrainingRun(compose_cfg(*MULTI, *other, f"run_dir={multi_run}", "resume=true"))
    with pytest.raises(ValueError, match="num_envs: checkpoint has 1 per worker, this run 2"):
        TrainingRun(compose_cfg(*MULTI, "num_envs=2", f"run_dir={multi_run}", "resume=true"))


@pytest.mark.parametrize("setting", ["collector.workers=0", "collector.sync_every=0"])
def test_worker_settings_that_cannot_run_are_refused_before_anything_is_written(tmp_path, setting):
    from recipe.training import TrainingRun

    key, value = setting.split("=")
    with pytest.raises(ValueError, match=rf"{key} must be a positive integer, got {value}"):
        TrainingRun(compose_cfg("collector=multi", setting, f"run_dir={tmp_path / 'run'}"))
    assert not (tmp_path / "run").exists()


def test_sync_every_sets_the_trainers_weight_sync_interval(tmp_path):
    from recipe.training import TrainingRun
    from torchrl.trainers import UpdateWeights

    run = TrainingRun(compose_cfg(*MULTI, "collector.sync_every=3", f"run_dir={tmp_path / 'run'}"))
    trainer = run.make_trainer()
    try:
        hooks = post_step_hooks(trainer)
        intervals = [h.update_weights_interval for h in hooks if isinstance(h, UpdateWeights)]
        assert intervals == [3]
    finally:
        trainer.collector.shutdown()


def test_collector_ray_without_ray_names_the_extra(tmp_path):
    # ray hidden from import (a None entry in sys.modules makes `import ray` raise ImportError)
    code = (
        "import runpy, sys; sys.modules['ray'] = None; "
        f"sys.argv = ['train.py', *{[*WORKERS, 'collector=ray', 'run_dir=run']!r}]; "
        f"runpy.run_path({str(EXAMPLES / 'train.py')!r}, run_name='__main__')"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(EXAMPLES.parent)},
    )
    assert result.returncode != 0
    assert "collector=ray needs Ray, which is not installed" in result.stderr
    assert 'pip install "torchrl_tawm[ray]"' in result.stderr
    assert not (tmp_path / "run").exists()


def test_ctrl_c_stops_a_multi_run_at_the_next_episode_boundary(tmp_path):
    # Ctrl-C reaches the whole process group: the workers leave it to the training process
    run_dir = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, str(EXAMPLES / "train.py"), *with_env([*MULTI, f"run_dir={run_dir}"])],
        env={**os.environ, "PYTHONPATH": str(EXAMPLES.parent)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    checkpoints, deadline = run_dir / "checkpoints", time.time() + 300
    while time.time() < deadline and not (
        checkpoints.is_dir()
        and any(p.name.startswith("checkpoint-") for p in checkpoints.iterdir())
    ):
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=300)
    # stopped before total_steps: a nonzero status, so main_job.py does not evaluate the run
    assert proc.returncode == 1, err[-3000:]
    assert "'stopped_by_signal': True" in out
    assert re.search(r"stopped by a signal at step \d+ of total_steps=200; resume=true", err)
    state = Checkpoint.read_component(resolve_checkpoint_path(checkpoints), "run_state")
    assert state["episode_boundary"] and 40 <= state["collected_frames"] < 200
