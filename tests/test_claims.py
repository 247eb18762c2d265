"""The verdict judges claims with the trained model as the unit, a stated margin, roles read
from the records, and every comparison accounted for (torchrl_tawm.claims)."""

import math

import pytest
from scipy import stats

from torchrl_tawm import Claim, Verdict, verdict
from torchrl_tawm.records import roles_of
from torchrl_tawm.report import paired_difference
from torchrl_tawm.stats import holm

TAWM, BASE = ("tawm", "time-aware"), ("base", "fixed-dt")


def wiggle(seed, episode):
    """A deterministic spread of -0.02 to +0.02 (so that no interval has zero width)."""
    return 0.01 * ((7 * episode + 3 * seed) % 5 - 2)


def rows_of(models, dts, seeds=(0,), episodes=10):
    """``models``: (name, role, score(dt, seed, episode)) → one row per seed, Δt and episode."""
    return [
        dict(model=name, role=role, seed=s, dt=dt, episode=e, time_avg_reward=score(dt, s, e))
        for name, role, score in models
        for s in seeds
        for dt in dts
        for e in range(episodes)
    ]


def start(seed, episode):
    """The initial state's share of the reward: the same for every model (paired episodes)."""
    return -1.0 - 0.1 * episode


def test_the_training_seed_is_the_unit():
    # TAWM beats the baseline by +1.0, -0.2 and +0.5 on three training seeds, tightly within
    # each seed: 30 episodes would say "clearly above", three trained models do not
    shift = {0: 1.0, 1: -0.2, 2: 0.5}
    rows = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) + shift[s] + wiggle(s, e)),
            (*BASE, lambda dt, s, e: start(s, e)),
        ],
        [0.2],
        seeds=(0, 1, 2),
    )
    episodes = paired_difference(rows, "tawm", "base", 0.2, unit="episode")
    assert episodes["n"] == 30 and episodes["mean"] - episodes["ci95"] > 0  # the old rule
    (claim,) = verdict(rows, train_dt=0.1).claims
    means = [shift[s] + sum(wiggle(s, e) for e in range(10)) / 10 for s in (0, 1, 2)]
    half = stats.t.ppf(0.975, 2) * stats.tstd(means) / math.sqrt(3)
    assert (claim.n, claim.unit, claim.regime) == (3, "seed", "above")
    assert claim.difference == pytest.approx(sum(means) / 3)
    assert claim.low == pytest.approx(claim.difference - half)
    assert claim.high == pytest.approx(claim.difference + half)
    assert [s for s, _ in claim.per_seed] == [0, 1, 2]
    assert claim.p_value == pytest.approx(stats.ttest_1samp(means, 0, alternative="greater").pvalue)
    assert claim.outcome == "not shown" and claim.word == "NOT clearly above"
    # the same seeds, each better: shown
    rows = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) + 0.5 + 0.1 * s + wiggle(s, e)),
            (*BASE, lambda dt, s, e: start(s, e)),
        ],
        [0.2],
        seeds=(0, 1, 2),
    )
    (claim,) = verdict(rows, train_dt=0.1).claims
    assert claim.shown and claim.word == "clearly above" and claim.low > 0


def test_one_training_seed_speaks_for_that_model_only():
    rows = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) + 0.3 + wiggle(s, e)),
            (*BASE, lambda dt, s, e: start(s, e)),
        ],
        [0.2],
    )
    result = verdict(rows, train_dt=0.1)
    (claim,) = result.claims
    assert (claim.n, claim.unit) == (10, "episode") and claim.shown
    assert "speaks for those models only" in result.summary


def test_not_below_needs_the_interval_above_minus_the_margin():
    # at the training Δt TAWM is 0.01 below, measured tightly over 5 seeds
    rows = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) - 0.01 + 0.002 * s + wiggle(s, e)),
            (*BASE, lambda dt, s, e: start(s, e)),
        ],
        [0.1],
        seeds=range(5),
    )
    (tight,) = verdict(rows, train_dt=0.1, margin=0.05).claims
    assert tight.high < 0 and tight.low > -0.05  # below zero, within the margin
    assert tight.shown and tight.word == "not below" and tight.threshold == -0.05
    (strict,) = verdict(rows, train_dt=0.1).claims  # the default margin is 0
    assert not strict.shown and strict.word == "BELOW"
    # a noisy difference around zero: "within noise" under the old rule, not shown now
    noisy = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) + (0.3 if s % 2 else -0.3) + wiggle(s, e)),
            (*BASE, lambda dt, s, e: start(s, e)),
        ],
        [0.05],
        seeds=range(4),
    )
    (claim,) = verdict(noisy, train_dt=0.1, margin=0.05).claims
    assert claim.regime == "below" and claim.low < 0 < claim.high
    assert not claim.shown and claim.word == "NOT shown not below"
    # and far below: BELOW
    far = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) - 1 + wiggle(s, e)),
            (*BASE, lambda dt, s, e: start(s, e)),
        ],
        [0.05],
        seeds=range(3),
    )
    assert verdict(far, train_dt=0.1, margin=0.05).claims[0].word == "BELOW"


def test_a_comparison_that_cannot_be_made_counts_as_not_shown():
    rows = rows_of(
        [(*TAWM, lambda dt, s, e: start(s, e) + 1 + wiggle(s, e))], [0.1, 0.2], seeds=(0, 1)
    ) + rows_of([(*BASE, lambda dt, s, e: start(s, e))], [0.1], seeds=(0, 1))
    result = verdict(rows, train_dt=0.1)
    assert [(c.dt, c.outcome) for c in result.claims] == [(0.2, "not made"), (0.1, "shown")]
    missing = result.claims[0]
    assert missing.reason == "no rows of base at this Δt" and missing.word == "not made"
    assert not result.shown and result.failed == [missing]
    assert result.summary.startswith("1 of 2 claims not shown, 1 not made")
    assert "not made (no rows of base at this Δt)" in missing.line()


def test_identical_baseline_variants_are_one_claim():
    # repeat and adjusted are the same policy at and below the training Δt (same rows there)
    def base(dt, s, e):
        return start(s, e) - (0 if dt <= 0.1 else dt)

    rows = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) + 0.2 + wiggle(s, e)),
            ("base-repeat", "fixed-dt", base),
            (
                "base-adjusted",
                "fixed-dt",
                lambda dt, s, e: base(dt, s, e) + (0.1 if dt > 0.1 else 0),
            ),
        ],
        [0.05, 0.1, 0.2],
        seeds=(0, 1, 2),
    )
    result = verdict(rows, train_dt=0.1, margin=0.01)
    assert [(c.dt, c.baseline) for c in result.claims] == [
        (0.2, "base-adjusted"),
        (0.2, "base-repeat"),
        (0.1, "base-adjusted = base-repeat"),
        (0.05, "base-adjusted = base-repeat"),
    ]
    assert result.shown and result.summary.startswith("every claim shown (4 claims;")


def test_roles_come_from_the_records():
    rows = rows_of(
        [
            ("tawm-lookalike", "fixed-dt", lambda dt, s, e: start(s, e)),
            ("ours", "time-aware", lambda dt, s, e: start(s, e) + 0.5 + wiggle(s, e)),
            ("zero-action", "reference", lambda dt, s, e: start(s, e) + 5),  # never compared
        ],
        [0.2],
        seeds=(0, 1),
    )
    result = verdict(rows, train_dt=0.1)
    assert [(c.candidate, c.baseline) for c in result.claims] == [("ours", "tawm-lookalike")]
    assert result.references == ["zero-action"] and result.shown
    assert roles_of(rows) == {
        "tawm-lookalike": "fixed-dt", "ours": "time-aware", "zero-action": "reference"
    }  # fmt: skip
    with pytest.raises(ValueError, match="The rows of 'x' have role None; every row needs one of"):
        verdict([dict(model="x", dt=0.1, episode=0, time_avg_reward=0.0)], train_dt=0.1)
    clash = [dict(rows[0]), dict(rows[0], role="reference")]
    with pytest.raises(ValueError, match="disagree on its role"):
        roles_of(clash)
    alone = verdict([r for r in rows if r["model"] != "tawm-lookalike"], train_dt=0.1)
    assert alone.claims == [] and not alone.shown
    assert alone.summary.startswith("no claim made: no fixed-dt model (a baseline)")


def test_holm_controls_the_family():
    # (Holm's adjustment itself is tests/test_stats.py's) four claims, each alone just significant: Holm over four is not
    gains = {0.2: 0.02, 0.3: 0.02, 0.4: 0.02, 0.5: 0.02}  # t = 2.74 over 6 seeds
    rows = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) + gains[dt] + 0.02 * ((s * 5) % 3 - 1)),
            (*BASE, lambda dt, s, e: start(s, e)),
        ],
        list(gains),
        seeds=range(6),
        episodes=2,
    )
    raw = verdict(rows, train_dt=0.1, correction="none")
    held = verdict(rows, train_dt=0.1)
    assert all(c.p_value < 0.025 for c in raw.claims) and raw.shown
    assert all(c.p_adjusted >= 0.025 for c in held.claims) and not held.shown
    assert [c.p_adjusted for c in held.claims] == pytest.approx(
        holm([c.p_value for c in held.claims])
    )
    assert "Holm over 4 claims" in held.summary and "Holm" not in raw.summary


def test_bad_verdict_arguments():
    rows = rows_of([(*TAWM, lambda dt, s, e: 0.0), (*BASE, lambda dt, s, e: 0.0)], [0.1])
    for bad in (0, -1.0, True, "0.1"):
        with pytest.raises(ValueError, match="train_dt must be a positive number of seconds"):
            verdict(rows, train_dt=bad)
    for bad in (-0.1, True, float("nan")):
        with pytest.raises(ValueError, match="margin must be a number >= 0"):
            verdict(rows, train_dt=0.1, margin=bad)
    with pytest.raises(ValueError, match=r"correction must be one of \['holm', 'none'\]"):
        verdict(rows, train_dt=0.1, correction="bonferroni")
    with pytest.raises(ValueError, match=r"level must lie in \(0, 1\)"):
        verdict(rows, train_dt=0.1, level=95)
    with pytest.raises(ValueError, match=r"interval must be one of \['t', 'rate'\]"):
        verdict(rows, train_dt=0.1, interval="wilson")
    scores = rows_of([(*TAWM, lambda dt, s, e: 0.5), (*BASE, lambda dt, s, e: 1.0)], [0.1])
    with pytest.raises(ValueError, match=r"interval='rate' judges outcomes of 0 or 1.*\[0\.5\]"):
        verdict(scores, train_dt=0.1, interval="rate")


def successes(models, dts, seeds=(0, 1, 2), episodes=10):
    """``models``: (name, role, succeeded(dt, seed, episode)) → rows with a 0/1 ``success``."""
    return [
        dict(model=name, role=role, seed=s, dt=dt, episode=e, success=float(won(dt, s, e)))
        for name, role, won in models
        for s in seeds
        for dt in dts
        for e in range(episodes)
    ]


def agresti_caffo(wins_a, wins_b, m):
    pa, pb = (wins_a + 1) / (m + 2), (wins_b + 1) / (m + 2)
    return pa - pb, (pa * (1 - pa) + pb * (1 - pb)) / (m + 2)


def test_a_success_rate_tied_on_every_seed_keeps_its_sampling_width():
    # both models succeed in all 10 episodes of all 3 seeds: the seeds' differences are all 0,
    # so the t interval has zero width and "not below" is shown by a margin of 0.02 alone
    rows = successes([(*TAWM, lambda dt, s, e: True), (*BASE, lambda dt, s, e: True)], [0.1])
    (flat,) = verdict(rows, train_dt=0.1, margin=0.02, metric="success").claims
    assert flat.low == flat.high == 0.0 and flat.shown
    (claim,) = verdict(rows, train_dt=0.1, margin=0.02, metric="success", interval="rate").claims
    centre, within = agresti_caffo(10, 10, 10)
    half = stats.t.ppf(0.975, 2) * math.sqrt(within / 3)
    assert claim.difference == 0.0 and (claim.n, claim.unit) == (3, "seed")
    assert (claim.low, claim.high) == pytest.approx((centre - half, centre + half))
    assert claim.p_value == pytest.approx(stats.t.sf((centre + 0.02) / math.sqrt(within / 3), 2))
    assert not claim.shown and claim.word == "NOT shown not below"


def test_a_success_rate_uses_the_seeds_spread_where_it_is_the_wider():
    # the baseline succeeds in 9, 5 and 1 of 10 episodes on its seeds, TAWM in all: the seeds
    # disagree far more than 10 episodes' sampling allows, and that spread is the interval's
    wins = {0: 9, 1: 5, 2: 1}
    rows = successes([(*TAWM, lambda dt, s, e: True), (*BASE, lambda dt, s, e: e < wins[s])], [0.2])
    result = verdict(rows, train_dt=0.1, metric="success", interval="rate")
    (claim,) = result.claims
    per_seed = [agresti_caffo(10, wins[s], 10) for s in (0, 1, 2)]
    centres = [c for c, _ in per_seed]
    spread = stats.tvar(centres)
    assert spread > sum(v for _, v in per_seed) / 3
    se = math.sqrt(spread / 3)
    assert claim.difference == pytest.approx(sum(10 - wins[s] for s in wins) / 30)
    assert claim.low == pytest.approx(sum(centres) / 3 - stats.t.ppf(0.975, 2) * se)
    assert claim.p_value == pytest.approx(stats.t.sf(sum(centres) / 3 / se, 2))
    assert [d for _, d in claim.per_seed] == pytest.approx([0.1, 0.5, 0.9])
    assert "95% rate intervals" in result.summary


def test_a_success_rate_of_one_model_is_judged_on_its_episodes():
    rows = successes(
        [(*TAWM, lambda dt, s, e: True), (*BASE, lambda dt, s, e: e < 2)], [0.2], seeds=(0,)
    )
    (claim,) = verdict(rows, train_dt=0.1, metric="success", interval="rate").claims
    centre, within = agresti_caffo(10, 2, 10)
    assert (claim.n, claim.unit) == (10, "episode")
    assert claim.low == pytest.approx(centre - stats.norm.ppf(0.975) * math.sqrt(within))
    assert claim.p_value == pytest.approx(stats.norm.sf(centre / math.sqrt(within)))
    assert claim.shown


def test_a_verdict_is_data():
    rows = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) + 0.1 + wiggle(s, e)),
            (*BASE, lambda dt, s, e: start(s, e)),
        ],
        [0.1, 0.2],
        seeds=(0, 1, 2),
    )
    result = verdict(rows, train_dt=0.1, margin=0.02)
    assert isinstance(result, Verdict) and all(isinstance(c, Claim) for c in result.claims)
    assert result.unit == "seed" and result.margin == 0.02 and result.level == 0.95
    table = result.table()
    assert table.splitlines()[0].startswith("| Δt [s] | candidate | baseline | difference |")
    assert "| 0.1 (train) | tawm | base | +0.100 |" in table and result.summary in table
    assert result.lines()[-1] == result.summary
    assert result.markdown() == "".join(f"- {line}\n" for line in result.lines())


def test_a_stated_family_is_judged_alone_and_what_it_does_not_state_is_named():
    def base(dt, s, e):
        return start(s, e) - (0 if dt <= 0.1 else dt)

    rows = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) + 0.2 + wiggle(s, e)),
            ("base-repeat", "fixed-dt", base),
            ("base-adjusted", "fixed-dt", lambda dt, s, e: base(dt, s, e) + 0.05 * (dt > 0.1)),
        ],
        [0.05, 0.1, 0.2],
        seeds=(0, 1, 2),
    )
    everything = verdict(rows, train_dt=0.1, margin=0.01)
    # the design states three claims: one the rows make, one of the two identical variants
    # (which is their one claim), and one at a Δt the sweep never ran
    family = [
        ("tawm", "base-adjusted", 0.2),
        ("tawm", "base-repeat", 0.05),
        ("tawm", "base-repeat", 0.4),
    ]
    stated = verdict(rows, train_dt=0.1, margin=0.01, family=family)
    assert [(c.dt, c.baseline, c.outcome) for c in stated.claims] == [
        (0.2, "base-adjusted", "shown"),
        (0.05, "base-adjusted = base-repeat", "shown"),
        (0.4, "base-repeat", "not made"),
    ]
    assert stated.claims[2].reason.startswith("stated in the design")
    # Holm over the two made claims only, not over the four the rows allow
    theirs = {(c.dt, c.baseline): c.p_value for c in everything.claims}
    assert stated.claims[0].p_adjusted == pytest.approx(2 * theirs[(0.2, "base-adjusted")])
    assert stated.outside == [
        "tawm against base-repeat at 0.2 s",
        "tawm against base-adjusted = base-repeat at 0.1 s",
    ]
    assert "2 comparisons outside the stated family not judged" in stated.summary
    with pytest.raises(ValueError, match=r"\(candidate, baseline, Δt\)"):
        verdict(rows, train_dt=0.1, family=[("tawm", "base-repeat")])


def test_one_time_aware_model_is_judged_against_each_specialist_at_its_own_dt():
    def base(dt, s, e):
        return start(s, e) - (0 if dt <= 0.1 else dt)

    rows = rows_of(
        [
            (*TAWM, lambda dt, s, e: start(s, e) + 0.2 + wiggle(s, e)),
            (*BASE, base),
            # TD-MPC2 trained at 0.2 s: better there than TAWM, a reference of the sweep
            ("spec-0.2", "reference", lambda dt, s, e: start(s, e) + (0.5 if dt == 0.2 else -1)),
            ("spec-0.05", "reference", lambda dt, s, e: start(s, e) + 0.21 + wiggle(s, e)),
        ],
        [0.05, 0.1, 0.2],
        seeds=(0, 1, 2),
    )
    result = verdict(
        rows, train_dt=0.1, margin=0.05, specialists={"spec-0.2": 0.2, "spec-0.05": 0.05}
    )
    specialist = [c for c in result.claims if c.regime == "specialist"]
    assert [(c.dt, c.baseline, c.word) for c in specialist] == [
        (0.2, "spec-0.2", "BELOW"),
        (0.05, "spec-0.05", "not below"),
    ]
    assert specialist[0].threshold == -0.05 and "(specialist)" in result.table()
    # one family: Holm over the paper's claims and the specialists' together
    assert "Holm over 5 claims" in result.summary
    with pytest.raises(ValueError, match="role 'reference'"):
        verdict(rows, train_dt=0.1, specialists={"base": 0.1})
    with pytest.raises(ValueError, match="training Δt in seconds"):
        verdict(rows, train_dt=0.1, specialists={"spec-0.2": -1})


def test_fewer_decisions_is_judged_on_the_rate_each_episode_saves_in_the_one_family():
    def base(dt, s, e):
        return start(s, e)

    # the chosen-duration candidate, recorded at the paired 0.05 s: its episode's rate is
    # its own column; the baseline at 0.05 s decides 20 times a second (no column: 1 / dt)
    rows = rows_of(
        [("chosen", "time-aware", lambda dt, s, e: start(s, e) + wiggle(s, e)), (*BASE, base)],
        [0.05],
        seeds=(0, 1, 2),
    )
    saved = {0: 6.0, 1: 4.0, 2: 8.0}  # decisions per second fewer than 20, per training seed
    for row in rows:
        if row["model"] == "chosen":
            row["decisions_per_second"] = 20.0 - saved[row["seed"]] + 0.1 * (row["episode"] % 3)
    family = [("chosen", "base", 0.05), ("chosen", "base", 0.05, "fewer-decisions")]
    result = verdict(rows, train_dt=0.1, margin=0.05, family=family)
    reward, decisions = result.claims
    assert (reward.regime, decisions.regime) == ("below", "decisions")
    per_seed = dict(decisions.per_seed)
    for seed, value in saved.items():
        assert per_seed[seed] == pytest.approx(value - 0.1 * sum(e % 3 for e in range(10)) / 10)
    assert decisions.baseline_mean == pytest.approx(20.0)
    assert decisions.candidate_mean == pytest.approx(20.0 - decisions.difference)
    # the t test over three seeds, Holm over both claims of the family
    t = stats.ttest_1samp([per_seed[s] for s in range(3)], 0.0, alternative="greater")
    assert decisions.p_value == pytest.approx(t.pvalue)
    assert decisions.p_adjusted == pytest.approx(holm([reward.p_value, decisions.p_value])[1])
    assert decisions.word == "fewer decisions" and decisions.threshold == 0
    assert "(decisions/s)" in result.table() and "decisions/s saved" in decisions.line()
    # a candidate deciding more often than the baseline: not shown, in words
    for row in rows:
        if row["model"] == "chosen":
            row["decisions_per_second"] = 25.0 + wiggle(row["seed"], row["episode"])
    more = verdict(rows, train_dt=0.1, margin=0.05, family=family).claims[1]
    assert more.word == "NOT fewer decisions" and more.difference == pytest.approx(-5.0, abs=0.03)
    # a stated baseline without rows is a claim not made; a kind it does not know is refused
    missing = verdict(rows, train_dt=0.1, family=[("chosen", "other", 0.05, "fewer-decisions")])
    assert [c.outcome for c in missing.claims] == ["not made"]
    with pytest.raises(ValueError, match="'fewer-decisions'"):
        verdict(rows, train_dt=0.1, family=[("chosen", "base", 0.05, "fewer")])


def test_a_report_judges_fewer_decisions_in_the_main_family_alone(tmp_path):
    from torchrl_tawm.report import write_report

    rows = rows_of(
        [
            ("chosen", "time-aware", lambda dt, s, e: start(s, e) + wiggle(s, e)),
            (*BASE, lambda dt, s, e: start(s, e)),
        ],
        [0.05],
        seeds=(0, 1, 2),
    )
    for row in rows:
        row["success"] = float(row["episode"] % 2)
        if row["model"] == "chosen":
            row["decisions_per_second"] = 12.0 + wiggle(row["seed"], row["episode"])
    family = [("chosen", "base", 0.05), ("chosen", "base", 0.05, "fewer-decisions")]
    result = write_report(
        rows, tmp_path, title="t", train_dt=0.1, margin=0.05, rate_margins={"success": 0.1},
        family=family, echo=False,
    )  # fmt: skip
    assert [c.regime for c in result.claims] == ["below", "decisions"] and result.shown
    report = (tmp_path / "sweep.md").read_text()
    main, success = report.split("## Success")
    assert "| 0.05 (decisions/s) | chosen | base | +8.000 |" in main
    assert "(decisions/s)" not in success and "Holm over 1 claim" in success
    # the report's CSV keeps each episode's rate: judged again from it, the claims are the same
    from torchrl_tawm import read_csv

    again = verdict(read_csv(tmp_path / "sweep.csv"), train_dt=0.1, margin=0.05, family=family)
    assert again.table() == verdict(rows, train_dt=0.1, margin=0.05, family=family).table()
    assert again.claims[1].difference == pytest.approx(8.0, abs=0.05)


def test_a_family_reads_back_as_itself_and_matches_claims_by_entry():
    from torchrl_tawm.family import parse_family, select_stated

    entries = parse_family([("t", "b", 0.1), ["t", "a", 0.05, "fewer-decisions"], ("t", "b", 0.4)])
    assert parse_family(entries) == entries
    for bad in [("t", "b", True), ("t", "b", 0.1, "fewer"), ("t", "b")]:
        with pytest.raises(ValueError, match="family holds"):
            parse_family([bad])
    pending = [
        {"candidate": "t", "baseline": "a = b", "dt": 0.1 * (1 + 1e-9), "regime": "train"},
        {"candidate": "t", "baseline": "a", "dt": 0.05, "regime": "decisions"},
        {"candidate": "t", "baseline": "a", "dt": 0.05, "regime": "below"},
    ]
    kept, outside, unmatched = select_stated(pending, entries)
    # the group a = b answers the entry naming b; the reward claim at 0.05 s is not stated
    assert [(index, claim["regime"]) for index, claim in kept] == [(0, "train"), (1, "decisions")]
    assert outside == ["t against a at 0.05 s"]
    assert unmatched == [(2, ("t", "b", 0.4, ""))]
