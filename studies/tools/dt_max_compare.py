"""Judge the two Δt_max proposers against the candidates' own sweeps, by a design's stated rule.

    python studies/tools/dt_max_compare.py --design studies/pendulum/dt-max-dev/design.yaml \\
        --sweep results/pendulum/dt-max-dev/sweep.csv \\
        --probes results/pendulum/dt-max-dev/probe/seed0 ... \\
        --bandits results/pendulum/dt-max-dev/bandit/seed0 ... \\
        --out results/pendulum/dt-max-dev/compare.md

The design's arms that are time-aware are the candidates, each a Δt_max (its config's
``env.dt_max``). Each candidate's claims against TD-MPC2 are the design's family judged on the
sweep (Holm over all of them, :func:`torchrl_tawm.verdict`); the best candidate is the one with
the most claims shown, a tie broken by the higher mean over the sweep's Δt of its seed-mean
reward (``choose_arm.scores``). Each proposer's proposal is the median of its seeds' (the
``Proposed Δt_max`` line of each ``dt_max.md`` from ``examples/dt_max.py``, or ``bandit.md``
from ``examples/dt_max_bandit.py``); the chosen proposer is the one whose proposal lies fewer
octaves from the best candidate's Δt_max, a tie going to the probe (one run, where the bandit
needs one per candidate). Prints the chosen proposer and writes the tables and the rule to
``--out``.
"""

from __future__ import annotations

import argparse
import math
import re
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from choose_arm import scores  # noqa: E402
from design import family, load_design  # noqa: E402
from recipe.config import compose_config, config_dir_override  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402

from torchrl_tawm import read_csv, verdict  # noqa: E402

STUDY_CONFIG = Path(__file__).resolve().parents[1] / "config"
#: the line both proposers end their report with
PROPOSAL = re.compile(r"^Proposed Δt_max: ([0-9.eE+-]+) s", re.M)
#: each proposer's report file, by the name this tool gives it
REPORTS = {"probe": "dt_max.md", "bandit": "bandit.md"}


def read_proposal(folder: str | Path, proposer: str) -> float:
    """The Δt_max proposed in ``folder``'s report of ``proposer`` (``"probe"`` or ``"bandit"``).

    Raises:
        FileNotFoundError: if the folder holds no such report.
        ValueError: if the report states no proposal.
    """
    path = Path(folder) / REPORTS[proposer]
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} is missing: pass the --out folder of examples/"
            f"{'dt_max.py' if proposer == 'probe' else 'dt_max_bandit.py'} as a {proposer}."
        )
    found = PROPOSAL.search(path.read_text())
    if found is None:
        raise ValueError(f"{path} states no 'Proposed Δt_max: ... s' line: is its run finished?")
    return float(found.group(1))


def candidates(design: dict) -> dict[str, float]:
    """``{arm: Δt_max}`` of the design's time-aware arms, read from their composed configs."""
    found = {}
    for arm, config in design["arms"].items():
        cfg = compose_config(
            [f"env={design['env']}", *design["overrides"], f"model={config}",
             config_dir_override(STUDY_CONFIG)]
        )  # fmt: skip
        if cfg.model.time_aware:
            found[str(arm)] = float(cfg.env.dt_max)
    return found


def compare(
    design: dict, rows: list[dict], proposals: dict[str, list[float]]
) -> tuple[list[dict], dict[str, dict], str, str]:
    """The candidates' table (best first), each proposer's summary, the best candidate, the
    chosen proposer.

    Raises:
        ValueError: if a candidate has no claim in the design or a proposer has no proposal.
    """
    dt_maxes = candidates(design)
    cfg = compose_config([f"env={design['env']}", *design["overrides"]])
    judged = verdict(
        rows, train_dt=float(cfg.env.default_dt), margin=float(design["margin"]),
        family=family(design),
    )  # fmt: skip
    means = scores(rows, list(design["training_seeds"]))
    table = []
    for arm, dt_max in dt_maxes.items():
        claims = [c for c in judged.claims if c.candidate == arm]
        if not claims:
            raise ValueError(f"the design states no claim of the candidate {arm!r}")
        table.append(
            dict(
                arm=arm,
                dt_max=dt_max,
                shown=sum(c.shown for c in claims),
                claims=len(claims),
                score=statistics.fmean(means[arm].values()),
            )
        )
    table.sort(key=lambda r: (-r["shown"], -r["score"]))
    best = table[0]
    summary = {}
    for proposer in ("probe", "bandit"):
        found = proposals.get(proposer) or []
        if not found:
            raise ValueError(f"no proposal of the {proposer}: pass its folders")
        median = statistics.median(found)
        summary[proposer] = dict(
            proposals=found, median=median, octaves=abs(math.log2(median / best["dt_max"]))
        )
    chosen = min(("probe", "bandit"), key=lambda p: summary[p]["octaves"])  # the probe on a tie
    return table, summary, best["arm"], chosen


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--design", type=Path, required=True)
    parser.add_argument("--sweep", type=Path, required=True, help="the candidates' merged sweep")
    parser.add_argument("--probes", nargs="+", required=True, help="dt_max.py --out folders")
    parser.add_argument(
        "--bandits", nargs="+", required=True, help="dt_max_bandit.py --out folders"
    )
    parser.add_argument("--out", type=Path, required=True, help="the comparison's markdown file")
    args = parser.parse_args(argv)
    design = load_design(args.design)
    proposals = {
        "probe": [read_proposal(f, "probe") for f in args.probes],
        "bandit": [read_proposal(f, "bandit") for f in args.bandits],
    }
    table, summary, best, chosen = compare(design, read_csv(args.sweep), proposals)
    lines = [
        f"# Δt_max: the {chosen} chosen",
        "",
        f"Command: `{command_line(__file__, argv)}`",
        "",
        f"Commit: `{current_commit()}`. Rule (stated in {args.design} before the runs): the best "
        "candidate has the most claims shown (a tie: the higher mean over the Δt of its "
        "seed-mean reward); the chosen proposer's median proposal lies fewer octaves from the "
        "best candidate's Δt_max (a tie: the probe). From: "
        f"{args.sweep}, {', '.join(map(str, args.probes + args.bandits))}.",
        "",
        "| candidate | Δt_max [s] | claims shown | mean reward |",
        "|---|---|---|---|",
        *(
            f"| {r['arm']} | {r['dt_max']:g} | {r['shown']} of {r['claims']} | {r['score']:.4f} |"
            for r in table
        ),
        "",
        f"Best candidate: {best}.",
        "",
        "| proposer | per seed [s] | median [s] | octaves from the best |",
        "|---|---|---|---|",
        *(
            f"| {p} | {', '.join(f'{v:g}' for v in s['proposals'])} | {s['median']:g} | "
            f"{s['octaves']:.2f} |"
            for p, s in summary.items()
        ),
        "",
        f"Chosen: the {chosen}.",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(chosen)
    return chosen


if __name__ == "__main__":
    main()
