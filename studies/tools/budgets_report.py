"""The verdicts of one study under its budgets, side by side: ``budgets.md`` and ``budgets.csv``.

    python studies/tools/budgets_report.py \\
        "equal steps=results/<study>/sweep.csv:tawm-euler" \\
        "equal time, equal updates=results/<study>/sweep.csv:tawm-euler-time-updates" \\
        "equal time, one update per step=results/<study>/sweep.csv:tawm-euler-time-matched" \\
        --out results/<study> [--env pendulum] [--design studies/<study>/design.yaml]

Budgets read from one merged sweep (``:MODEL`` each) are one family, judged once (with
``--design``, the design's claims alone, Holm over all of them); budgets from separate sweeps
are each a family of their own. The table puts each claim's outcome under the budgets next
to each other: at equal steps TAWM and TD-MPC2 make the same updates but TAWM
sees more simulated time; at equal simulated time with equal updates they see the same
time and make the same updates (TAWM more per step); at equal simulated time with one
update per step TAWM also makes fewer updates. A claim that holds under one budget and not
another says which of "more experience" and "more updates" it rests on.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))  # the recipe

from recipe.config import compose_config, env_margin  # noqa: E402
from recipe.study import command_line, current_commit  # noqa: E402

from torchrl_tawm import read_csv, verdict  # noqa: E402


def parse_budget(text: str) -> tuple[str, Path, str | None]:
    """``"label=path/to/sweep.csv[:model]"`` as ``(label, path, model)``.

    With ``:model`` the budget's candidate is that time-aware model of the sweep, judged
    against the sweep's fixed-Δt models (one merged sweep can hold every budget's arm).
    """
    label, sep, where = text.partition("=")
    path, colon, model = where.partition(":")
    if not sep or not label.strip() or not path.strip() or (colon and not model.strip()):
        raise argparse.ArgumentTypeError(f"a budget is LABEL=SWEEP.csv[:MODEL], got {text!r}")
    return label.strip(), Path(path.strip()), model.strip() or None


def judge(budgets, train_dt: float, margin: float, family=None, specialists=None):
    """Each budget's claims, in the given order, and the family's summary.

    Budgets from one sweep, each its time-aware model (``:MODEL``), are one family: the
    sweep is judged once (with ``family``, the design's claims alone; Holm over all of
    them), and each budget shows its model's claims. Budgets from separate sweeps are each
    judged on their own. Returns ``[(label, claims)]`` and the summary line(s).
    """
    labels = [budget[0] for budget in budgets]
    if len(set(labels)) != len(labels):
        raise ValueError(f"each budget needs its own label, got {labels}.")
    models = [budget[2] if len(budget) > 2 else None for budget in budgets]
    paths = {Path(budget[1]) for budget in budgets}
    cache: dict[Path, list[dict]] = {}
    for budget, model in zip(budgets, models, strict=True):
        path = Path(budget[1])
        rows = cache.setdefault(path, read_csv(path))
        found = {r["model"] for r in rows if r["role"] == "time-aware"}
        if model is not None and model not in found:
            raise ValueError(f"{path} holds no time-aware {model!r}: it has {sorted(found)}.")
    options = dict(train_dt=train_dt, margin=margin, specialists=specialists)
    if len(paths) == 1 and all(models):
        (path,) = paths
        keep = set(models)
        rows = [r for r in cache[path] if r["role"] != "time-aware" or r["model"] in keep]
        stated = None if family is None else [c for c in family if c[0] in keep]
        result = verdict(rows, family=stated, **options)
        judged = [
            (label, [c for c in result.claims if c.candidate == model])
            for label, model in zip(labels, models, strict=True)
        ]
        return judged, [f"one family over the budgets: {result.summary}"]
    judged, said = [], []
    for (label, path, *_), model in zip(budgets, models, strict=True):
        rows = cache[Path(path)]
        if model is not None:
            rows = [r for r in rows if r["role"] != "time-aware" or r["model"] == model]
        stated = family
        if family is not None and model is not None:
            stated = [claim for claim in family if claim[0] == model]
        result = verdict(rows, family=stated, **options)
        judged.append((label, result.claims))
        said.append(f"{label} (a family of its own): {result.summary}")
    return judged, said


def side_by_side(judged) -> tuple[list[str], list[dict]]:
    """The markdown table and the CSV rows: one per claim, a column per budget."""
    # each budget its own candidate (one arm per budget): its claims align by baseline and Δt
    one_each = all(len({c.candidate for c in claims}) == 1 for _, claims in judged)
    keys: list[tuple[str, str, float]] = []
    cells: dict[tuple[str, tuple[str, str, float]], object] = {}
    for label, claims in judged:
        for claim in claims:
            key = ("" if one_each else claim.candidate, claim.baseline, claim.dt)
            if key not in keys:
                keys.append(key)
            cells[(label, key)] = claim
    labels = [label for label, _ in judged]
    if one_each:
        names = {label: claims[0].candidate for label, claims in judged if claims}
        labels_shown = [f"{label} ({names.get(label, 'no claim')})" for label in labels]
    else:
        labels_shown = labels
    lines = [
        "| Δt (s) | candidate | baseline | " + " | ".join(labels_shown) + " |",
        "|---|---|---|" + "---|" * len(labels),
    ]
    rows = []
    for key in keys:
        candidate, baseline, dt = key
        candidate = candidate or "each budget's"
        shown = []
        for label in labels:
            claim = cells.get((label, key))
            if claim is None:
                shown.append("not in this budget's claims")
                rows.append(dict(budget=label, candidate=candidate, baseline=baseline, dt=dt))
                continue
            if claim.difference is None or claim.low is None:
                shown.append(claim.outcome)
            else:
                shown.append(
                    f"{claim.difference:+.3f} [{claim.low:+.3f}, {claim.high:+.3f}] {claim.outcome}"
                )
            rows.append(
                dict(
                    budget=label, candidate=claim.candidate, baseline=baseline, dt=dt,
                    difference=claim.difference, low=claim.low, high=claim.high,
                    p_adjusted=claim.p_adjusted, outcome=claim.outcome,
                )
            )  # fmt: skip
        lines.append(f"| {dt:g} | {candidate} | {baseline} | " + " | ".join(shown) + " |")
    return lines, rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("budgets", nargs="+", type=parse_budget, metavar="LABEL=SWEEP.csv[:MODEL]")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--env", default="pendulum", help="the env config of the task")
    parser.add_argument("--overrides", nargs="*", default=[], metavar="KEY=VALUE")
    parser.add_argument("--design", default=None, help="the study's design.yaml: its claims alone")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    cfg = compose_config([f"env={args.env}", *args.overrides])
    family = specialists = None
    margin = env_margin(cfg.env)
    if args.design is not None:
        from design import family as design_family
        from design import load_design
        from design import specialists as design_specialists

        design = load_design(args.design)
        family, specialists = design_family(design), design_specialists(design) or None
        margin = float(design["margin"])  # the margin it was stated with (design.py)
    judged, said = judge(args.budgets, float(cfg.env.default_dt), margin, family, specialists)
    lines, rows = side_by_side(judged)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "budgets.csv").open("w", newline="") as file:
        fields = ["budget", "candidate", "baseline", "dt", "difference", "low", "high"]
        writer = csv.DictWriter(file, fieldnames=[*fields, "p_adjusted", "outcome"])
        writer.writeheader()
        writer.writerows(rows)
    text = [
        "# The claims under each budget",
        "",
        f"Command: `{command_line(__file__, argv)}`. Commit: `{current_commit()}`. "
        f"Wall time: {time.perf_counter() - started:.0f} s.",
        "",
        "Each claim's difference (TAWM minus the baseline), its 95 % interval and its outcome "
        "(budgets of one sweep: one family, Holm over all of them; of separate sweeps: each its "
        "own family" + (f"; the claims of {args.design}" if args.design else "") + "):",
        "",
        *lines,
        "",
        *(f"- {line}" for line in said),
        "",
    ]
    (args.out / "budgets.md").write_text("\n".join(text))
    print(f"wrote {args.out}/budgets.md and budgets.csv")


if __name__ == "__main__":
    main()
