"""The statistics of a Δt sweep, once: intervals, one-sided tests, pooling and Holm.

:mod:`torchrl_tawm.report` (the tables and the plot) and :mod:`torchrl_tawm.claims`
(the verdict) both compute with these functions; they know rows, this module knows
numbers only and imports nothing of the package.

- :func:`seed_observations` pools a quantity measured per (training seed, episode), a
  paired difference or a model's own metric, into the observations of the unit: each
  training seed's mean (``unit="seed"``), or every episode (``unit="episode"``).
- :func:`~torchrl_tawm.report.confidence_interval` is the Student-t interval of a mean
  (the tables' ``mean ± ci95``); :func:`t_test` adds the one-sided p-value of
  ``mean > threshold`` (a claim).
- :func:`rate_test` is the interval and test for paired 0/1 outcomes, where the t
  interval over seeds has zero width as soon as the seeds tie: Agresti–Caffo per seed,
  the modified Knapp–Hartung interval over seeds.
- :func:`~torchrl_tawm.claims.holm` adjusts a family of p-values (Holm's step-down method).
- across (task, Δt) cells: :func:`interquartile_mean` with its
  :func:`stratified_bootstrap_interval`, :func:`probability_of_improvement`, and per cell
  the :func:`tolerance_interval` of what a new seed would score (Agarwal et al. 2021).

The quantiles are scipy's (an extra), imported by the functions that need them:
importing this module needs the standard library alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple

__all__ = [
    "UNITS",
    "OneSidedTest",
    "seed_observations",
    "confidence_interval",
    "t_test",
    "rate_test",
    "holm",
    "interquartile_mean",
    "stratified_bootstrap_interval",
    "probability_of_improvement",
    "tolerance_interval",
]

#: How :func:`seed_observations` pools values measured per (training seed, episode):
#: ``"seed"`` (each seed's mean is one observation), ``"episode"`` (each episode is one),
#: or ``"auto"`` (seeds where there are two or more, else episodes).
UNITS = ("auto", "seed", "episode")


class OneSidedTest(NamedTuple):
    """An estimate, the ends of its two-sided interval at a level, and the one-sided
    p-value of ``estimate > threshold`` (what :func:`t_test` and :func:`rate_test`
    return; it unpacks as a tuple)."""

    #: the mean (or the difference of the rates)
    estimate: float
    #: the lower end of the interval
    low: float
    #: the upper end of the interval
    high: float
    #: the one-sided p-value of ``estimate > threshold``
    p_value: float


def _check_level(level: float) -> None:
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not 0 < level < 1:
        raise ValueError(f"level must lie in (0, 1) (e.g. 0.95), got {level!r}.")


def seed_observations(
    by_seed: Mapping[int, Sequence[float]], unit: str = "auto"
) -> tuple[list[float], str]:
    """The observations of ``by_seed`` (``{training seed: values of its episodes}``) and
    the unit they are, in the order of the seeds.

    With ``unit="seed"`` each training seed's mean over its episodes is one observation:
    the trained model is the unit, and the spread of the observations is that of the
    training runs. With ``unit="episode"`` every episode is one (it speaks for those
    trained models only). ``"auto"`` takes seeds when there are two or more.

    Args:
        by_seed (mapping of int to sequence of float): each training seed's values, one
            per episode (e.g. its paired differences).
        unit (str, optional): one of :data:`UNITS`. Defaults to ``"auto"``.

    Returns:
        The observations and their unit, ``"seed"`` or ``"episode"``.

    Raises:
        ValueError: if ``unit`` is not one of :data:`UNITS`, or a seed has no value.

    Examples:
        >>> from torchrl_tawm.stats import seed_observations
        >>> seed_observations({1: [0.5, 1.5], 0: [2.0, 4.0]})
        ([3.0, 1.0], 'seed')
        >>> seed_observations({0: [2.0, 4.0]})
        ([2.0, 4.0], 'episode')
        >>> seed_observations({1: [0.5, 1.5], 0: [2.0, 4.0]}, unit="episode")
        ([2.0, 4.0, 0.5, 1.5], 'episode')
    """
    if unit not in UNITS:
        raise ValueError(f"unit must be one of {list(UNITS)}, got {unit!r}.")
    empty = sorted(seed for seed, values in by_seed.items() if len(values) == 0)
    if empty:
        raise ValueError(
            f"seed_observations needs at least one value per training seed; seeds {empty} "
            "have none (leave a seed without episodes out of the mapping)."
        )
    if unit == "auto":
        unit = "seed" if len(by_seed) >= 2 else "episode"
    if unit == "seed":
        return [sum(v) / len(v) for _, v in sorted(by_seed.items())], unit
    return [x for _, v in sorted(by_seed.items()) for x in v], unit


def _mean_and_se(values: Sequence[float]) -> tuple[float, float]:
    """The mean and its standard error (sample standard deviation over ``sqrt(n)``), n ≥ 2."""
    n = len(values)
    mean = sum(values) / n
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    return mean, math.sqrt(var / n)


def confidence_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float, int]:
    """The mean, the half-width of its Student-t confidence interval, and n.

    The half-width is ``t_{(1+level)/2, n-1} · s / sqrt(n)`` with ``s`` the sample
    standard deviation; it is ``nan`` for ``n < 2``.

    Args:
        values (sequence of float): the observations (see :func:`seed_observations`).
        level (float, optional): the confidence level. Defaults to ``0.95``.

    Raises:
        ValueError: if ``values`` is empty or ``level`` is not in (0, 1).

    Examples:
        >>> from torchrl_tawm.report import confidence_interval
        >>> mean, half, n = confidence_interval([1.0, 2.0, 3.0])
        >>> mean, round(half, 3), n
        (2.0, 2.484, 3)
    """
    from scipy import stats

    _check_level(level)
    n = len(values)
    if n == 0:
        raise ValueError("confidence_interval needs at least one value.")
    if n < 2:
        return sum(values) / n, math.nan, n
    mean, se = _mean_and_se(values)
    return mean, float(stats.t.ppf((1 + level) / 2, n - 1)) * se, n


def t_test(values: Sequence[float], threshold: float = 0.0, level: float = 0.95) -> OneSidedTest:
    """The mean of ``values``, its Student-t interval at ``level`` and the one-sided
    p-value of ``mean > threshold`` (``n − 1`` degrees of freedom).

    The interval is :func:`~torchrl_tawm.report.confidence_interval`'s. Where every value is the same the
    standard error is zero: the p-value is then ``0`` if the mean exceeds the threshold,
    else ``1``.

    Args:
        values (sequence of float): two or more observations.
        threshold (float, optional): what the mean must exceed. Defaults to ``0``.
        level (float, optional): the interval's confidence level. Defaults to ``0.95``.

    Returns:
        A :class:`OneSidedTest`.

    Raises:
        ValueError: if there are fewer than two values or ``level`` is not in (0, 1).

    Examples:
        >>> from torchrl_tawm.stats import t_test
        >>> test = t_test([1.0, 2.0, 3.0], threshold=0.0)
        >>> test.estimate, round(test.low, 3), round(test.high, 3), round(test.p_value, 4)
        (2.0, -0.484, 4.484, 0.0371)
        >>> t_test([1.0, 2.0, 3.0], threshold=-1.0).p_value < test.p_value
        True
    """
    from scipy import stats

    _check_level(level)
    n = len(values)
    if n < 2:
        raise ValueError(
            f"t_test needs two or more values (its interval has n − 1 degrees of freedom), got {n}."
        )
    mean, se = _mean_and_se(values)
    half = float(stats.t.ppf((1 + level) / 2, n - 1)) * se
    if se == 0:
        p = 0.0 if mean > threshold else 1.0
    else:
        p = float(stats.t.sf((mean - threshold) / se, n - 1))
    return OneSidedTest(mean, mean - half, mean + half, p)


def rate_test(
    outcomes: Sequence[tuple[Sequence[float], Sequence[float]]],
    threshold: float = 0.0,
    level: float = 0.95,
) -> OneSidedTest:
    """The difference of two success rates on paired 0/1 outcomes, its interval and the
    one-sided p-value of ``difference > threshold``.

    ``outcomes`` holds one ``(a's, b's)`` pair of equally long lists per training seed.
    Each seed's difference and sampling variance are Agresti–Caffo's: one success and one
    failure are added to each side's ``m`` episodes, ``p = (wins + 1) / (m + 2)``, the
    difference ``p_a − p_b`` and its variance ``(p_a(1 − p_a) + p_b(1 − p_b)) / (m + 2)``,
    never zero. Over ``k ≥ 2`` seeds the estimate is the mean of the seeds' differences
    and its variance the larger of their spread (sample variance) and their mean sampling
    variance, over ``k``, with Student t's quantile at ``k − 1`` degrees of freedom: the
    equal-weight form of the modified Knapp–Hartung random-effects interval, never
    narrower than the episodes alone allow. One seed is judged on its episodes (normal
    quantile).

    Args:
        outcomes (sequence of pairs of sequences of float): per seed, the 0/1 outcomes
            of ``a`` and of ``b`` on the same episodes.
        threshold (float, optional): what the difference must exceed. Defaults to ``0``.
        level (float, optional): the interval's confidence level. Defaults to ``0.95``.

    Returns:
        A :class:`OneSidedTest` whose ``estimate`` is the mean Agresti–Caffo difference
        (pulled towards 0 from the raw difference of the rates).

    Raises:
        ValueError: if there is no seed, a seed's two lists are empty or differ in
            length, an outcome is not 0 or 1, or ``level`` is not in (0, 1).

    Examples:
        Three seeds on which ``a`` succeeds in 10 of 10 episodes and ``b`` in 0 of 10:
        the seeds agree exactly, and the episodes' sampling variance sets the width.

        >>> from torchrl_tawm.stats import rate_test
        >>> test = rate_test([([1.0] * 10, [0.0] * 10)] * 3)
        >>> round(test.estimate, 3), round(test.low, 3), round(test.p_value, 3)
        (0.833, 0.553, 0.003)

        With 30 episodes per seed the same rates are better known (these two p-values
        are docs/decisions.md's, on how many episodes a Meta-World claim needs):

        >>> round(rate_test([([1.0] * 30, [0.0] * 30)] * 3).p_value, 4)
        0.0004
    """
    from scipy import stats

    _check_level(level)
    if not outcomes:
        raise ValueError("rate_test needs the outcomes of at least one training seed.")
    centres, variances = [], []
    for seed, (a, b) in enumerate(outcomes):
        if len(a) != len(b) or not a:
            raise ValueError(
                f"rate_test pairs the outcomes of each seed episode by episode: seed {seed} "
                f"has {len(a)} and {len(b)} of them; pass the same (non-empty) episodes of both."
            )
        odd = sorted({float(v) for v in (*a, *b)} - {0.0, 1.0})
        if odd:
            raise ValueError(
                f"rate_test judges outcomes of 0 or 1, but seed {seed} has {odd[:5]}; use "
                "t_test for a continuous metric."
            )
        m = len(a)
        pa, pb = (sum(a) + 1) / (m + 2), (sum(b) + 1) / (m + 2)
        centres.append(pa - pb)
        variances.append((pa * (1 - pa) + pb * (1 - pb)) / (m + 2))
    k = len(centres)
    centre = sum(centres) / k
    within = sum(variances) / k
    if k >= 2:
        spread = sum((c - centre) ** 2 for c in centres) / (k - 1)
        se, dist = math.sqrt(max(spread, within) / k), stats.t(k - 1)
    else:
        se, dist = math.sqrt(within), stats.norm
    half = float(dist.ppf((1 + level) / 2)) * se
    return OneSidedTest(
        centre, centre - half, centre + half, float(dist.sf((centre - threshold) / se))
    )


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjustment of ``p_values`` (family-wise error control).

    The ``i``-th smallest of ``m`` p-values is multiplied by ``m − i + 1``, capped at
    ``1``, and never smaller than the adjusted p-value before it; a hypothesis is
    rejected at ``α`` when its adjusted p-value is below ``α``.

    Examples:
        >>> from torchrl_tawm.claims import holm
        >>> [round(p, 3) for p in holm([0.01, 0.04, 0.03])]
        [0.03, 0.06, 0.06]
    """
    m = len(p_values)
    order = sorted(range(m), key=lambda i: p_values[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted


# Aggregates across (task, Δt) cells, as Agarwal et al. (2021, the rliable library) report them:
# numpy and scipy, checked against rliable in tests/test_stats.py.


def _scores(scores: Sequence[Sequence[float]], name: str):
    import numpy as np

    array = np.asarray(scores, dtype=float)
    if array.ndim != 2 or array.size == 0:
        raise ValueError(
            f"{name} must be a [runs, cells] array of scores (one row per training seed, one "
            f"column per (task, Δt) cell), got shape {array.shape}."
        )
    if not np.isfinite(array).all():
        raise ValueError(f"{name} holds NaN or infinite scores: drop or fix those cells first.")
    return array


def interquartile_mean(scores: Sequence[Sequence[float]]) -> float:
    """The interquartile mean of all ``[runs, cells]`` scores: the mean of the middle 50 %.

    Examples:
        >>> from torchrl_tawm.stats import interquartile_mean
        >>> interquartile_mean([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0], [6.0, 100.0]])
        3.5
    """
    from scipy import stats

    return float(stats.trim_mean(_scores(scores, "scores"), 0.25, axis=None))


def stratified_bootstrap_interval(
    scores: Sequence[Sequence[float]],
    statistic: Callable = interquartile_mean,
    *,
    reps: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """``statistic`` of ``[runs, cells]`` scores and its stratified-bootstrap percentile interval.

    Each replicate draws, for every cell (the stratum) independently, as many runs as it
    has, with replacement, and evaluates ``statistic`` on the redrawn array; the interval
    is the replicates' ``(1 ± level) / 2`` quantiles. Returns ``(estimate, low, high)``.

    Examples:
        >>> from torchrl_tawm.stats import stratified_bootstrap_interval
        >>> estimate, low, high = stratified_bootstrap_interval([[0.1, 1.0], [0.3, 1.2], [0.2, 0.9]])
        >>> round(estimate, 3), low <= estimate <= high
        (0.6, True)
    """
    import numpy as np

    _check_level(level)
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 1:
        raise ValueError(f"reps must be a positive integer, got {reps!r}.")
    array = _scores(scores, "scores")
    runs, cells = array.shape
    generator = np.random.default_rng(seed)
    columns = np.arange(cells)
    replicates = np.empty(reps)
    for rep in range(reps):
        rows = generator.integers(0, runs, size=(runs, cells))
        replicates[rep] = statistic(array[rows, columns])
    low, high = np.quantile(replicates, [(1 - level) / 2, (1 + level) / 2])
    return float(statistic(array)), float(low), float(high)


def probability_of_improvement(
    scores_x: Sequence[Sequence[float]], scores_y: Sequence[Sequence[float]]
) -> float:
    """P(X > Y): how often a run of X beats a run of Y in the same cell, averaged over cells.

    Per cell, the Mann–Whitney U statistic over the ``n_x × n_y`` pairs of runs divided by
    their number (ties count one half), averaged over the cells (Agarwal et al. 2021).

    Examples:
        >>> from torchrl_tawm.stats import probability_of_improvement
        >>> probability_of_improvement([[1.0, 0.0], [2.0, 0.0]], [[0.5, 0.0], [1.5, 1.0]])
        0.5
    """
    import numpy as np

    x, y = _scores(scores_x, "scores_x"), _scores(scores_y, "scores_y")
    if x.shape[1] != y.shape[1]:
        raise ValueError(
            f"scores_x has {x.shape[1]} cells and scores_y {y.shape[1]}: compare the same cells."
        )
    wins = (x[:, None, :] > y[None, :, :]) + 0.5 * (x[:, None, :] == y[None, :, :])
    return float(np.mean(wins.mean(axis=(0, 1))))


def tolerance_interval(
    values: Sequence[float], coverage: float = 0.9, level: float = 0.95
) -> tuple[float, float]:
    """The two-sided normal tolerance interval that holds ``coverage`` of the population.

    ``mean ± k s`` with Howe's factor ``k = sqrt((n − 1)(1 + 1/n) z² / χ²)``, ``z`` the
    ``(1 + coverage) / 2`` normal quantile and ``χ²`` the ``1 − level`` quantile with
    ``n − 1`` degrees of freedom: with confidence ``level``, the interval holds at least
    ``coverage`` of what another seed would score.

    Examples:
        >>> from torchrl_tawm.stats import tolerance_interval
        >>> low, high = tolerance_interval([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
        >>> round(low, 2), round(high, 2)
        (-3.09, 14.09)
    """
    from scipy import stats

    _check_level(level)
    _check_level(coverage)
    n = len(values)
    if n < 2:
        raise ValueError(f"tolerance_interval needs two or more values, got {n}.")
    mean, se = _mean_and_se(values)
    spread = se * math.sqrt(n)
    z = float(stats.norm.ppf((1 + coverage) / 2))
    chi2 = float(stats.chi2.ppf(1 - level, n - 1))
    k = math.sqrt((n - 1) * (1 + 1 / n) * z * z / chi2)
    return mean - k * spread, mean + k * spread
