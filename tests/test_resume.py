"""Checkpoints and resume: refused settings, identity, extension, leftovers, verification, exactness.

Runs at the ``tiny`` preset with the settings of ``test_recipe.py`` (Pendulum, 2-s episodes).
"""

import pytest
from test_recipe import compose_cfg, run_train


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
        TrainingRun(compose_cfg(f"run_dir={tmp_path / 'run'}", "resume=true", "seed=1"))
