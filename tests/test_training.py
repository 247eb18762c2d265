"""The training recipe on TorchRL's ``TdMpc2Trainer``: update schedule, hooks, progress, stops.

Runs at the ``tiny`` preset (horizon 3, 16 sub-trajectories a batch: updates need 48
transitions in the buffer) with the settings of ``test_recipe.py``.
"""

import os
import signal

import pytest
import torch
from helpers import compose_cfg
from torchrl.checkpoint import Checkpoint, resolve_checkpoint_path
from torchrl.trainers.algorithms import TdMpc2Trainer


def saved_run_states(run_dir):
    checkpoints = sorted((run_dir / "checkpoints").iterdir())
    return {
        int(path.name.split("-")[-1]): Checkpoint.read_component(path, "run_state")
        for path in checkpoints
    }


def test_trainer_carries_the_recipe_settings_and_the_update_count(tmp_path, capfd):
    from recipe.training import TrainingRun

    run = TrainingRun(
        compose_cfg(
            "total_steps=60",
            "optim.target_tau=0.05",
            "optim.grad_clip=7.0",
            "progress=true",
            f"run_dir={tmp_path / 'run'}",
        )
    )
    summary = run.run()
    trainer = run.trainer
    assert isinstance(trainer, TdMpc2Trainer)
    assert trainer.loss_module is run.loss and trainer.optimization_stepper is run.stepper
    assert run.stepper.target_tau == 0.05
    assert trainer.clip_grad_norm and trainer.clip_norm == 7.0
    # one update per step from the 50th on, plus the burst of 10 when the seed phase ends
    assert summary["updates"] == (60 - 50 + 1) + 10 == run.stepper.update_count
    assert summary["collected_frames"] == trainer.collected_frames == 60
    assert not summary["stopped_by_signal"]
    # the bar's rate (smoothing=0) counts from the end of the first batch with updates
    assert (
        run.progress.bar.smoothing == 0
        and run.progress.bar.initial == 50
        and run.progress.bar.n == 60
    )
    err = capfd.readouterr().err
    assert "60/60" in err and "step/s" in err and "ret=" in err and "dt=" in err


def test_the_single_collector_skips_its_weight_sync_and_learns_the_same(tmp_path):
    from recipe.training import TrainingRun
    from torchrl.trainers import UpdateWeights

    from torchrl_tawm._upstream import post_step_hooks

    def final_weights(sync: bool):
        run = TrainingRun(
            compose_cfg("total_steps=60", "progress=false", f"run_dir={tmp_path / str(sync)}")
        )
        make_trainer, syncs = run.make_trainer, []

        def make():
            trainer = make_trainer()
            (hook,) = [h for h in post_step_hooks(trainer) if isinstance(h, UpdateWeights)]
            assert hook.update_weights_interval > 60  # never within the run
            if sync:  # as TdMpc2Trainer registers it: every batch
                hook.update_weights_interval = 1
            update = trainer.collector.update_policy_weights_
            trainer.collector.update_policy_weights_ = lambda *a, **k: (
                syncs.append(1),
                update(*a, **k),
            )
            return trainer

        run.make_trainer = make
        run.run()
        return run.loss.state_dict(), len(syncs)

    synced, n_synced = final_weights(True)
    skipped, n_skipped = final_weights(False)
    assert n_synced == 60 and n_skipped == 0
    assert synced.keys() == skipped.keys()
    assert all(torch.equal(synced[k], skipped[k]) for k in synced)


def test_progress_false_shows_no_bar(tmp_path, capfd):
    from recipe.training import TrainingRun

    run = TrainingRun(compose_cfg("total_steps=60", "progress=false", f"run_dir={tmp_path}"))
    run.run()
    assert run.progress.bar is None
    err = capfd.readouterr().err
    assert "step/s" not in err and "/60" not in err


def test_several_envs_collect_chunks_and_updates_wait_for_a_full_batch(tmp_path):
    from recipe.training import TrainingRun

    run = TrainingRun(
        compose_cfg(
            "num_envs=2",
            "collect_chunk=4",
            "seed_steps=40",
            "seed_updates=2",
            "total_steps=64",
            f"run_dir={tmp_path}",
        )
    )
    batches = []
    run.make_trainer = lambda make=run.make_trainer: _recording(make(), batches)
    summary = run.run()
    assert batches == [8] * 8  # 2 environments x collect_chunk steps per batch
    # at 40 steps the seed phase is over but the buffer holds 40 < 48 transitions; at 48:
    # 8 updates and the burst of 2, then 8 per batch of 8 steps at 56 and 64
    assert summary["updates"] == (8 + 2) + 8 + 8
    assert summary["collected_frames"] == 64 and summary["seed_burst_done"]
    # the final checkpoint holds both environments' episodes in progress, simulators included
    final = resolve_checkpoint_path(tmp_path / "checkpoints")
    assert final.name.endswith("64")
    (saved,) = Checkpoint.read_component(final, "environments").values()
    assert len(saved["transforms"]) == 2 and all(s is not None for s in saved["simulators"])
    assert saved["carrier"]["batch_size"] == [2]


def test_without_an_episode_boundary_a_checkpoint_is_written_mid_episode_in_time(tmp_path, capfd):
    from recipe.training import TrainingRun

    run = TrainingRun(
        compose_cfg(
            "num_envs=2",
            "collect_chunk=4",
            "total_steps=64",
            "checkpoint.interval=8",
            "checkpoint.keep_last=10",
            f"run_dir={tmp_path}",
        )
    )
    boundaries = []
    run.make_trainer = lambda make=run.make_trainer: _recording_boundaries(make(), run, boundaries)
    run.run()
    states = saved_run_states(tmp_path)
    # two environments' episodes (Δt drawn per episode) seldom end in the same batch: each
    # checkpoint is at a batch where both just did, or 16 steps after the last one
    steps = sorted(states)
    assert steps and steps[-1] == 64
    for previous, step in zip([0, *steps], steps, strict=False):
        assert states[step]["episode_boundary"] == (step in boundaries)
        assert step in boundaries or step - previous == 16 or step == 64
    assert not all(state["episode_boundary"] for state in states.values())
    assert "written mid-episode" in capfd.readouterr().err


def _recording_boundaries(trainer, run, boundaries):
    def record(batch):  # after the recipe's own batch_process hook, which sets the boundary
        if run.checkpoints.episode_boundary:
            boundaries.append(int(run.run_state["collected_frames"]))
        return batch

    trainer.register_op("batch_process", record)
    return trainer


def _recording(trainer, batches):
    def record(batch):
        batches.append(batch.numel())
        return batch

    trainer.register_op("batch_process", record)
    return trainer


def test_resume_without_replay_buffer_refills_before_updating(tmp_path):
    from recipe.training import TrainingRun

    run_dir = tmp_path / "run"
    common = [
        "checkpoint.include_replay_buffer=false",
        "checkpoint.interval=1000",
        f"run_dir={run_dir}",
    ]
    TrainingRun(compose_cfg("total_steps=60", *common)).run()
    resumed = TrainingRun(compose_cfg("total_steps=120", "resume=true", *common))
    assert len(resumed.replay_buffer) == 0
    summary = resumed.run()
    # 21 updates before the stop at 60; after the resume the buffer holds 48 transitions
    # at step 108, from which each of the 13 steps to 120 runs one update
    assert summary["updates"] == 21 + 13
    assert sorted(saved_run_states(run_dir)) == [60, 120]


# At seed 0 with 2-s episodes, the first episodes of the tiny run end at steps 11, 25, 46,
# 57, 73 and 86: scheduled checkpoints wait for such a boundary.
def test_exception_inside_a_batch_writes_no_final_checkpoint(tmp_path, capfd):
    from recipe.training import TrainingRun

    run = TrainingRun(
        compose_cfg("total_steps=100", "checkpoint.interval=60", f"run_dir={tmp_path}")
    )
    step = run.stepper.step

    def failing_step(trainer, sub_batch):
        if run.run_state["collected_frames"] == 80:
            raise RuntimeError("an update failed")
        return step(trainer, sub_batch)

    run.stepper.step = failing_step
    with pytest.raises(RuntimeError, match="an update failed"):
        run.run()
    # the checkpoint of step 73 (the first episode boundary at or after 60 steps) stays the
    # last one: step 80's state is half updated
    assert sorted(saved_run_states(tmp_path)) == [73]
    assert "The run stopped at step 80" in capfd.readouterr().err


def test_sigterm_stops_at_the_next_episode_boundary_and_checkpoints_there(tmp_path, capfd):
    from recipe.training import TrainingRun

    run = TrainingRun(
        compose_cfg("total_steps=200", "checkpoint.interval=60", f"run_dir={tmp_path}")
    )
    step = run.stepper.step

    def step_then_signal(trainer, sub_batch):
        if run.run_state["collected_frames"] == 75:
            os.kill(os.getpid(), signal.SIGTERM)  # arrives during step 75's update
        return step(trainer, sub_batch)

    run.stepper.step = step_then_signal
    summary = run.run()
    # the episode in progress at step 75 ends at step 86: the run stops there
    assert summary["stopped_by_signal"] and summary["collected_frames"] == 86
    states = saved_run_states(tmp_path)
    assert sorted(states) == [73, 86]
    assert states[86] == {
        "collected_frames": 86,
        "updates": (86 - 50 + 1) + 10,
        "episodes": summary["episodes"],
        "seed_burst_done": True,
        "episode_boundary": True,
    }
    assert "SIGTERM: the run stops at the end of the episode in progress" in capfd.readouterr().err


def test_timing_trains_on_jittered_late_commands_and_models_them(tmp_path):
    from recipe.training import TrainingRun

    run = TrainingRun(
        compose_cfg(
            "total_steps=60",
            "timing.jitter=0.1",
            "timing.latency=[0.1,0.5]",
            "timing.latency_per_step=true",
            f"run_dir={tmp_path}",
        )
    )
    summary = run.run()
    assert summary["updates"] == 21
    assert run.loss.latency and run.planner.latency
    assert run.planner.control_dt_key == "dt_nominal"
    data = run.replay_buffer[:]
    fraction = (data["latency"] / data["dt"]).flatten()
    assert (fraction > 0.1 - 1e-6).all() and (fraction < 0.5 + 1e-6).all()
    assert fraction.unique().numel() > 50  # drawn at every decision
    assert not (data["dt"] == data["dt_nominal"]).all()


def test_timing_without_a_latency_to_draw_per_step_is_refused(tmp_path):
    from recipe.training import TrainingRun

    with pytest.raises(ValueError, match="timing.latency_per_step draws ℓ at every decision"):
        TrainingRun(compose_cfg("timing.latency_per_step=true", f"run_dir={tmp_path}")).run()


def test_a_fractional_update_ratio_spreads_its_updates_by_the_step_alone(tmp_path):
    from recipe.training import TrainingRun
    from tensordict import TensorDict

    def schedule(run, sizes):
        counts = []
        for size in sizes:
            counts.append(run.updates_due(TensorDict({}, batch_size=[size])))
        return counts

    def fresh(name):
        run = TrainingRun(compose_cfg("updates_per_step=2.5", f"run_dir={tmp_path / name}"))
        run.min_buffer = 0  # the buffer's fill is not what this checks
        return run

    # seed_steps=50, seed_updates=10 (TINY): no update before step 50, the burst with step 50's
    # own 2 updates, then floor(2.5 L) in all by the L-th step from 50 on
    counts = schedule(fresh("straight"), [1] * 60)
    assert counts[:49] == [0] * 49 and counts[49] == 10 + 2
    assert sum(counts) == 10 + int(2.5 * 11) and counts[50:52] == [3, 2]
    # batches of 3 steps, and a run resumed at step 54: the same updates by every step
    assert sum(schedule(fresh("chunked"), [3] * 20)) == sum(counts)
    resumed = fresh("resumed")
    resumed.run_state.update(collected_frames=54, seed_burst_done=True)
    assert schedule(resumed, [1] * 6) == counts[54:]


def test_a_negative_or_infinite_update_ratio_is_refused(tmp_path):
    from recipe.training import TrainingRun

    for ratio in ("-0.5", "inf"):
        with pytest.raises(ValueError, match="updates_per_step .* must be a number >= 0"):
            TrainingRun(compose_cfg(f"updates_per_step={ratio}", f"run_dir={tmp_path / 'r'}"))
