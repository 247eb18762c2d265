"""Issue 25 as a user tried it: a tiny Pendulum run killed at random moments, against one run straight through.

800 steps with checkpoints due every 25 (each written at the next episode boundary, or
mid-episode after 50 steps without one); the killed run gets SIGKILL five times, 8 to 16 s after
each start, and is resumed each time from its last checkpoint. Prints the checkpoints the resumes
started from and how many ``loss_module`` tensors differ at the end.

Usage, from an empty folder in the README's environment::

    python <repo>/studies/pendulum/redesign-proof/random_kills.py <repo>
"""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch
from torchrl.checkpoint import Checkpoint, resolve_checkpoint_path

REPO = Path(sys.argv[1]).resolve()
COMMON = [
    "model.preset=tiny",
    "seed_steps=50",
    "seed_updates=10",
    "batch_size=16",
    "total_steps=800",
    "checkpoint.interval=25",
    "progress=false",
    "log=none",
]


def train(run_dir: str, *extra: str, kill_after: float | None = None) -> int | None:
    command = [sys.executable, str(REPO / "examples" / "train.py"), *COMMON, f"run_dir={run_dir}"]
    process = subprocess.Popen(
        [*command, *extra],
        env={**os.environ, "PYTHONPATH": str(REPO)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    if kill_after is not None:
        time.sleep(kill_after)
        process.send_signal(signal.SIGKILL)
    return process.wait()


def last_checkpoint(run_dir: str) -> Path | None:
    directory = Path(run_dir) / "checkpoints"
    if not directory.is_dir() or not any(
        p.name.startswith("checkpoint-") for p in directory.iterdir()
    ):
        return None
    return resolve_checkpoint_path(directory)


assert train("straight") == 0
random.seed(1)
resumed_from = []
for _ in range(5):
    start = last_checkpoint("killed")
    train("killed", *(["resume=true"] if start else []), kill_after=random.uniform(8, 16))
    saved = last_checkpoint("killed")
    state = None if saved is None else Checkpoint.read_component(saved, "run_state")
    resumed_from.append(
        None if state is None else (state["collected_frames"], state["episode_boundary"])
    )
print("checkpoints after each kill (step, at an episode boundary):", resumed_from)
assert train("killed", "resume=true") == 0
straight = Checkpoint.read_component(last_checkpoint("straight"), "loss_module")
killed = Checkpoint.read_component(last_checkpoint("killed"), "loss_module")
differ = [key for key in straight if not torch.equal(straight[key], killed[key])]
print(f"{len(differ)} of {len(straight)} loss_module tensors differ from the run straight through")
