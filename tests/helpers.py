"""What the recipe's tests share: the tiny settings, running the example scripts as a user does,
and starting, killing and reading training runs."""

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hydra import compose, initialize_config_dir
from torchrl.checkpoint import Checkpoint, resolve_checkpoint_path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
STUDIES = EXAMPLES.parent / "studies"
sys.path.insert(0, str(EXAMPLES))
sys.path.insert(0, str(STUDIES / "tools"))  # the lab's scripts, imported by their tests
from recipe.config import config_dir_override  # noqa: E402

#: the Hydra override that finds the lab's study arms (studies/config/model) beside the recipe's
STUDY_CONFIG = config_dir_override(STUDIES / "config")

TINY = [
    "model.preset=tiny",
    "seed_steps=50",
    "seed_updates=10",
    "batch_size=16",
    "log=csv",
    "progress=false",
    "log_interval=50",
]
# Pendulum episodes of 2 s, unless a test picks another environment
SHORT_EPISODES = "env.episode_time=2.0"


def with_env(overrides):
    if any(o.startswith("env=") for o in overrides):
        return [*TINY, *overrides]
    return [*TINY, SHORT_EPISODES, *overrides]


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(EXAMPLES / "config"), version_base="1.3"):
        return compose(config_name="config", overrides=with_env(overrides))


def run_example(script, *args, cwd):
    """Run ``examples/<script>`` as a user does, from ``cwd``."""
    return subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "PYTHONPATH": str(EXAMPLES.parent)},
    )


def run_train(*overrides, cwd):
    return run_example("train.py", *with_env(overrides), cwd=cwd)


def run_main_job(*args, cwd):
    return run_example("main_job.py", *args, cwd=cwd)


def final_weights(run_dir):
    final = resolve_checkpoint_path(run_dir / "checkpoints")
    return final, Checkpoint.read_component(final, "loss_module")


def start_training(run_dir, *overrides):
    cmd = [
        sys.executable,
        str(EXAMPLES / "train.py"),
        *with_env([*overrides, f"run_dir={run_dir}"]),
    ]
    env = {**os.environ, "PYTHONPATH": str(EXAMPLES.parent)}
    # stderr to a file, not a pipe: nothing reads a pipe until the kill, and a run (with Ray,
    # every worker's output too) that fills its 64 KiB would block before its first checkpoint
    log = tempfile.TemporaryFile()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=log)
    proc.stderr_log = log
    return proc


def stderr_tail(proc, chars=3000):
    """The last ``chars`` of what a run of :func:`start_training` wrote to stderr so far."""
    proc.stderr_log.seek(0)
    return proc.stderr_log.read().decode(errors="replace")[-chars:]


def kill_after_a_new_checkpoint(proc, checkpoints, seen, timeout=300):
    deadline = time.time() + timeout
    new = set()
    while time.time() < deadline and proc.poll() is None:
        names = {p.name for p in checkpoints.iterdir()} if checkpoints.is_dir() else set()
        new = {n for n in names if n.startswith("checkpoint-")} - seen
        if new:
            time.sleep(0.5)  # a few steps into the next interval
            break
        time.sleep(0.05)
    assert proc.poll() is None, stderr_tail(proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    # a run that wrote nothing new in time says why, not the listing of a missing folder
    assert new, (
        f"no new checkpoint in {checkpoints} within {timeout} s; the run's stderr:\n"
        + stderr_tail(proc)
    )
    return {p.name for p in checkpoints.iterdir() if p.name.startswith("checkpoint-")}


def assert_seeded_and_resumed(make, key):
    """``make()``'s environment draws ``key`` from ``set_seed`` alone, and from its state_dict."""
    import torch

    env = make()
    env.set_seed(5)
    first = env.rollout(30)[key]
    again = make()
    again.set_seed(5)
    torch.testing.assert_close(again.rollout(30)[key], first, rtol=0, atol=0)
    other = make()
    other.set_seed(6)
    assert not torch.equal(other.rollout(30)[key], first)
    # the generators are in state_dict: a copy loaded with it draws what the first draws
    state = env.transform.state_dict()
    copy = make()
    copy.transform.load_state_dict(state)
    torch.testing.assert_close(copy.rollout(30)[key], env.rollout(30)[key], rtol=0, atol=0)


def dynamics_calls(world_model):
    """The (action, dt) of every call of ``world_model.dynamics`` from now on, as a list it fills."""
    calls = []
    world_model.dynamics.register_forward_pre_hook(
        lambda mod, args, kw: calls.append((args[0]["action"].clone(), args[0]["dt"].clone())),
        with_kwargs=True,
    )
    return calls
