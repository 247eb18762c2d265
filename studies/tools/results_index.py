"""The index of the records: ``results/README.md``, one line per study, made from the records.

    python studies/tools/results_index.py            # rewrite results/README.md
    python studies/tools/results_index.py --check    # exit 1 if it is not what the records give

A study is a folder ``results/<task>/<study>/``; its script is ``studies/<task>/<study>/*.sh``,
whose ``# Asks:`` line says what it asks. Each of its reports (a Markdown file with a ``Commit:``
line, outside the runs' ``coverage/`` records) gives the commit its records were made at, its
wall time and its verdict line (``8 of 14 claims not shown`` is 6 of 14 shown). A report whose
records were made over several sessions has a ``history.csv`` beside it (recipe.study.HISTORY):
the commits and wall times are then its rows', not the line of the run that assembled the report.
tests/test_results.py checks that the committed index is this script's output, so a study that
lands without its line, or a record that changes under it, fails the tests.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples"))  # the recipe

from recipe.study import HISTORY  # noqa: E402

from torchrl_tawm import read_csv  # noqa: E402

RESULTS, STUDIES = ROOT / "results", ROOT / "studies"
LEDGER = STUDIES / "test-sets.yaml"

HEADER = """# Records

Every number the README and the docs quote is a row of a record here; `tests/test_results.py`
makes each report again from its `sweep.csv` with today's code, and `docs/results.md` says how a
claim is judged. One folder per study, `results/<task>/<study>/`; its script, whose header is
the study's design (stated before its first run), is `studies/<task>/<study>/`. A record says
the command it was made with, the commit and the wall time. Superseded runs live in git history.

This page is made by `python studies/tools/results_index.py` from the records and the scripts'
`# Asks:` lines; a test checks that it is complete.

"""

FOOTER = """
## Paths in older records

The records keep the commands as they ran, with the paths of their time. The layout of
results/<task>/<study>/ and studies/ (issue 41) moved them: `results/pendulum_test/` is now
`results/pendulum/test/`, `results/timing-cartpole/` is `results/dmc-cartpole-swingup/timing/`,
`results/margins/` is `results/all-tasks/margins/`, the study scripts `results/<study>/study.sh`
are `studies/<task>/<study>/study.sh`, and `examples/merge_sweeps.py`, `examples/coverage.py` and
the other analysis scripts are under `studies/tools/`. The per-run CSVs of a study
(`<study>/runs/*.csv`) were dropped where its `sweep.csv` holds them row for row: `git show
d1ac208:results/<old path>/runs/<run>.csv` brings one back, and `studies/tools/merge_sweeps.py`
merges per-run CSVs on demand.
"""

_VERDICT = re.compile(
    r"^(?:(?P<missed>\d+) of (?P<of>\d+) claims not shown(?:, (?P<unmade>\d+) not made)?"
    r"|every claim shown) \((?P<claims>\d+) claims?;"
)


def _shown(match: re.Match) -> str:
    """``"6 of 14 shown"`` from a verdict line (``"8 of 14 claims not shown (14 claims; ..."``)."""
    claims = int(match["claims"])
    shown = claims - int(match["missed"] or 0)
    unmade = f" ({match['unmade']} not made)" if match["unmade"] else ""
    return f"{shown} of {claims} shown{unmade}"


def study_folders() -> list[Path]:
    """``results/<task>/<study>/``, sorted."""
    return sorted(p for p in RESULTS.glob("*/*") if p.is_dir() and p.name != "__pycache__")


def reports(study: Path) -> list[Path]:
    """The study's reports: Markdown files with a ``Commit:`` line, outside ``coverage/`` records."""
    found = []
    for path in sorted(study.rglob("*.md")):
        inner = path.relative_to(study).parts[:-1]
        if "coverage" in inner or path.name == "README.md":
            continue
        if re.search(r"Commit: `[0-9a-f]{7}", path.read_text()):
            found.append(path)
    return found


def asks(study: Path) -> tuple[str, str]:
    """The study's script (from the repository root) and its ``# Asks:`` line."""
    folder = STUDIES / study.relative_to(RESULTS)
    scripts = sorted(folder.glob("*.sh"))
    if not scripts:
        raise FileNotFoundError(f"{study} has no script: expected {folder}/study.sh")
    for line in scripts[0].read_text().splitlines():
        if line.startswith("# Asks: "):
            return str(scripts[0].relative_to(ROOT)), line[len("# Asks: ") :]
    raise ValueError(f"{scripts[0]} has no '# Asks: ...' line: say what the study asks")


def ledger() -> list[dict]:
    """The test sets of ``studies/test-sets.yaml``."""
    import yaml

    return yaml.safe_load(LEDGER.read_text())["sets"]


def reused_sets(name: str) -> list[str]:
    """The test sets the study ``<task>/<study>`` reused after they were spent."""
    return [entry["name"] for entry in ledger() if name in (entry.get("reused_by") or {})]


def _seeds(seeds: list[int]) -> str:
    """``"100-104"`` for consecutive seeds, else the list."""
    consecutive = seeds == list(range(seeds[0], seeds[-1] + 1))
    return (
        f"{seeds[0]}-{seeds[-1]}" if consecutive and len(seeds) > 2 else ", ".join(map(str, seeds))
    )


def ledger_table() -> str:
    """The ledger as the index shows it: a row per test set."""
    lines = [
        "| test set | task | training seeds | initial states | its test | reused after it was spent "
        "(development) |",
        "|---|---|---|---|---|---|",
    ]
    for entry in ledger():
        reused = entry.get("reused_by") or {}
        lines.append(
            "| "
            + " | ".join(
                [
                    entry["name"],
                    entry["task"],
                    _seeds(entry["training_seeds"]),
                    f"`episode_seeds.{entry['initial_states']}`",
                    f"[{entry['test']}]({entry['test']}/)" if entry["test"] else "not run yet",
                    "; ".join(f"[{name}]({name}/): {why}" for name, why in reused.items())
                    or "none",
                ]
            )
            + " |"
        )
    return "\n".join(lines)


def row(study: Path) -> str:
    """The study's line of the index."""
    script, question = asks(study)
    reused = reused_sets(str(study.relative_to(RESULTS)))
    if reused:
        question += f" (development: reuses the test set {', '.join(reused)})"
    commits, walls, verdicts = [], [], []
    found, histories = reports(study), set()
    for path in found:
        text = path.read_text()
        history = path.parent / HISTORY
        if history.is_file():
            if history not in histories:  # the reports beside one history share its rows
                histories.add(history)
                for run in read_csv(history):
                    commits += [run["commit"]] if run["commit"] not in commits else []
                    walls.append(f"{run['wall_time_s']} s")  # each run its own, equal or not
        else:
            commit = re.search(r"Commit: `([0-9a-f]{7})", text).group(1)
            commits += [commit] if commit not in commits else []
            wall = re.search(r"Wall time: ([\d.]+) s", text)
            if wall and f"{wall.group(1)} s" not in walls:
                walls.append(f"{wall.group(1)} s")
        lines = [_shown(m) for m in map(_VERDICT.match, text.splitlines()) if m]
        if lines:
            where = path.relative_to(study).as_posix().removesuffix("/sweep.md")
            verdicts.append(f"{where}: {lines[-1]}" if len(found) > 1 else lines[-1])
    name = str(study.relative_to(RESULTS))
    design = STUDIES / name / "design.yaml"
    if design.is_file() and not (study / "sweep.md").is_file():
        # a designed study in progress: its parts' reports judge their own claims, not the design's
        stated = len(re.findall(r"^  - \[", design.read_text(), flags=re.MULTILINE))
        done = ", ".join(path.relative_to(study).parent.as_posix() for path in found)
        verdicts = [
            f"in progress: the design's {stated} claims are judged when every part is in; on "
            f"record: {done or 'nothing yet'}, each part judging its own claims: "
            + ("; ".join(verdicts) or "none")
        ]
    cells = [
        f"[{name}]({name}/)",
        question,
        f"`{script}`",
        ", ".join(f"`{c}`" for c in commits) or "none (records without a report)",
        ", ".join(walls) or "not recorded",
        "; ".join(verdicts) or "no claims (a probe or a table)",
    ]
    return "| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |"


def index() -> str:
    """The whole of ``results/README.md``."""
    table = [
        "| study | asks | script | commit | wall time | verdict |",
        "|---|---|---|---|---|---|",
        *(row(study) for study in study_folders()),
    ]
    sets = (
        "\n## Test sets\n\nEach test set is spent once (`studies/test-sets.yaml`, checked against "
        "the records by `tests/test_results.py`): its test is the one study that reports on it; a "
        "study that trained or evaluated on it after that is development.\n\n"
    )
    return HEADER + "\n".join(table) + "\n" + sets + ledger_table() + "\n" + FOOTER


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    made, path = index(), RESULTS / "README.md"
    if args.check:
        if not path.exists() or path.read_text() != made:
            print(f"{path} is not what the records give: run {Path(__file__).name}")
            return 1
        return 0
    path.write_text(made)
    print(f"wrote {path.relative_to(ROOT)} ({len(study_folders())} studies)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
