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
