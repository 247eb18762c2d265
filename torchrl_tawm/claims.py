"""The paper's claims as typed data, judged with the trained model as the unit.

A sweep's rows (:mod:`torchrl_tawm.records`) say what each model is in their ``role``
column: ``time-aware`` models are the candidates, ``fixed-dt`` models the baselines they
are compared with, and ``reference`` models (zero action, an oracle trained at another Δt)
are reported beside the comparison, never one of its sides. :func:`verdict` makes one
:class:`Claim` per candidate, baseline and evaluation Δt:

- **The unit is the trained model.** Every model meets the same initial states (episode
  ``i`` of a Δt is seeded alike for every model and training seed), so the difference is
  paired per episode; each training seed's mean paired difference is one observation,
  and the interval is the Student-t interval over seeds. With a single training seed the
  episodes are the unit and the claim speaks for that one model only (``unit="episode"``).
- **Above the training Δt** the claim is that the candidate is *clearly above*: the test
  of ``difference > 0``. **At and below it**, that it is *not below* within the margin
  ``δ``: the test of ``difference > −δ``, δ a practical-equivalence margin stated
  before the study (each env config's ``margin``).
- **Rates have their own interval.** A success rate (``interval="rate"``, values 0 or 1)
  gives ties on every seed (all ten episodes succeed for both models) where the t
  interval has zero width. There each seed's difference is taken Agresti–Caffo's way
  (one success and one failure added to each model's episodes, so its sampling
  variance is never zero), and the interval over seeds is Student t whose variance is
  the larger of the seeds' spread and their mean sampling variance: the equal-weight
  form of the modified Knapp–Hartung random-effects interval. It is never narrower
  than what the episodes alone allow.
- **One family.** Each claim's one-sided p-value is adjusted by Holm's step-down method
  over every claim the verdict makes (``correction="holm"``), and a claim is shown when
  its adjusted p-value is below ``(1 − level) / 2``; without correction that is the
  lower end of its ``level`` interval lying above the threshold.
- **Fewer decisions.** A family may also state that a candidate choosing how long each
  decision lasts makes *fewer decisions* than the baseline at a Δt (regime
  ``"decisions"``, :mod:`torchrl_tawm.family`), judged in the same family.
- **Nothing vanishes.** A candidate, baseline and Δt where one of the two has no rows is
  a claim *not made*, which counts as not shown; baselines whose rows are identical at a
  Δt (TD-MPC2's ``repeat`` and ``adjusted`` at and below its training Δt, the same policy
  on the same episodes) make one claim, named ``a = b``.

The statistics themselves (the pooling over seeds, the t and rate intervals, Holm) are
:mod:`torchrl_tawm.stats`', the same as the tables' of :mod:`torchrl_tawm.report`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from torchrl_tawm.dt import same_dt
from torchrl_tawm.family import (
    FEWER_DECISIONS,
    Entry,
    decisions_per_second,
    parse_family,
    select_stated,
)
from torchrl_tawm.records import roles_of, seed_means
from torchrl_tawm.records import rows_of as _rows
from torchrl_tawm.stats import holm, rate_test, seed_observations, t_test

__all__ = ["Claim", "Verdict", "verdict"]

#: the regimes of a claim: above the training Δt, at it, below it
REGIMES = ("above", "train", "below")
#: how the claims table marks the Δt of a claim at the baseline's training Δt or a specialist's
_TABLE_LABEL = {"train": " (train)", "specialist": " (specialist)", "decisions": " (decisions/s)"}
#: the outcomes of a claim
OUTCOMES = ("shown", "not shown", "not made")
#: the family-wise corrections :func:`verdict` knows
CORRECTIONS = ("holm", "none")
#: the intervals :func:`verdict` knows: Student t over seeds, and the one for 0/1 outcomes
INTERVALS = ("t", "rate")


@dataclass(frozen=True)
class Claim:
    """One comparison of a candidate with a baseline at one evaluation Δt.

    Attributes:
        candidate (str): the time-aware model.
        baseline (str): the fixed-Δt model, or ``"a = b"`` for baselines whose rows are
            identical at this Δt.
        dt (float): the evaluation Δt, in seconds.
        regime (str): ``"above"``, ``"train"`` or ``"below"`` the training Δt;
            ``"specialist"`` against a specialist at its own Δt; ``"decisions"`` for a
            claim of fewer decisions.
        threshold (float): what the difference must exceed: ``0`` above the training
            Δt and for fewer decisions, ``−margin`` at and below it.
        difference (float or None): the mean paired difference, candidate minus
            baseline (the mean of the seeds' means with ``unit="seed"``); for fewer
            decisions, the decisions per second the candidate saves (baseline minus
            candidate).
        candidate_mean, baseline_mean (float or None): each model's mean at ``dt``
            (over the same observations): of the metric, or of the decisions per second.
        low, high (float or None): the interval of ``difference`` at the verdict's level.
        n (int): the observations: training seeds, or episodes with ``unit="episode"``.
        unit (str): ``"seed"`` or ``"episode"``.
        p_value (float or None): the one-sided p-value of ``difference > threshold``.
        p_adjusted (float or None): ``p_value`` after the family's correction.
        outcome (str): ``"shown"``, ``"not shown"`` or ``"not made"``.
        per_seed (tuple of (int, float)): each training seed's mean paired difference.
        reason (str): why a claim was not made; empty otherwise.
    """

    candidate: str
    baseline: str
    dt: float
    regime: str
    threshold: float
    difference: float | None
    low: float | None
    high: float | None
    n: int
    unit: str
    p_value: float | None
    p_adjusted: float | None
    outcome: str
    per_seed: tuple[tuple[int, float], ...] = ()
    candidate_mean: float | None = None
    baseline_mean: float | None = None
    reason: str = ""

    @property
    def shown(self) -> bool:
        """Whether the claim was made and shown."""
        return self.outcome == "shown"

    @property
    def word(self) -> str:
        """What the claim found, in words.

        ``clearly above`` / ``NOT clearly above`` above the training Δt; ``not below``
        (``not below, above`` when the interval lies above zero), ``BELOW`` (the whole
        interval lies below the threshold) or ``NOT shown not below`` at and below it;
        ``fewer decisions`` / ``NOT fewer decisions``; ``not made`` for a claim that
        could not be made.
        """
        if self.outcome == "not made":
            return "not made"
        if self.regime == "decisions":
            return "fewer decisions" if self.shown else "NOT fewer decisions"
        if self.regime == "above":
            return "clearly above" if self.shown else "NOT clearly above"
        if self.shown:
            return "not below, above" if self.low is not None and self.low > 0 else "not below"
        if self.high is not None and self.high < self.threshold:
            return "BELOW"
        return "NOT shown not below"

    def line(self) -> str:
        """The claim in one line, e.g. for a report's bullet list."""
        label = {
            "train": " (training)",
            "specialist": " (the specialist's)",
            "decisions": ", decisions/s saved",
        }.get(self.regime, "")
        where = f"Δt={self.dt:g}{label}"
        if self.outcome == "not made":
            return f"{where}: {self.candidate} vs {self.baseline}: not made ({self.reason})"
        test = "> 0" if self.regime in ("above", "decisions") else f"> −{-self.threshold:g}"
        p = "" if self.p_adjusted is None else f", p={self.p_adjusted:.3g}"
        interval = "" if self.low is None else f" [{self.low:+.3f}, {self.high:+.3f}]"
        return (
            f"{where}: {self.candidate} {self.candidate_mean:.3f} vs {self.baseline} "
            f"{self.baseline_mean:.3f}; difference {self.difference:+.3f}{interval} "
            f"(n={self.n} {self.unit}{'s' if self.n != 1 else ''}, test {test}{p}): {self.word}"
        )


@dataclass
class Verdict:
    """What :func:`verdict` found: its claims and how they were judged.

    Attributes:
        claims (list of Claim): above the training Δt, at it, then below it, per
            candidate.
        margin (float): the margin δ of the claims at and below the training Δt.
        level (float): the confidence level of the intervals.
        correction (str): ``"holm"`` or ``"none"``.
        interval (str): ``"t"`` or ``"rate"`` (:func:`verdict`).
        unit (str): ``"seed"``, ``"episode"``, or ``"mixed"`` if claims differ.
        references (list of str): the models reported beside the comparison.
        reason (str): why no claim was made at all; empty otherwise.
        outside (list of str): with a stated ``family``, the comparisons the rows allow
            that it does not state: not judged, named in the summary.

    Examples:
        >>> from torchrl_tawm import verdict
        >>> rows = [
        ...     {"model": m, "role": r, "seed": s, "dt": 0.2, "episode": e,
        ...      "time_avg_reward": base + 0.1 * s + 0.01 * e + (0.02 * s if m == "tawm" else 0)}
        ...     for m, r, base in (("tawm", "time-aware", -0.8), ("base", "fixed-dt", -1.6))
        ...     for s in range(3) for e in range(3)
        ... ]
        >>> result = verdict(rows, train_dt=0.1)
        >>> result.shown, result.summary
        (True, 'every claim shown (1 claim; unit: training seed, n=3; 95% intervals, Holm over 1 claim)')
        >>> claim = result.claims[0]
        >>> claim.word, claim.n, claim.unit, round(claim.difference, 3)
        ('clearly above', 3, 'seed', 0.82)
    """

    claims: list[Claim]
    margin: float = 0.0
    level: float = 0.95
    correction: str = "holm"
    references: list[str] = field(default_factory=list)
    interval: str = "t"
    reason: str = ""
    outside: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[Claim]:
        """The claims not shown, those not made included."""
        return [claim for claim in self.claims if not claim.shown]

    @property
    def shown(self) -> bool:
        """Whether there was at least one claim and every one was shown."""
        return bool(self.claims) and not self.failed

    @property
    def unit(self) -> str:
        units = {claim.unit for claim in self.claims if claim.outcome != "not made"}
        return units.pop() if len(units) == 1 else ("mixed" if units else "")

    @property
    def summary(self) -> str:
        """``every claim shown (…)``, ``K of N claims not shown (…)``, or ``no claim made: …``."""
        if not self.claims:
            return f"no claim made: {self.reason}"
        n = len(self.claims)
        made = [c for c in self.claims if c.outcome != "not made"]
        units = {c.unit for c in made}
        ns = sorted({c.n for c in made})
        if units == {"seed"}:
            unit = (
                f"unit: training seed, n={ns[0]}"
                if len(ns) == 1
                else (f"unit: training seed, n={ns[0]}–{ns[-1]}")
            )
        elif units == {"episode"}:
            unit = "unit: episode (one trained model per method: speaks for those models only)"
        else:
            unit = "units: mixed"
        how = f"{self.level:.0%} {'rate ' if self.interval == 'rate' else ''}intervals"
        if self.correction == "holm":
            how += f", Holm over {len(made)} claim{'s' if len(made) != 1 else ''}"
        if self.margin:
            how += f", margin {self.margin:g}"
        if self.outside:
            how += f"; {len(self.outside)} comparisons outside the stated family not judged"
        context = f"{n} claim{'s' if n != 1 else ''}; {unit}; {how}"
        failed = self.failed
        if not failed:
            return f"every claim shown ({context})"
        not_made = sum(c.outcome == "not made" for c in failed)
        extra = f", {not_made} not made" if not_made else ""
        return f"{len(failed)} of {n} claims not shown{extra} ({context})"

    def lines(self) -> list[str]:
        """Each claim's line, then the summary."""
        return [claim.line() for claim in self.claims] + [self.summary]

    def markdown(self) -> str:
        """The claims and the summary as a bullet list."""
        return "".join(f"- {line}\n" for line in self.lines())

    def table(self) -> str:
        """The claims as a markdown table (one row each, with each training seed's mean
        difference where the seeds are the unit), then the summary; the summary alone when
        there is no claim."""
        if not self.claims:
            return f"{self.summary}\n"
        lines = [
            "| Δt [s] | candidate | baseline | difference | interval | n | p (adj.) | outcome "
            "| per seed |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for c in self.claims:
            if c.outcome == "not made":
                lines.append(f"| {c.dt:g} | {c.candidate} | {c.baseline} | | | | | not made | |")
                continue
            interval = "" if c.low is None else f"[{c.low:+.3f}, {c.high:+.3f}]"
            p = "" if c.p_adjusted is None else f"{c.p_adjusted:.3g}"
            seeds = " ".join(f"{d:+.3f}" for _, d in c.per_seed) if c.unit == "seed" else ""
            lines.append(
                f"| {c.dt:g}{_TABLE_LABEL.get(c.regime, '')} | {c.candidate} | "
                f"{c.baseline} | {c.difference:+.3f} | {interval} | {c.n} {c.unit}s | {p} | "
                f"{c.word} | {seeds} |"
            )
        return "\n".join(lines) + f"\n\n{self.summary}\n"


def _regime(dt: float, train_dt: float) -> str:
    if same_dt(dt, train_dt):
        return "train"
    return "above" if dt > train_dt else "below"


def verdict(
    records: Iterable[Any],
    *,
    train_dt: float,
    margin: float = 0.0,
    level: float = 0.95,
    correction: str = "holm",
    metric: str = "time_avg_reward",
    interval: str = "t",
    family: Iterable[tuple[str, str, float] | tuple[str, str, float, str]] | None = None,
    specialists: Mapping[str, float] | None = None,
) -> Verdict:
    """The paper's claims on a sweep's rows, with the trained model as the unit.

    Args:
        records: the sweep's rows (or records), each with a ``role``.

    Keyword Args:
        train_dt (float): the baselines' training Δt, in seconds.
        margin (float, optional): the practical-equivalence margin δ ≥ 0 of the claims
            at and below the training Δt (*not below* means ``difference > −δ``), in
            the metric's units. Defaults to ``0``: with no margin, *not below* is shown
            only when the interval lies above zero; state the task's.
        level (float, optional): the confidence level of the intervals; a claim's
            one-sided test is at ``(1 − level) / 2``. Defaults to ``0.95``.
        correction (str, optional): ``"holm"`` (Holm's method over every claim made)
            or ``"none"``. Defaults to ``"holm"``.
        metric (str, optional): the column compared. Defaults to ``"time_avg_reward"``.
        interval (str, optional): ``"t"`` (Student t over the seeds' mean paired
            differences) or ``"rate"`` (for a metric whose values are 0 or 1, such as
            ``"success"``: Agresti–Caffo per seed, the modified Knapp–Hartung interval
            over seeds; the module's docstring says why). Defaults to ``"t"``.
        family (iterable of (candidate, baseline, Δt), optional): the claims a study's
            design stated before it ran, its one family. Only those are judged, Holm over
            them; a stated claim the rows cannot make is *not made* (it counts as not
            shown), and a comparison the rows allow but the family does not state is not
            judged (:attr:`Verdict.outside` names it). A baseline named in the family
            matches a claim of the identical variants it belongs to. An entry
            ``(candidate, baseline, Δt, "fewer-decisions")`` states that the candidate makes
            fewer decisions per second than the baseline there (the module's docstring),
            judged with the t interval whatever ``interval`` is. Defaults to ``None``:
            every comparison the rows allow.
        specialists (mapping of str to float, optional): reference models (role
            ``reference``) each trained at one Δt, by name: TD-MPC2 trained at an evaluation
            Δt. Each adds, per candidate, the claim that the one time-aware model is *not
            below* the specialist at the specialist's own Δt (within ``margin``; regime
            ``"specialist"``), in the same family. Defaults to none.

    Returns:
        A :class:`Verdict`.

    Raises:
        ValueError: if ``train_dt`` is not a positive number of seconds, ``margin``
            is negative, ``level`` is not in (0, 1), ``correction`` or ``interval`` is
            unknown, a row has no valid role, or ``interval="rate"`` meets a value
            other than 0 or 1.

    Examples:
        >>> from torchrl_tawm.claims import verdict
        >>> rows = [
        ...     {"model": m, "role": r, "seed": 0, "dt": dt, "episode": e,
        ...      "time_avg_reward": -1.0 + bonus * dt + 0.01 * e * (1 + bonus)}
        ...     for m, r, bonus in (("tawm", "time-aware", 2.0), ("base", "fixed-dt", 0.0))
        ...     for dt in (0.1, 0.2) for e in range(4)
        ... ]
        >>> result = verdict(rows, train_dt=0.1, margin=0.05)
        >>> [(c.dt, c.regime, c.unit, c.word) for c in result.claims]
        [(0.2, 'above', 'episode', 'clearly above'), (0.1, 'train', 'episode', 'not below, above')]
        >>> verdict([r for r in rows if r["model"] == "tawm"], train_dt=0.1).summary
        "no claim made: no fixed-dt model (a baseline) among the models {'tawm': 'time-aware'}"
    """
    if isinstance(train_dt, bool) or not isinstance(train_dt, (int, float)) or not train_dt > 0:
        raise ValueError(f"train_dt must be a positive number of seconds, got {train_dt!r}.")
    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not margin >= 0:
        raise ValueError(
            f"margin must be a number >= 0 (the practical-equivalence margin, in the metric's "
            f"units), got {margin!r}."
        )
    if not 0 < level < 1:
        raise ValueError(f"level must lie in (0, 1), got {level!r}.")
    if correction not in CORRECTIONS:
        raise ValueError(f"correction must be one of {list(CORRECTIONS)}, got {correction!r}.")
    if interval not in INTERVALS:
        raise ValueError(f"interval must be one of {list(INTERVALS)}, got {interval!r}.")
    rows = _rows(records)
    roles = roles_of(rows)
    candidates = sorted(m for m, r in roles.items() if r == "time-aware")
    baselines = sorted(m for m, r in roles.items() if r == "fixed-dt")
    references = sorted(m for m, r in roles.items() if r == "reference")
    result = Verdict([], float(margin), level, correction, references, interval=interval)
    if not candidates:
        result.reason = f"no time-aware model (a candidate) among the models {roles}"
        return result
    if not baselines:
        result.reason = f"no fixed-dt model (a baseline) among the models {roles}"
        return result
    compared = set(candidates) | set(baselines)
    dts = sorted({float(r["dt"]) for r in rows if r["model"] in compared})
    dts = [dt for i, dt in enumerate(dts) if i == 0 or not same_dt(dt, dts[i - 1])]
    data = {(m, dt): seed_means(rows, m, dt, metric) for m in compared for dt in dts}
    if interval == "rate":
        odd = {v for d in data.values() for eps in d.values() for v in eps.values()} - {0.0, 1.0}
        if odd:
            raise ValueError(
                f"interval='rate' judges outcomes of 0 or 1, but {metric!r} has the values "
                f"{sorted(odd)[:5]}; use interval='t' for a continuous metric."
            )

    pending: list[dict] = []
    for candidate in candidates:
        for regime in REGIMES:
            for dt in dts:
                if _regime(dt, train_dt) != regime:
                    continue
                for group in _baseline_groups(baselines, dt, data):
                    pending.append(
                        _claim(candidate, group, dt, regime, data, margin, level, interval)
                    )
    if specialists:
        pending += _specialist_claims(
            rows, roles, candidates, dict(specialists), margin, level, interval, metric
        )
    if family is not None:
        family = parse_family(family)
        pending += _decision_claims(rows, family, level)
        pending, result.outside = _stated(pending, family, train_dt, margin)
    made = [c for c in pending if c["outcome"] != "not made"]
    if correction == "holm" and made:
        for c, p in zip(made, holm([c["p_value"] for c in made]), strict=True):
            c["p_adjusted"] = p
    else:
        for c in made:
            c["p_adjusted"] = c["p_value"]
    alpha = (1 - level) / 2
    for c in made:
        c["outcome"] = "shown" if c["p_adjusted"] < alpha else "not shown"
    result.claims = [Claim(**c) for c in pending]
    return result


def _specialist_claims(
    rows: list[dict],
    roles: Mapping[str, str],
    candidates: list[str],
    specialists: dict[str, float],
    margin: float,
    level: float,
    interval: str,
    metric: str,
) -> list[dict]:
    """Each candidate against each specialist at the specialist's own Δt (not below)."""
    claims = []
    for name, own_dt in specialists.items():
        if roles.get(name, "reference") != "reference":
            raise ValueError(
                f"specialists name reference models (TD-MPC2 trained at another Δt), but "
                f"{name!r} has the role {roles[name]!r}: give its rows the role 'reference'."
            )
        if isinstance(own_dt, bool) or not isinstance(own_dt, (int, float)) or not own_dt > 0:
            raise ValueError(
                f"specialist {name!r} needs its training Δt in seconds, got {own_dt!r}."
            )
        dts = sorted({float(r["dt"]) for r in rows if r["model"] == name})
        dt = next((d for d in dts if same_dt(d, float(own_dt))), float(own_dt))
        for candidate in candidates:
            data = {(m, dt): seed_means(rows, m, dt, metric) for m in (candidate, name)}
            claims.append(
                _claim(candidate, (name,), dt, "specialist", data, margin, level, interval)
            )
    return claims


def _decision_claims(rows: list[dict], family: list[Entry], level: float) -> list[dict]:
    """The family's fewer-decisions claims, each on the decisions per second the candidate
    saves against the one baseline it names, paired per episode."""
    # negated, so that _claim's candidate-minus-baseline is the rate saved
    rated = [{**r, "rate": -decisions_per_second(r)} for r in rows]
    claims = []
    for candidate, baseline, dt, kind in family:
        if kind != FEWER_DECISIONS:
            continue
        data = {(m, dt): seed_means(rated, m, dt, "rate") for m in (candidate, baseline)}
        claim = _claim(candidate, (baseline,), dt, "decisions", data, 0.0, level)
        for side in ("candidate_mean", "baseline_mean"):
            if claim.get(side) is not None:
                claim[side] = -claim[side]
        claims.append(claim)
    return claims


def _stated(
    pending: list[dict], family: list[Entry], train_dt: float, margin: float
) -> tuple[list[dict], list[str]]:
    """The pending claims the family states (in its order), the stated ones without rows as
    not made, and the comparisons outside it."""
    kept, outside, unmatched = select_stated(pending, family)
    for index, (candidate, baseline, dt, kind) in unmatched:
        regime = "decisions" if kind == FEWER_DECISIONS else _regime(dt, train_dt)
        missing = _unmade(candidate, baseline, dt, regime, margin)
        missing["reason"] = "stated in the design, but the rows hold no such comparison"
        kept.append((index, missing))
    return [claim for _, claim in sorted(kept, key=lambda item: item[0])], outside


def _unmade(candidate: str, baseline: str, dt: float, regime: str, margin: float) -> dict:
    """A claim's fields before it is judged: not made, its threshold by its regime."""
    return {
        "candidate": candidate,
        "baseline": baseline,
        "dt": dt,
        "regime": regime,
        "threshold": 0.0 if regime in ("above", "decisions") else -float(margin),
        "difference": None,
        "low": None,
        "high": None,
        "n": 0,
        "unit": "seed",
        "p_value": None,
        "p_adjusted": None,
        "outcome": "not made",
    }


def _baseline_groups(
    baselines: list[str], dt: float, data: dict[tuple[str, float], dict[int, dict[int, float]]]
) -> list[tuple[str, ...]]:
    """The baselines at ``dt``, those with identical rows (non-empty) in one group."""
    groups: list[tuple[str, ...]] = []
    for b in baselines:
        for i, group in enumerate(groups):
            if data[(b, dt)] and data[(b, dt)] == data[(group[0], dt)]:
                groups[i] = (*group, b)
                break
        else:
            groups.append((b,))
    return groups


def _claim(
    candidate: str,
    group: tuple[str, ...],
    dt: float,
    regime: str,
    data: dict[tuple[str, float], dict[int, dict[int, float]]],
    margin: float,
    level: float,
    interval: str = "t",
) -> dict:
    name = " = ".join(group)
    a, b = data[(candidate, dt)], data[(group[0], dt)]
    claim = _unmade(candidate, name, dt, regime, margin)
    threshold = claim["threshold"]
    missing = [m for m, d in ((candidate, a), (name, b)) if not d]
    if missing:
        claim["reason"] = f"no rows of {' or '.join(missing)} at this Δt"
        return claim
    common = {s: sorted(a[s].keys() & b[s].keys()) for s in sorted(a.keys() & b.keys())}
    common = {s: episodes for s, episodes in common.items() if episodes}
    if not common:
        claim["reason"] = "no training seed and episode in both"
        return claim
    on_a = {s: [a[s][e] for e in episodes] for s, episodes in common.items()}
    on_b = {s: [b[s][e] for e in episodes] for s, episodes in common.items()}
    differences = {s: [x - y for x, y in zip(on_a[s], on_b[s], strict=True)] for s in common}
    seed_differences, _ = seed_observations(differences, "seed")
    means_a, _ = seed_observations(on_a, "seed")
    means_b, _ = seed_observations(on_b, "seed")
    claim["per_seed"] = tuple(zip(common, seed_differences, strict=True))
    claim["candidate_mean"] = sum(means_a) / len(means_a)
    claim["baseline_mean"] = sum(means_b) / len(means_b)
    # two seeds or more: the seeds' mean differences; one: its episodes' differences
    values, claim["unit"] = seed_observations(differences)
    claim["n"] = len(values)
    if interval == "rate":
        outcomes = [(on_a[s], on_b[s]) for s in common]
        _, low, high, p = rate_test(outcomes, threshold, level)
        claim.update(
            difference=sum(seed_differences) / len(seed_differences),
            low=low,
            high=high,
            p_value=p,
            outcome="pending",
        )
        return claim
    if len(values) < 2:
        claim["difference"] = values[0]
        claim["reason"] = "one observation: no interval"
        claim["outcome"] = "not made"
        return claim
    mean, low, high, p = t_test(values, threshold, level)
    claim.update(difference=mean, low=low, high=high, p_value=p, outcome="pending")
    return claim
