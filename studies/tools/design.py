"""A study's design, stated before it runs: ``studies/<task>/<study>/design.yaml``.

    python studies/tools/design.py studies/<task>/<study>/design.yaml   # check it

The design names what the study is (``asks``), whether it is development, the env config
and its overrides, the initial states (``episode_set``, ``states``: shared by the seeds or
each seed's own) and training seeds, the arms (model configs), the evaluation Δt, the
budgets, the margin, the specialists (reference models trained at one Δt, by row name), and
the one family of claims the whole study is judged by (``claims``: candidate, baseline, Δt;
with ``fewer-decisions`` as a fourth item, a claim of fewer decisions per second,
:mod:`torchrl_tawm.claims`). ``merge_sweeps.py --design`` judges those claims alone and
says where they come from; tests/test_studies.py checks every design
committed under studies/ against the ledger (studies/test-sets.yaml), the env config's margin
(as it stood when the design was committed: a development study may measure the margin that
the env config states after it), and git: a design is committed before the records it judges.
The margin a study is judged with is its design's.

``EXAMPLE`` is a design file.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.config import STATES, compose_config, env_margin, episode_sets  # noqa: E402

from torchrl_tawm.family import parse_family  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
LEDGER = ROOT / "studies" / "test-sets.yaml"
#: a design file: three seeds of the final set, two arms, one claim
EXAMPLE = """\
asks: Does TAWM-Euler keep TD-MPC2's return?
development: false
env: pendulum
overrides: []
episode_set: final
states: per-seed
training_seeds: [200, 201, 202]
arms: {tawm-euler: tawm-euler, baseline: baseline}
eval_dts: [0.05, 0.1]
budgets: {steps: 8000}
margin: 0.118
specialists: {}
claims:
  - [tawm-euler, baseline-adjusted, 0.1]
"""
KEYS = (
    "asks",
    "development",
    "env",
    "overrides",
    "episode_set",
    "states",
    "training_seeds",
    "arms",
    "eval_dts",
    "budgets",
    "margin",
    "specialists",
    "claims",
)


def load_design(path: str | Path) -> dict[str, Any]:
    """The design at ``path``, checked: every key, the margin, the seeds, the claims.

    Raises:
        ValueError: naming the key and what it needs, for a design that is incomplete or
            disagrees with the env config (its margin), the ledger (its seeds on held-out
            initial states) or itself (a claim's Δt outside ``eval_dts``).
    """
    import yaml

    path = Path(path)
    design = yaml.safe_load(path.read_text())
    if not isinstance(design, dict):
        raise ValueError(f"{path} is no design: expected a mapping with {list(KEYS)}.")
    missing = [key for key in KEYS if key not in design]
    unknown = sorted(set(design) - set(KEYS))
    if missing or unknown:
        raise ValueError(
            f"{path}: a design states exactly {list(KEYS)}; missing {missing}, unknown {unknown}."
        )
    if design["episode_set"] not in episode_sets():
        raise ValueError(
            f"{path}: episode_set must be one of {episode_sets()}, got {design['episode_set']!r}."
        )
    if design["episode_set"] == "dev" and design["development"] is False:
        raise ValueError(
            f"{path}: a study on the dev initial states is development: say why in development."
        )
    stated, when = margin_when_stated(path, design)
    if abs(float(design["margin"]) - stated) > 1e-12:
        raise ValueError(
            f"{path}: margin {design['margin']} is not the env config's {stated} {when}: "
            "the margin is stated in the env config before a study runs (docs/results.md)."
        )
    seeds = design["training_seeds"]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"{path}: training_seeds must be distinct seeds, got {seeds!r}.")
    if design["episode_set"] != "dev":
        held_out = _ledger_seeds(design["episode_set"])
        outside = sorted(set(seeds) - held_out)
        if outside:
            raise ValueError(
                f"{path}: seeds {outside} are in no test set of the ledger for the "
                f"{design['episode_set']} initial states (studies/test-sets.yaml)."
            )
    if design["states"] not in STATES:
        raise ValueError(f"{path}: states must be one of {list(STATES)}, got {design['states']!r}.")
    dts = [float(dt) for dt in design["eval_dts"]]
    for name, own_dt in (design["specialists"] or {}).items():
        if not any(str(name).startswith(arm) for arm in design["arms"]) or not any(
            abs(float(own_dt) - dt) < 1e-9 for dt in dts
        ):
            raise ValueError(
                f"{path}: specialist {name!r} at {own_dt!r} s must be a variant of an arm "
                f"({sorted(design['arms'])}) trained at one of eval_dts {dts}."
            )
    if not design["claims"]:
        raise ValueError(f"{path}: state the family of claims (claims: [candidate, baseline, Δt]).")
    try:
        entries = parse_family(design["claims"])
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    for claim, (_, _, dt_claimed, _) in zip(design["claims"], entries, strict=True):
        if not any(abs(dt_claimed - dt) < 1e-9 for dt in dts):
            raise ValueError(f"{path}: claim {claim!r} names no Δt among eval_dts {dts}.")
    return design


def family(design: dict[str, Any]) -> list[tuple]:
    """The design's claims as :func:`torchrl_tawm.verdict`'s ``family``."""
    return parse_family(design["claims"])


def specialists(design: dict[str, Any]) -> dict[str, float]:
    """The design's specialists as :func:`torchrl_tawm.verdict`'s ``specialists``."""
    return {str(name): float(dt) for name, dt in (design["specialists"] or {}).items()}


def _ledger_seeds(episode_set: str) -> set[int]:
    import yaml

    sets = yaml.safe_load(LEDGER.read_text())["sets"]
    return {
        s
        for entry in sets
        if entry["initial_states"] == episode_set
        for s in entry["training_seeds"]
    }


def first_commit(path: str | Path) -> str | None:
    """The commit that first added ``path`` (``None`` if git has not seen it, or it lies
    outside the repository)."""
    found = subprocess.run(
        ["git", "log", "--diff-filter=A", "--format=%H", "--", str(path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    out = found.stdout.split() if found.returncode == 0 else []
    return out[-1] if out else None


def margin_when_stated(path: str | Path, design: dict[str, Any]) -> tuple[float, str]:
    """The env config's margin when the design at ``path`` was first committed (today's if it
    is not committed yet), and where it was read: ``"at <commit>"`` or ``"today"``.

    The margin is fixed before a study runs; a development study that measures it leaves the
    env config to state it afterwards, and its design keeps the margin it was stated with.
    """
    import yaml

    commit = first_commit(path)
    if commit is None:
        cfg = compose_config([f"env={design['env']}", *design["overrides"]])
        return env_margin(cfg.env), "today"
    shown = subprocess.run(
        ["git", "show", f"{commit}:examples/config/env/{design['env']}.yaml"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    if shown.returncode:
        raise ValueError(
            f"{path}: its env config examples/config/env/{design['env']}.yaml is not in the "
            f"commit {commit[:7]} that added the design: {shown.stderr.strip()}"
        )
    overrides = [o.split("=", 1)[1] for o in design["overrides"] if o.startswith("env.margin=")]
    margin = overrides[-1] if overrides else (yaml.safe_load(shown.stdout) or {}).get("margin")
    return (0.0 if margin in (None, "null") else float(margin)), f"at {commit[:7]}"


def committed_before(design: str | Path, records: str | Path) -> bool:
    """Whether the design's first commit is an ancestor of (or is) the records' first commit."""
    stated, recorded = first_commit(design), first_commit(records)
    if stated is None or recorded is None:
        return False
    return (
        subprocess.run(
            ["git", "merge-base", "--is-ancestor", stated, recorded], cwd=ROOT, check=False
        ).returncode
        == 0
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("design", type=Path)
    args = parser.parse_args(argv)
    design = load_design(args.design)
    print(
        f"{args.design}: {len(design['claims'])} claims, {len(design['training_seeds'])} seeds "
        f"on the {design['episode_set']} initial states, arms {sorted(design['arms'])}"
    )


if __name__ == "__main__":
    main()
