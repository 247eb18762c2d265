"""A run's checkpoints: what identifies the model, and what is verified before a resume.

``examples/train.py`` checkpoints with :mod:`torchrl.checkpoint`; this module adds what
a resume needs to trust a checkpoint:

- :func:`model_identity`: the model a checkpoint holds, as ``make_tawm`` resolved it
  (so a config entry left ``null`` compares by the value it stood for);
- :class:`ExtendableReplayBuffer`: the replay buffer as a checkpoint component, whose
  saved content loads into a larger buffer (a run extended past its ``total_steps``);
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torchrl.checkpoint import Checkpoint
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
