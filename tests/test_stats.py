"""The statistics under both the tables and the verdict, checked against scipy's own tests
(torchrl_tawm.stats)."""

import math
import subprocess
import sys

import pytest
from scipy import stats as scipy_stats

from torchrl_tawm import claims, report
from torchrl_tawm.stats import (
    UNITS,
    OneSidedTest,
    confidence_interval,
    holm,
    rate_test,
    seed_observations,
    t_test,
)


def test_report_and_claims_compute_with_the_one_module():
    # one import path a name: report and claims use the statistics, they do not re-export them
    assert "confidence_interval" not in report.__all__ and "holm" not in claims.__all__
    assert confidence_interval.__module__ == holm.__module__ == "torchrl_tawm.stats"


def test_importing_the_statistics_needs_no_scipy():
    code = "import sys, torchrl_tawm.stats; print('scipy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_seed_observations_pool_by_seed_or_episode():
    by_seed = {2: [1.0, 3.0, 5.0], 0: [0.0, 1.0], 1: [4.0]}
    assert seed_observations(by_seed) == ([0.5, 4.0, 3.0], "seed")
    assert seed_observations(by_seed, "seed") == seed_observations(by_seed)
    assert seed_observations(by_seed, "episode") == ([0.0, 1.0, 4.0, 1.0, 3.0, 5.0], "episode")
    assert seed_observations({7: [1.0, 2.0]}) == ([1.0, 2.0], "episode")
    assert seed_observations({7: [1.0, 2.0]}, "seed") == ([1.5], "seed")
    assert UNITS == ("auto", "seed", "episode")
    with pytest.raises(ValueError, match=r"unit must be one of \['auto', 'seed', 'episode'\]"):
        seed_observations(by_seed, "run")
    with pytest.raises(ValueError, match=r"seeds \[3\] have none"):
        seed_observations({0: [1.0], 3: []})


def test_the_t_interval_and_test_are_students():
    values = [0.3, -0.1, 0.8, 0.4, 0.05]
    mean, half, n = confidence_interval(values, level=0.9)
    low, high = scipy_stats.t.interval(0.9, 4, loc=mean, scale=scipy_stats.sem(values))
    assert (n, mean) == (5, pytest.approx(sum(values) / 5))
    assert (mean - half, mean + half) == pytest.approx((low, high))
    test = t_test(values, threshold=-0.2, level=0.9)
    assert isinstance(test, OneSidedTest)
    assert (test.estimate, test.low, test.high) == pytest.approx((mean, low, high))
    expected = scipy_stats.ttest_1samp(values, -0.2, alternative="greater").pvalue
    assert test.p_value == pytest.approx(expected)
    assert math.isnan(confidence_interval([2.0])[1]) and confidence_interval([2.0])[0] == 2.0


def test_a_t_test_without_spread_is_decided_by_the_mean():
    assert t_test([0.5, 0.5, 0.5], threshold=0.0) == (0.5, 0.5, 0.5, 0.0)
    assert t_test([0.5, 0.5, 0.5], threshold=0.5).p_value == 1.0


def test_bad_inputs_name_what_is_needed():
    with pytest.raises(ValueError, match="needs at least one value"):
        confidence_interval([])
    with pytest.raises(ValueError, match="t_test needs two or more values.*got 1"):
        t_test([1.0])
    for level in (95, 0.0, 1.0, True):
        with pytest.raises(ValueError, match=r"level must lie in \(0, 1\)"):
            confidence_interval([1.0, 2.0], level=level)
        with pytest.raises(ValueError, match=r"level must lie in \(0, 1\)"):
            t_test([1.0, 2.0], level=level)
        with pytest.raises(ValueError, match=r"level must lie in \(0, 1\)"):
            rate_test([([1.0], [0.0])], level=level)
    with pytest.raises(ValueError, match="at least one training seed"):
        rate_test([])
    with pytest.raises(ValueError, match="seed 1 has 2 and 1 of them"):
        rate_test([([1.0], [0.0]), ([1.0, 0.0], [1.0])])
    with pytest.raises(ValueError, match=r"seed 0 has \[0\.5\]; use t_test"):
        rate_test([([0.5, 1.0], [0.0, 1.0])])


def agresti_caffo(wins_a, wins_b, m):
    pa, pb = (wins_a + 1) / (m + 2), (wins_b + 1) / (m + 2)
    return pa - pb, (pa * (1 - pa) + pb * (1 - pb)) / (m + 2)


def outcomes_of(wins_a, wins_b, m):
    return [1.0] * wins_a + [0.0] * (m - wins_a), [1.0] * wins_b + [0.0] * (m - wins_b)


def test_a_rate_tied_on_every_seed_keeps_the_episodes_sampling_width():
    test = rate_test([outcomes_of(10, 10, 10)] * 3, threshold=-0.02)
    _, within = agresti_caffo(10, 10, 10)
    se = math.sqrt(within / 3)
    assert test.estimate == 0.0
    assert test.high - test.low == pytest.approx(2 * scipy_stats.t.ppf(0.975, 2) * se)
    assert test.p_value == pytest.approx(scipy_stats.t.sf(0.02 / se, 2))


def test_a_rate_takes_the_seeds_spread_where_it_is_the_wider():
    wins = (9, 5, 1)
    test = rate_test([outcomes_of(10, w, 10) for w in wins])
    centres = [agresti_caffo(10, w, 10)[0] for w in wins]
    spread = scipy_stats.tvar(centres)
    assert spread > sum(agresti_caffo(10, w, 10)[1] for w in wins) / 3
    half = scipy_stats.t.ppf(0.975, 2) * math.sqrt(spread / 3)
    assert test.estimate == pytest.approx(sum(centres) / 3)
    assert (test.low, test.high) == pytest.approx((test.estimate - half, test.estimate + half))


def test_a_rate_of_one_seed_is_judged_on_its_episodes():
    # the outcomes' order within a seed does not matter, only the counts
    a, b = outcomes_of(10, 2, 10)
    test = rate_test([(a[::-1], b)])
    centre, within = agresti_caffo(10, 2, 10)
    assert test.estimate == pytest.approx(centre)
    assert test.low == pytest.approx(centre - scipy_stats.norm.ppf(0.975) * math.sqrt(within))
    assert test.p_value == pytest.approx(scipy_stats.norm.sf(centre / math.sqrt(within)))


def test_holm_steps_down():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5]) == [0.5] and holm([]) == []
    # capped at 1, and never below an adjusted p-value of a smaller raw p-value
    assert holm([0.4, 0.001, 0.3, 0.2]) == pytest.approx([0.6, 0.004, 0.6, 0.6])
    assert holm([0.9, 0.8]) == [1.0, 1.0]


def _cells(seed: int, runs: int = 10, cells: int = 6, shift: float = 0.0):
    import numpy as np

    generator = np.random.default_rng(seed)
    return generator.normal(shift, 1.0, size=(runs, cells)) * generator.uniform(0.5, 2.0, cells)


def test_the_aggregates_are_rliables():
    import numpy as np
    from rliable import library, metrics  # the test extra's

    from torchrl_tawm.stats import (
        interquartile_mean,
        probability_of_improvement,
        stratified_bootstrap_interval,
    )

    x, y = _cells(0, shift=0.3), _cells(1, runs=7)
    assert interquartile_mean(x) == pytest.approx(metrics.aggregate_iqm(x), rel=1e-12)
    assert probability_of_improvement(x, y) == pytest.approx(
        metrics.probability_of_improvement(x, y), rel=1e-12
    )
    # the same resampling scheme, other random draws: the intervals agree to their Monte Carlo
    # error (5000 replicates each), and both are as wide as the IQM's sampling spread says
    estimate, low, high = stratified_bootstrap_interval(x, reps=5000, seed=3)
    points, intervals = library.get_interval_estimates(
        {"x": x},
        lambda s: np.array([metrics.aggregate_iqm(s)]),
        reps=5000,
        random_state=np.random.RandomState(4),
    )
    theirs_low, theirs_high = intervals["x"][:, 0]
    assert estimate == pytest.approx(points["x"][0], rel=1e-12)
    width = high - low
    assert abs(low - theirs_low) < 0.05 * width and abs(high - theirs_high) < 0.05 * width


def test_the_probability_of_improvement_counts_ties_as_half():
    from torchrl_tawm.stats import probability_of_improvement

    assert probability_of_improvement([[1.0]], [[1.0]]) == 0.5
    assert probability_of_improvement([[2.0, 0.0]], [[1.0, 1.0]]) == 0.5
    assert probability_of_improvement([[2.0], [3.0]], [[1.0]]) == 1.0


def test_the_tolerance_interval_holds_its_coverage_with_its_confidence():
    import numpy as np

    from torchrl_tawm.stats import tolerance_interval

    # 4000 samples of 10 seeds from N(0, 1): the share of intervals that hold at least 90 % of
    # the population is the confidence, 95 % (Howe's factor is within 0.1 % of the exact one)
    generator = np.random.default_rng(0)
    held = 0
    for _ in range(4000):
        low, high = tolerance_interval(list(generator.normal(size=10)), 0.9, 0.95)
        held += scipy_stats.norm.cdf(high) - scipy_stats.norm.cdf(low) >= 0.9
    assert abs(held / 4000 - 0.95) < 0.01


def test_the_aggregates_refuse_what_they_cannot_summarise():
    from torchrl_tawm.stats import (
        interquartile_mean,
        probability_of_improvement,
        stratified_bootstrap_interval,
        tolerance_interval,
    )

    with pytest.raises(ValueError, match=r"\[runs, cells\]"):
        interquartile_mean([1.0, 2.0])
    with pytest.raises(ValueError, match="NaN or infinite"):
        interquartile_mean([[1.0, math.nan]])
    with pytest.raises(ValueError, match="compare the same cells"):
        probability_of_improvement([[1.0, 2.0]], [[1.0]])
    with pytest.raises(ValueError, match="reps must be a positive integer"):
        stratified_bootstrap_interval([[1.0]], reps=0)
    with pytest.raises(ValueError, match="two or more values"):
        tolerance_interval([1.0])
