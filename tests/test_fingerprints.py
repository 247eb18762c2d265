"""The recipe's behaviour fingerprints (tests/fingerprints/record.py): each short run of a
family the studies use must give the checksum committed in tests/fingerprints/fingerprints.json.

A failure is a change of behaviour: the records under results/ made before it cannot be made
again at this commit. The message says what to do (re-record, and a CHANGELOG line naming
those records); docs/reliability.md, "Behaviour fingerprints", has the rule.
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "fingerprints"))

from record import (  # noqa: E402
    COMMON,
    FINGERPRINTS,
    environment,
    fingerprint,
    mismatch_message,
    read_records,
)

RECORDS = read_records()


def test_every_fingerprint_is_recorded():
    assert sorted(RECORDS) == sorted(FINGERPRINTS), (
        f"fingerprints.json holds {sorted(RECORDS)}, record.py defines {sorted(FINGERPRINTS)}: "
        f"run `python tests/fingerprints/record.py --write NAME` for the missing ones and drop "
        f"the entries no longer defined."
    )
    for name, entry in RECORDS.items():
        assert entry.get("environment", {}).get("torch"), (
            f"{name} was recorded without its environment: re-record it with --write {name}"
        )
        defined = {"overrides": [*COMMON, *FINGERPRINTS[name][0]], "sweep": FINGERPRINTS[name][1]}
        for key, value in defined.items():
            assert entry[key] == value, (
                f"{name}: its recorded {key} {entry[key]} are not record.py's {value}: "
                f"re-record it with `python tests/fingerprints/record.py --write {name}`."
            )


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FINGERPRINTS))
def test_fingerprint(name, tmp_path):
    sha = fingerprint(name, tmp_path)
    assert sha == RECORDS[name]["sha256"], mismatch_message(name, RECORDS[name], sha, environment())
