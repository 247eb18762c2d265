"""A run's checkpoints: what identifies the model, and what is verified before a resume.

``examples/train.py`` checkpoints with :mod:`torchrl.checkpoint`; this module adds what
a resume needs to trust a checkpoint:

- :func:`model_identity`: the model a checkpoint holds, as ``make_tawm`` resolved it
  (so a config entry left ``null`` compares by the value it stood for);
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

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
