"""Checkpoints and resume: refused settings, identity, extension, leftovers, verification, exactness.

Runs at the ``tiny`` preset with the settings of ``test_recipe.py`` (Pendulum, 2-s episodes).
"""

import json
import shutil

import pytest
from test_recipe import compose_cfg, run_train
from torchrl.checkpoint import Checkpoint, resolve_checkpoint_path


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
    from train import TrainingRun

    key, value = setting.split("=")
    with pytest.raises(ValueError, match=rf"{key} \(.*got {value}.*nothing was written"):
        TrainingRun(compose_cfg(setting, f"run_dir={tmp_path / 'run'}"))
    assert not (tmp_path / "run").exists()


def test_train_py_exits_with_an_error_for_a_negative_step_count(tmp_path):
    result = run_train("total_steps=-5", "run_dir=run", cwd=tmp_path)
    assert result.returncode != 0
    assert "total_steps (environment steps to train) must be a positive integer, got -5" in (
        result.stderr
    )
    assert not (tmp_path / "run").exists()


def test_resume_with_another_seed_is_refused(tmp_path):
    from train import TrainingRun

    result = run_train("total_steps=60", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    with pytest.raises(ValueError, match="seed: checkpoint has 0, this run 1"):
        TrainingRun(
            compose_cfg("total_steps=60", f"run_dir={tmp_path / 'run'}", "resume=true", "seed=1")
        )


def _as_written_before_model_identity(checkpoint):
    """Make ``checkpoint`` look like one written before checkpoints held the model's settings."""
    manifest_path = checkpoint / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    record = manifest["components"].pop("model", None)
    if record is not None:
        shutil.rmtree(checkpoint / record["path"])
    manifest_path.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    for extra in ("checksums.json",):
        (checkpoint / extra).unlink(missing_ok=True)


def test_a_checkpoint_from_before_null_defaults_resumes_by_the_resolved_model(tmp_path):
    from train import TrainingRun

    # the model configs used to say dt_encoding: raw; they now say null (the library's default)
    result = run_train("total_steps=60", "model.dt_encoding=raw", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    checkpoints = tmp_path / "run" / "checkpoints"
    for checkpoint in checkpoints.iterdir():
        _as_written_before_model_identity(checkpoint)
    saved = Checkpoint.read_component(resolve_checkpoint_path(checkpoints), "config")
    assert saved["model"]["dt_encoding"] == "raw"
    run = TrainingRun(compose_cfg("total_steps=60", f"run_dir={tmp_path / 'run'}", "resume=true"))
    assert run.cfg.model.dt_encoding is None and run.run_state["collected_frames"] == 60
    # another encoding is another model, with or without the saved model settings
    with pytest.raises(ValueError, match="model.dt_encoding: checkpoint has 'raw', this run 'tau'"):
        TrainingRun(
            compose_cfg(
                "total_steps=60",
                f"run_dir={tmp_path / 'run'}",
                "resume=true",
                "model.dt_encoding=tau",
            )
        )
    result = run_train("total_steps=60", "run_dir=new", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    with pytest.raises(
        ValueError, match="model.dt_encoding: checkpoint has 'raw', this run 'log10'"
    ):
        TrainingRun(
            compose_cfg(
                "total_steps=60",
                f"run_dir={tmp_path / 'new'}",
                "resume=true",
                "model.dt_encoding=log10",
            )
        )


def test_a_run_extended_past_its_total_steps_grows_its_buffer(tmp_path):
    first = run_train("total_steps=120", "checkpoint.interval=60", "run_dir=run", cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    # buffer_size follows total_steps: the saved buffer holds up to 120 transitions
    result = run_train("total_steps=200", "resume=true", "run_dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "the replay buffer grows from 120 to 200 transitions" in result.stdout
    final = resolve_checkpoint_path(tmp_path / "run" / "checkpoints")
    state = Checkpoint.read_component(final, "run_state")
    # one update per step from the 50th on, plus the burst of 10, across the resume
    assert state["collected_frames"] == 200 and state["updates"] == (200 - 50 + 1) + 10
    buffer = final / Checkpoint.manifest(final)["components"]["replay_buffer"]["path"]
    assert json.loads((buffer / "writer" / "metadata.json").read_text())["write_count"] == 200
