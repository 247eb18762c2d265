"""The family of claims a study states before it runs, as :func:`~torchrl_tawm.verdict` reads it.

A family is a list of entries, each ``(candidate, baseline, Δt)`` (the reward claim of the
regime the Δt falls in: *clearly above* above the baselines' training Δt, *not below* at and
below it) or ``(candidate, baseline, Δt, "fewer-decisions")``:

- **Fewer decisions.** A candidate that chooses how long each decision lasts makes *fewer
  decisions* than the baseline at a Δt: the test of ``difference > 0`` on the decisions per
  second of simulated time the candidate saves, per paired episode (regime
  ``"decisions"``). A row's rate is :func:`decisions_per_second`. With the reward claim at
  the same Δt it is the claim "at TD-MPC2's return, fewer decisions"; both are judged in the
  one family.
- **Only what is stated is judged.** :func:`select_stated` keeps the claims a family states,
  in its order; a stated entry the rows cannot make comes back unmatched (the verdict makes
  it a claim *not made*), and a comparison the rows allow that no entry states is named, not
  judged.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from torchrl_tawm.dt import same_dt

__all__ = ["FEWER_DECISIONS", "decisions_per_second", "parse_family", "select_stated"]

#: the kind a family entry names to claim fewer decisions per second than the baseline
FEWER_DECISIONS = "fewer-decisions"

#: an entry as :func:`parse_family` returns it: candidate, baseline, Δt, kind (``""`` for
#: the reward claim, :data:`FEWER_DECISIONS` for fewer decisions)
Entry = tuple[str, str, float, str]


def decisions_per_second(row: Mapping[str, Any]) -> float:
    """A row's decisions per second of simulated time: its ``decisions_per_second`` column
    where it has one (:func:`~torchrl_tawm.episodes.seeded_episodes` records it), else
    ``1 / dt`` (a model stepping at a fixed Δt decides once per Δt).

    Examples:
        >>> decisions_per_second({"dt": 0.05}), decisions_per_second(
        ...     {"dt": 0.05, "decisions_per_second": "12.5"})
        (20.0, 12.5)
    """
    value = row.get("decisions_per_second")
    if value is None or value == "":
        return 1.0 / float(row["dt"])
    return float(value)


def parse_family(family: Iterable[tuple]) -> list[Entry]:
    """The family's entries as ``(candidate, baseline, Δt, kind)``, kind ``""`` for the
    reward claim (an entry it returns reads back as itself).

    Raises:
        ValueError: if an entry is not ``(candidate, baseline, Δt)`` or ``(candidate,
            baseline, Δt, "fewer-decisions")`` with Δt a number of seconds.

    Examples:
        >>> parse_family([("tawm", "base", 0.2), ["tawm", "base", 0.05, "fewer-decisions"]])
        [('tawm', 'base', 0.2, ''), ('tawm', 'base', 0.05, 'fewer-decisions')]
    """
    entries = []
    for entry in family:
        if (
            len(entry) not in (3, 4)
            or not isinstance(entry[2], (int, float))
            or isinstance(entry[2], bool)
            or (len(entry) == 4 and entry[3] not in ("", FEWER_DECISIONS))
        ):
            raise ValueError(
                f"family holds (candidate, baseline, Δt) claims, or (candidate, baseline, Δt, "
                f"{FEWER_DECISIONS!r}) ones, got {entry!r}: name the time-aware model, the "
                "fixed-Δt one and the evaluation Δt in seconds."
            )
        kind = str(entry[3]) if len(entry) == 4 else ""
        entries.append((str(entry[0]), str(entry[1]), float(entry[2]), kind))
    return entries


def select_stated(
    pending: Iterable[dict], entries: list[Entry]
) -> tuple[list[tuple[int, dict]], list[str], list[tuple[int, Entry]]]:
    """The claims the entries state, each with the index of the first entry it answers; the
    comparisons no entry states, in words; and the entries no claim answers, with their index.

    A claim (a dict with ``candidate``, ``baseline``, ``dt`` and ``regime``) answers an
    entry of its candidate, Δt and kind whose baseline is one of the claim's (``"a = b"``
    names the identical baselines ``a`` and ``b``).
    """
    kept: list[tuple[int, dict]] = []
    outside: list[str] = []
    matched: set[Entry] = set()
    for claim in pending:
        names = claim["baseline"].split(" = ")
        kind = FEWER_DECISIONS if claim["regime"] == "decisions" else ""
        hits = [
            (i, e)
            for i, e in enumerate(entries)
            if e[0] == claim["candidate"]
            and e[1] in names
            and same_dt(e[2], claim["dt"])
            and e[3] == kind
        ]
        if hits:
            kept.append((hits[0][0], claim))
            matched.update(e for _, e in hits)
        else:
            outside.append(f"{claim['candidate']} against {claim['baseline']} at {claim['dt']:g} s")
    unmatched = [(i, e) for i, e in enumerate(entries) if e not in matched]
    return kept, outside, unmatched
