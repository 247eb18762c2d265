"""The margin rule of every task (docs/results.md, "How a claim is judged"): δ is a fixed share
of what the baseline gains over random actions at its own Δt on the development set.

Each env config states its δ before a study runs; this module is the rule that gives it,
``studies/all-tasks/margins/study.sh`` makes the records it reads, and tests/test_results.py
checks every env config against them.
"""

from __future__ import annotations

from collections.abc import Sequence

from torchrl_tawm.dt import same_dt

#: the share of what a fixed-Δt baseline gains over random actions that a margin δ is
MARGIN_FRACTION = 0.02


def margin_by_rule(
    baseline_rows: Sequence[dict],
    random_rows: Sequence[dict],
    train_dt: float,
    metric: str = "time_avg_reward",
) -> tuple[float, float, float]:
    """The margin δ of every task's rule, and the two means it comes from.

    δ = :data:`MARGIN_FRACTION` × |baseline − random|, each the mean ``metric`` at the
    baseline's training Δt on the development set: the baseline's rows (role ``fixed-dt``)
    over the development training seeds, the random actions' over the same initial states
    (``reference_sweep.py --policy random``). Rounded to four decimals, as the env configs
    state it. Where no baseline of ours was trained on the development seeds (Meta-World's
    success), the baseline's rows are TD-MPC2's published ones at the study's budget.

    Examples:
        >>> base = [{"role": "fixed-dt", "dt": "0.05", "time_avg_reward": v} for v in (-0.3, -0.5)]
        >>> rand = [{"role": "reference", "dt": "0.05", "time_avg_reward": -6.4}]
        >>> margin_by_rule(base, rand, 0.05)
        (0.12, -0.4, -6.4)
        >>> margin_by_rule(base[:1], rand, 0.05)[0]
        0.122
    """

    def mean(rows: Sequence[dict], role: str) -> float:
        values = [
            float(r[metric])
            for r in rows
            if r["role"] == role and same_dt(float(r["dt"]), train_dt)
        ]
        if not values:
            raise ValueError(f"No {role} rows at the training Δt {train_dt:g} s.")
        return sum(values) / len(values)

    baseline, random = mean(baseline_rows, "fixed-dt"), mean(random_rows, "reference")
    margin = round(MARGIN_FRACTION * abs(baseline - random), 4)
    return margin, baseline, random
