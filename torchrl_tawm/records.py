"""A Δt sweep's records as rows: the CSV a sweep writes as episodes finish, and reads back.

A row is a mapping, or any object with a ``row()`` method returning one (an
:class:`~torchrl_tawm.evaluation.EpisodeRecord`); :data:`FIELDS` are the CSV's
columns. :mod:`torchrl_tawm.report` condenses the rows (summary, table, plot, verdict)
and re-exports these names.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from torchrl_tawm.dt import same_dt

__all__ = [
    "FIELDS",
    "ROLES",
    "rows_of",
    "roles_of",
    "seed_means",
    "write_csv",
    "read_csv",
    "merge_csvs",
]

#: What a model is to the verdict, recorded in the ``role`` column: a ``time-aware``
#: model (a candidate), a ``fixed-dt`` model (a baseline it is compared with), or a
#: ``reference`` (e.g. zero action, an oracle trained at another Δt), reported beside them.
ROLES = ("time-aware", "fixed-dt", "reference")

#: The columns of a sweep's CSV, in order. ``episode_set`` names the initial states the
#: episodes were drawn from (``"dev"``: settings are chosen on them; ``"test"``: held out);
#: ``action_rms`` how hard the policy acted (:func:`~torchrl_tawm.episodes.run_episodes`),
#: empty in the CSVs written before it was recorded; ``decisions_per_second`` the decisions
#: per second of simulated time of a policy that chose its durations, empty for one that
#: decided once per ``dt`` (:func:`~torchrl_tawm.family.decisions_per_second` reads both),
#: kept so that a merged sweep judges a fewer-decisions claim as its inputs did.
FIELDS = (
    "model",
    "role",
    "integrator",
    "seed",
    "dt",
    "episode",
    "return",
    "time_avg_reward",
    "success",
    "steps",
    "action_rms",
    "decisions_per_second",
    "episode_set",
)


def rows_of(records: Iterable[Any]) -> list[dict]:
    """The records as rows (dicts): each record's ``row()``, or a copy of the mapping."""
    return [r.row() if hasattr(r, "row") else dict(r) for r in records]


def roles_of(records: Iterable[Any]) -> dict[str, str]:
    """Each model's role, read from the rows' ``role`` column.

    Raises:
        ValueError: if a row has no role, a role is not one of
            :data:`~torchrl_tawm.records.ROLES`, or a model's rows disagree.

    Examples:
        >>> roles_of([{"model": "a", "role": "time-aware"}, {"model": "b", "role": "reference"}])
        {'a': 'time-aware', 'b': 'reference'}
    """
    roles: dict[str, str] = {}
    for row in rows_of(records):
        model, role = str(row["model"]), row.get("role")
        if role not in ROLES:
            raise ValueError(
                f"The rows of {model!r} have role {role!r}; every row needs one of "
                f"{list(ROLES)} in its 'role' column (SweepAgent(role=...) records it)."
            )
        if roles.setdefault(model, role) != role:
            raise ValueError(
                f"The rows of {model!r} disagree on its role: {roles[model]!r}, {role!r}."
            )
    return roles


def seed_means(
    records: Iterable[Any], model: str, dt: float, metric: str = "time_avg_reward"
) -> dict[int, dict[int, float]]:
    """``{training seed: {episode: value}}`` of ``model`` at ``dt``.

    Examples:
        >>> rows = [{"model": "a", "seed": s, "dt": 0.1, "episode": e, "time_avg_reward": s + e}
        ...         for s in (0, 1) for e in (0, 1)]
        >>> seed_means(rows, "a", 0.1)
        {0: {0: 0.0, 1: 1.0}, 1: {0: 1.0, 1: 2.0}}
    """
    found: dict[int, dict[int, float]] = {}
    for row in rows_of(records):
        if str(row["model"]) == model and same_dt(float(row["dt"]), dt):
            value = row.get(metric)
            if value is not None and value != "":
                found.setdefault(int(row.get("seed", 0)), {})[int(row["episode"])] = float(value)
    return found


def write_csv(records: Iterable[Any], path: str | Path) -> Path:
    """Write the records as CSV (columns :data:`FIELDS`) atomically.

    Args:
        records: rows (mappings) or records with a ``row()`` method.
        path: the CSV file; its folder is made if missing.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from torchrl_tawm import read_csv, write_csv
        >>> rows = [{"model": "a", "seed": 0, "dt": 0.1, "episode": 0, "time_avg_reward": -0.5}]
        >>> path = write_csv(rows, Path(tempfile.mkdtemp()) / "sweep.csv")
        >>> read_csv(path)[0]["time_avg_reward"]
        '-0.5'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=FIELDS, extrasaction="ignore")
        writer.writeheader()
        for row in rows_of(records):
            writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in FIELDS})
    tmp.replace(path)
    return path


def read_csv(path: str | Path) -> list[dict]:
    """Read a sweep CSV back as rows (every value a string, as :mod:`csv` reads it).

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from torchrl_tawm import read_csv, write_csv
        >>> rows = [{"model": "a", "dt": 0.1, "episode": 0, "time_avg_reward": -0.5}]
        >>> path = write_csv(rows, Path(tempfile.mkdtemp()) / "sweep.csv")
        >>> row = read_csv(path)[0]
        >>> row["model"], row["dt"], row["time_avg_reward"]
        ('a', '0.1', '-0.5')
    """
    with Path(path).open(newline="") as file:
        return list(csv.DictReader(file))


def merge_csvs(paths: Iterable[str | Path]) -> list[dict]:
    """The rows of every sweep CSV in ``paths``, refusing an episode that two of them hold.

    An episode is ``(model, seed, dt, episode)``: the seeds of a study, swept one run at a time,
    merge into one table; the same episode twice means a run was swept twice or two files were
    named by mistake.

    Raises:
        ValueError: naming the episode and both files, or if the files hold no row.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from torchrl_tawm.records import merge_csvs, write_csv
        >>> folder = Path(tempfile.mkdtemp())
        >>> a = write_csv([{"model": "m", "seed": 0, "dt": 0.1, "episode": 0}], folder / "a.csv")
        >>> b = write_csv([{"model": "m", "seed": 1, "dt": 0.1, "episode": 0}], folder / "b.csv")
        >>> [row["seed"] for row in merge_csvs([a, b])]
        ['0', '1']
        >>> merge_csvs([a, a])
        Traceback (most recent call last):
        ...
        ValueError: The episode ('m', '0', 0.1, 0) is in both ...a.csv and ...a.csv.
    """
    rows: list[dict] = []
    seen: dict[tuple, Path] = {}
    paths = [Path(p) for p in paths]
    for path in paths:
        for row in read_csv(path):
            key = (row["model"], row["seed"], float(row["dt"]), int(row["episode"]))
            if key in seen:
                raise ValueError(f"The episode {key} is in both {seen[key]} and {path}.")
            seen[key] = path
            rows.append(row)
    if not rows:
        raise ValueError(f"No rows in {[str(p) for p in paths]}.")
    return rows
