"""A run's checkpoints: what identifies the model, and what is verified before a resume.

``examples/train.py`` checkpoints with :mod:`torchrl.checkpoint`; this module adds what
a resume needs to trust a checkpoint:

- :func:`model_identity`: the model a checkpoint holds, as ``make_tawm`` resolved it
  (so a config entry left ``null`` compares by the value it stood for);
- :class:`ExtendableReplayBuffer`: the replay buffer as a checkpoint component, whose
  saved content loads into a larger buffer (a run extended past its ``total_steps``);
- :func:`remove_leftovers`: the staging folders of writes a kill interrupted are not
  checkpoints; they are removed when the next run starts;
- :class:`VerifiedRotation`: each checkpoint is written with ``checksums.json`` (size and
  SHA-256 of every file) and published by one rename; :func:`intact_checkpoint` verifies
  them and falls back, out loud, to the newest checkpoint whose files are intact;
- :func:`non_finite_tensors`: the weights a resume refuses (NaN or infinite values).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import sys
import uuid
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig
from torchrl.checkpoint import Checkpoint, CheckpointOptions, CheckpointRotation, RunCheckpointer
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

#: ``make_tawm`` settings that do not change which model a checkpoint holds
_NOT_IDENTITY = ("device",)


def model_identity(config: Mapping[str, Any]) -> dict[str, Any]:
    """The model's resolved settings (``TAWMParts.config``) as JSON values, less the device.

    Examples:
        >>> model_identity({"dt_encoding": "raw", "dt_key": "dt", "device": "cpu", "keys": ("a",)})
        {'dt_encoding': 'raw', 'dt_key': 'dt', 'keys': ['a']}
    """
    values = {key: value for key, value in config.items() if key not in _NOT_IDENTITY}
    return json.loads(json.dumps(values, default=str))


def identity_mismatches(saved: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """``model.<key>: checkpoint has ..., this run ...`` for each setting both know and differ on.

    A setting only one side knows (an option added to ``make_tawm`` since) is not compared.

    Examples:
        >>> identity_mismatches({"dt_encoding": "raw", "old": 1}, {"dt_encoding": "tau"})
        ["model.dt_encoding: checkpoint has 'raw', this run 'tau'"]
    """
    return [
        f"model.{key}: checkpoint has {saved[key]!r}, this run {current[key]!r}"
        for key in sorted(set(saved) & set(current))
        if saved[key] != current[key]
    ]


def _storage_size(buffer_dir: Path) -> int:
    """The capacity of the storage dumped in ``buffer_dir`` (a replay buffer's ``dump``)."""
    meta = json.loads((buffer_dir / "storage" / "meta.json").read_text())
    stack = [meta]
    while stack:
        entry = stack.pop()
        if isinstance(entry, Mapping) and "shape" in entry and "dtype" in entry:
            return int(entry["shape"][0])
        if isinstance(entry, Mapping):
            stack.extend(value for value in entry.values() if isinstance(value, Mapping))
    raise ValueError(f"No stored tensor was found in {buffer_dir / 'storage'}.")


def saved_buffer_size(checkpoint: Path) -> int | None:
    """The capacity of the replay buffer a checkpoint holds, or ``None`` if it holds none."""
    record = Checkpoint.manifest(checkpoint)["components"].get("replay_buffer")
    if record is None:
        return None
    return _storage_size(Path(checkpoint) / record["path"])


class ExtendableReplayBuffer:
    """A replay buffer as a checkpoint component (``dump`` / ``load``, as the buffer's own).

    A saved buffer loads into one of the same capacity as the buffer itself does,
    and into a larger one (``buffer_size`` follows ``total_steps``, which a resumed
    run may extend) with its transitions in the order they were written: oldest
    first, then the buffer fills on. A smaller buffer is refused.

    Examples:
        >>> import tempfile
        >>> from tensordict import TensorDict
        >>> small = TensorDictReplayBuffer(storage=LazyTensorStorage(4))
        >>> _ = small.extend(TensorDict({"x": torch.arange(4.0)}, [4]))
        >>> path = tempfile.mkdtemp()
        >>> ExtendableReplayBuffer(small).dump(path)
        >>> large = TensorDictReplayBuffer(storage=LazyTensorStorage(8))
        >>> ExtendableReplayBuffer(large).load(path)
        >>> len(large), large[:]["x"].tolist()
        (4, [0.0, 1.0, 2.0, 3.0])
    """

    def __init__(self, buffer: TensorDictReplayBuffer) -> None:
        self.buffer = buffer

    def dump(self, path: str | Path) -> None:
        self.buffer.dump(path)

    def load(self, path: str | Path) -> None:
        path = Path(path)
        saved, capacity = _storage_size(path), int(self.buffer.storage.max_size)
        if saved == capacity:
            self.buffer.load(path)
            return
        if saved > capacity:
            raise ValueError(
                f"The checkpoint's replay buffer holds up to {saved} transitions, this run's "
                f"{capacity}: pass buffer_size={saved} or more."
            )
        previous = TensorDictReplayBuffer(storage=LazyTensorStorage(saved))
        previous.load(path)
        count, written = len(previous), int(previous.write_count)
        order = torch.arange(count)
        if written > saved:  # the ring wrapped: the oldest transition sits at the cursor
            order = (order + written % saved) % saved
        self.buffer.extend(previous.storage[order])


#: the file of sizes and SHA-256 sums written into each checkpoint
CHECKSUMS = "checksums.json"
#: the suffix a damaged checkpoint is renamed with when a resume falls back past it
DAMAGED_SUFFIX = ".damaged"
_CHECKPOINT = re.compile(r"checkpoint-(\d+)")
# torchrl.checkpoint's and VerifiedRotation's temporary names: ".<name>.<kind>-<uuid hex>"
_LEFTOVER = re.compile(r"\..*\.(stage|archive|backup|delete)-[0-9a-f]{32}")


def checkpoints_in(directory: str | Path) -> list[Path]:
    """The checkpoints of a run's checkpoint folder, oldest first, damaged or not.

    Staging leftovers and checkpoints set aside as damaged are not among them.
    """
    directory = Path(directory)
    if not directory.is_dir():
        return []
    found = [p for p in directory.iterdir() if _CHECKPOINT.fullmatch(p.name) and p.is_dir()]
    return sorted(found, key=lambda p: int(_CHECKPOINT.fullmatch(p.name).group(1)))


def has_checkpoints(directory: str | Path) -> bool:
    """Whether a checkpoint folder holds a run's checkpoints (intact, damaged or set aside)."""
    directory = Path(directory)
    return bool(checkpoints_in(directory)) or (
        directory.is_dir()
        and any(
            _CHECKPOINT.fullmatch(p.name.removesuffix(DAMAGED_SUFFIX))
            for p in directory.iterdir()
            if p.name.endswith(DAMAGED_SUFFIX)
        )
    )


def remove_leftovers(directory: str | Path) -> list[Path]:
    """Remove the staging folders (and files) of checkpoint writes that were interrupted.

    Each removal is printed. Returns the paths removed.
    """
    directory = Path(directory)
    if not directory.is_dir():
        return []
    removed = []
    for path in sorted(directory.iterdir()):
        if _LEFTOVER.fullmatch(path.name):
            print(f"Removing {path}: left by a checkpoint write that was interrupted.")
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
            removed.append(path)
    return removed


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _files(checkpoint: Path) -> list[str]:
    return sorted(
        p.relative_to(checkpoint).as_posix()
        for p in checkpoint.rglob("*")
        if p.is_file() and p.name != CHECKSUMS
    )


def write_checksums(checkpoint: str | Path) -> Path:
    """Write ``checksums.json`` (size and SHA-256 of every other file) into ``checkpoint``."""
    checkpoint = Path(checkpoint)
    files = {
        name: {"size": (checkpoint / name).stat().st_size, "sha256": _sha256(checkpoint / name)}
        for name in _files(checkpoint)
    }
    path = checkpoint / CHECKSUMS
    temporary = checkpoint / f".{CHECKSUMS}.{uuid.uuid4().hex}"
    temporary.write_text(json.dumps({"algorithm": "sha256", "files": files}, indent=1) + "\n")
    os.replace(temporary, path)
    return path


def checkpoint_problem(checkpoint: str | Path) -> str | None:
    """What is wrong with a checkpoint's files, or ``None`` when they are as written."""
    checkpoint = Path(checkpoint)
    try:
        Checkpoint.manifest(checkpoint)
    except Exception as err:  # any unreadable manifest makes the checkpoint unusable
        return f"its manifest.json is unreadable: {err}"
    path = checkpoint / CHECKSUMS
    if not path.is_file():
        return f"its {CHECKSUMS} is missing"
    try:
        expected = json.loads(path.read_text())["files"]
        sizes = {name: int(entry["size"]) for name, entry in expected.items()}
        sums = {name: str(entry["sha256"]) for name, entry in expected.items()}
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        return f"file {CHECKSUMS} is unreadable: {type(err).__name__}: {err}"
    present = _files(checkpoint)
    for name in sorted(set(present) - set(sizes)):
        return f"file {name} is not listed in {CHECKSUMS}"
    for name in sorted(sizes):
        file = checkpoint / name
        if not file.is_file():
            return f"file {name} is missing"
        size = file.stat().st_size
        if size != sizes[name]:
            return f"file {name}: expected {sizes[name]} bytes, got {size}"
        digest = _sha256(file)
        if digest != sums[name]:
            return f"file {name}: expected sha256 {sums[name]}, got {digest}"
    return None


def intact_checkpoint(directory: str | Path, *, set_aside: bool = False) -> Path:
    """The newest checkpoint of ``directory`` whose files are intact.

    Each newer damaged checkpoint is named on stderr with what is wrong and the
    checkpoint used instead; with ``set_aside=True`` it is renamed with the
    ``.damaged`` suffix, so that neither the next resume nor the rotation takes it
    for the newest.

    Raises:
        FileNotFoundError: there is no checkpoint in ``directory``.
        ValueError: every checkpoint is damaged; the message names each and why.
    """
    directory = Path(directory)
    candidates = checkpoints_in(directory)
    if not candidates:
        raise FileNotFoundError(f"No checkpoint was found in {directory}.")
    damaged: list[tuple[Path, str]] = []
    for checkpoint in reversed(candidates):
        problem = checkpoint_problem(checkpoint)
        if problem is None:
            break
        damaged.append((checkpoint, problem))
    else:
        raise ValueError(
            f"Every checkpoint in {directory} is damaged: "
            + "; ".join(f"{path.name} ({problem})" for path, problem in damaged)
            + ". Nothing can be resumed from them; start a new run in another run_dir=..."
        )
    for path, problem in damaged:
        moved = ""
        if set_aside:
            aside = path.with_name(path.name + DAMAGED_SUFFIX)
            os.replace(path, aside)
            moved = f"; it is set aside as {aside.name}"
        print(
            f"checkpoint {path} is damaged ({problem}); resuming from {checkpoint}{moved}.",
            file=sys.stderr,
        )
    return checkpoint


class VerifiedRotation(CheckpointRotation):
    """A :class:`~torchrl.checkpoint.CheckpointRotation` whose checkpoints carry checksums.

    Each checkpoint is written to a staging folder, gets ``checksums.json``, and is
    published by one rename: a checkpoint folder without its checksums is never seen
    under its final name. Directory checkpoints only.
    """

    def save(
        self,
        checkpoint: Checkpoint,
        *,
        step: int,
        metadata: Mapping[str, Any] | None = None,
        components: Collection[str] | None = None,
        component_options: Mapping[str, CheckpointOptions] | None = None,
    ) -> Path:
        if checkpoint.format != "directory":
            raise ValueError(
                f"VerifiedRotation writes directory checkpoints, not {checkpoint.format!r}."
            )
        self.directory.mkdir(parents=True, exist_ok=True)
        destination = self.directory / f"{self.prefix}-{step:012d}"
        stage = destination.with_name(f".{destination.name}.stage-{uuid.uuid4().hex}")
        try:
            checkpoint.save(
                stage,
                components=components,
                component_options=component_options,
                metadata=metadata,
            )
            write_checksums(stage)
            if destination.exists():
                old = destination.with_name(f".{destination.name}.delete-{uuid.uuid4().hex}")
                os.replace(destination, old)
                shutil.rmtree(old)
            os.replace(stage, destination)
        finally:
            if stage.exists():
                shutil.rmtree(stage)
        self.prune()
        return destination


def non_finite_tensors(state: Mapping[str, Any], prefix: str = "") -> list[str]:
    """The keys of the floating tensors of a (nested) state dict holding NaN or infinite values.

    Examples:
        >>> non_finite_tensors({"a": torch.ones(2), "b": {"c": torch.tensor([1.0, float("nan")])}})
        ['b.c']
    """
    found = []
    for key, value in state.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            found.extend(non_finite_tensors(value, f"{name}."))
        elif isinstance(value, torch.Tensor) and value.is_floating_point():
            if not bool(torch.isfinite(value).all()):
                found.append(name)
    return found


def checkpoint_dir(cfg: DictConfig) -> Path:
    """Where a run's checkpoints go: ``<run_dir>/checkpoints``."""
    return Path(cfg.run_dir) / "checkpoints"


def make_checkpointer(cfg: DictConfig, resume_path: Path | None, **components) -> RunCheckpointer:
    """The run's ``RunCheckpointer`` over ``components`` (docs/reliability.md lists them).

    Every ``checkpoint.interval`` steps, keeping the last ``checkpoint.keep_last``, each
    written with the checksums of its files (:class:`VerifiedRotation`); the replay buffer
    is optional, left out with ``checkpoint.include_replay_buffer=false``.
    """
    checkpointer = RunCheckpointer(
        Checkpoint(**components),
        directory=checkpoint_dir(cfg),
        interval=int(cfg.checkpoint.interval),
        keep_last=int(cfg.checkpoint.keep_last),
        exclude=() if cfg.checkpoint.include_replay_buffer else ("replay_buffer",),
        optional=("replay_buffer",),
        resume_path=resume_path,
    )
    checkpointer.rotation = VerifiedRotation(
        checkpointer.rotation.directory, keep_last=int(cfg.checkpoint.keep_last)
    )
    return checkpointer
