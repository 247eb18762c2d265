"""Δt_max chosen by a bandit over candidates, one model each: the bandit, the pulls, the resume."""

import math

import pytest
from helpers import TINY, compose_cfg

from torchrl_tawm import DurationSearch, read_csv


def test_discounted_ucb_pulls_each_arm_first_then_follows_the_discounted_index():
    from recipe.bandit import DiscountedUCB

    bandit = DiscountedUCB(3, discount=0.5, exploration=0.6)
    assert bandit.indices() == [math.inf] * 3
    chosen = []
    for reward in (1.0, 3.0, 2.0):
        chosen.append(bandit.choose())
        bandit.update(chosen[-1], reward)
    assert chosen == [0, 1, 2]  # every arm once, in order
    # after the three pulls the weights are 0.25, 0.5 and 1: N = [0.25, 0.5, 1], sums alike
    assert bandit.counts == [0.25, 0.5, 1.0] and bandit.means() == [1.0, 3.0, 2.0]
    total, span = 1.75, 2.0
    expected = [
        mean + 2 * span * math.sqrt(0.6 * math.log(total) / n)
        for mean, n in zip([1.0, 3.0, 2.0], [0.25, 0.5, 1.0], strict=True)
    ]
    assert bandit.indices() == pytest.approx(expected)
    assert bandit.choose() == max(range(3), key=lambda i: expected[i]) and bandit.best() == 1
    again = DiscountedUCB.replay(3, [(0, 1.0), (1, 3.0), (2, 2.0)], discount=0.5, exploration=0.6)
    assert again.indices() == bandit.indices() and again.pulls == [1, 1, 1]


def test_discounted_ucb_follows_an_arm_that_gets_better_where_plain_means_do_not():
    """Arm 1 scores 0 for its first ten pulls and 1 after (a model that learns); arm 0 always 0.5."""
    from recipe.bandit import DiscountedUCB

    def run(discount):
        bandit, chosen = DiscountedUCB(2, discount=discount, exploration=0.6), []
        for _ in range(200):
            arm = bandit.choose()
            bandit.update(arm, 0.5 if arm == 0 else float(bandit.pulls[1] >= 10))
            chosen.append(arm)
        return bandit, chosen

    discounted, chosen = run(0.9)
    assert discounted.best() == 1 and discounted.pulls[1] > 100 and sum(chosen[-50:]) > 25
    # plain means (UCB1) keep arm 1's early zeros: it never gets its ten pulls
    plain, _ = run(1.0)
    assert plain.best() == 0 and plain.pulls[1] < 10


def test_discounted_ucb_refuses_bad_settings_and_rewards():
    from recipe.bandit import DiscountedUCB

    for kwargs, match in (
        ({"arms": 0}, "arms must be a positive integer"),
        ({"arms": 2, "discount": 0.0}, r"discount must be in \(0, 1\]"),
        ({"arms": 2, "discount": 1.5}, r"discount must be in \(0, 1\]"),
        ({"arms": 2, "exploration": -1.0}, "exploration must be a positive number"),
        ({"arms": 2, "exploration": math.nan}, "exploration must be a positive number"),
    ):
        with pytest.raises(ValueError, match=match):
            DiscountedUCB(**kwargs)
    bandit = DiscountedUCB(2)
    with pytest.raises(ValueError, match="No arm has been pulled yet"):
        bandit.best()
    with pytest.raises(ValueError, match="arm must be one of 0..1, got 2"):
        bandit.update(2, 0.0)
    with pytest.raises(ValueError, match="A reward must be a finite number, got nan"):
        bandit.update(0, math.nan)


BANDIT = ["--arms", "0.1", "0.2", "--pull-steps", "50", "--score-episodes", "1"]


def test_the_bandit_spends_one_budget_on_its_arms_and_resumes_exactly(tmp_path):
    import dt_max_bandit

    overrides = [*TINY, "env.episode_time=2.0"]
    straight = tmp_path / "straight"
    proposal = dt_max_bandit.main(
        [*BANDIT, "--total-steps", "150", "--out", str(straight), *overrides]
    )
    pulls = read_csv(straight / "bandit.csv")
    assert [p["dt_max"] for p in pulls[:2]] == ["0.1", "0.2"]  # each arm once, in order
    assert sum(int(p["pull_steps"]) for p in pulls) == 150 and len(pulls) == 3
    for p in pulls:  # a score is a reward over simulated time; durations in [dt_min, arm]
        assert (
            float(p["score"]) < 0
            and 1 / float(p["dt_max"]) <= float(p["decisions_per_second"]) <= 1 / 0.01 + 1e-6
        )
    report = (straight / "bandit.md").read_text()
    assert f"Proposed Δt_max: {proposal:g} s" in report and "Commit:" in report
    from dt_max_compare import read_proposal  # the lab's comparison reads it back

    assert read_proposal(straight, "bandit") == proposal
    assert "| 0.1 |" in report and (straight / "bandit.png").stat().st_size > 0
    for arm in ("0.1", "0.2"):  # one model per arm, trained on Δt in [dt_min, arm]
        from recipe.coverage import run_episodes

        dts = {float(e["dt"]) for e in run_episodes(straight / "runs" / f"dt_max{arm}")}
        assert len(dts) > 1 and 0.01 <= min(dts) and max(dts) <= float(arm)

    # the same bandit in two runs: the second continues the first with a larger budget
    split = tmp_path / "split"
    dt_max_bandit.main([*BANDIT, "--total-steps", "100", "--out", str(split), *overrides])
    assert len(read_csv(split / "bandit.csv")) == 2
    with pytest.raises(FileExistsError, match="Pass --resume to continue it"):
        dt_max_bandit.main([*BANDIT, "--total-steps", "150", "--out", str(split), *overrides])
    with pytest.raises(ValueError, match="seed: 0 there, 1 here"):
        dt_max_bandit.main(
            [*BANDIT, "--total-steps", "150", "--out", str(split), "--resume", "--seed", "1",
             *overrides]
        )  # fmt: skip
    dt_max_bandit.main(
        [*BANDIT, "--total-steps", "150", "--out", str(split), "--resume", *overrides]
    )
    assert read_csv(split / "bandit.csv") == pulls


def test_the_bandit_refuses_what_it_cannot_compare(tmp_path):
    import dt_max_bandit

    out = ["--out", str(tmp_path / "out"), *TINY]
    with pytest.raises(ValueError, match="needs a time-aware model"):
        dt_max_bandit.main([*BANDIT, "--total-steps", "100", *out, "model=baseline"])
    with pytest.raises(ValueError, match="shorter than seed_steps=50"):
        dt_max_bandit.main(
            ["--arms", "0.1", "0.2", "--pull-steps", "40", "--total-steps", "100", *out]
        )
    with pytest.raises(ValueError, match=r"can draw Δt=5.0 s \(dt_max\), outside the range"):
        dt_max_bandit.main(  # before the first arm trains
            ["--arms", "0.1", "5.0", "--pull-steps", "50", "--total-steps", "100", *out]
        )
    assert not (tmp_path / "out" / "runs").exists()
    with pytest.raises(ValueError, match=r"above env.dt_min=0.01 s .* got 0.005 s"):
        dt_max_bandit.main(
            ["--arms", "0.005", "0.2", "--pull-steps", "50", "--total-steps", "100", *out]
        )
    for argv in (
        ["--arms", "0.1", "--pull-steps", "50", "--total-steps", "100"],
        ["--arms", "0.1", "0.2", "--pull-steps", "50", "--total-steps", "60"],
        ["--arms", "0.1", "-0.2", "--pull-steps", "50", "--total-steps", "100"],
        [*BANDIT, "--total-steps", "100", "--discount", "0"],
    ):
        with pytest.raises(SystemExit):
            dt_max_bandit.parse_args([*argv, "--out", "x"])


def test_chosen_duration_episodes_run_the_planners_durations_for_the_episodes_time(tmp_path):
    from recipe.durations import chosen_duration_episodes
    from recipe.models import load_run
    from recipe.training import TrainingRun

    TrainingRun(compose_cfg("total_steps=60", f"run_dir={tmp_path / 'run'}")).run()
    cfg, parts, _ = load_run(tmp_path / "run")
    search = DurationSearch(0.02, 0.2, ref=parts.planner.discount_dt_ref or 0.05)
    episodes = chosen_duration_episodes(cfg, parts, search, episodes=2, env_seed=5)
    assert parts.planner.durations is search and parts.planner.plan_dt is None
    for episode in episodes:  # 2-s episodes: the decision that reaches 2 s is the last
        assert 2.0 - 1e-5 <= episode["time"] < 2.0 + 0.2
        assert 1 / 0.2 - 1e-6 <= episode["decisions_per_second"] <= 1 / 0.02 + 1e-6
        assert episode["steps"] == pytest.approx(episode["decisions_per_second"] * episode["time"])
    again = chosen_duration_episodes(cfg, parts, search, episodes=2, env_seed=5)
    assert again == episodes  # seeded: the same initial states and the same search

    # a run trained on Δt redrawn at every decision: the policy's choice replaces its redraws
    TrainingRun(
        compose_cfg("total_steps=60", "dt=loguniform-segments", f"run_dir={tmp_path / 'step'}")
    ).run()
    cfg, parts, _ = load_run(tmp_path / "step")
    assert cfg.dt.segment_steps == 1
    (episode,) = chosen_duration_episodes(cfg, parts, search, episodes=1, env_seed=5)
    assert 1 / 0.2 - 1e-6 <= episode["decisions_per_second"] <= 1 / 0.02 + 1e-6


def test_the_durations_sweep_traces_reward_against_decisions_per_second(tmp_path):
    import durations_sweep
    from recipe.training import TrainingRun

    runs = []
    for seed in (0, 1):
        runs.append(tmp_path / f"tawm-seed{seed}")
        TrainingRun(compose_cfg("total_steps=60", f"seed={seed}", f"run_dir={runs[-1]}")).run()
    sweep = tmp_path / "sweep.csv"
    sweep.write_text(
        "model,seed,dt,episode,time_avg_reward\n"
        + "".join(f"baseline-repeat,{s},{dt},0,{-dt - s}\n" for s in (0, 1) for dt in (0.05, 0.1))
    )
    argv = [*map(str, runs), "--low", "0.02", "--high", "0.2", "--costs", "0", "5",
            "--episodes", "2", "--sweep", str(sweep), "--out", str(tmp_path / "out")]  # fmt: skip
    summary = durations_sweep.main(argv)
    rows = read_csv(tmp_path / "out" / "durations.csv")
    assert len(rows) == 2 * 2 * 2 and {r["dt"] for r in rows} == {"0.05"}
    # a Δt sweep's rows: the merge and the verdict read them as a time-aware model's at 0.05 s
    from torchrl_tawm.records import merge_csvs, roles_of, seed_means

    merged = merge_csvs([tmp_path / "out" / "durations.csv"])
    assert set(roles_of(merged).values()) == {"time-aware"}
    assert sorted(seed_means(merged, "tawm-euler-chosen0.02-0.2-c0", 0.05)) == [0, 1]
    for row in rows:  # every decision lasts 0.02 to 0.2 s
        assert 1 / 0.2 - 1e-6 <= float(row["decisions_per_second"]) <= 1 / 0.02 + 1e-6
    # the verdict's fewer-decisions claim reads each episode's rate from these rows, and a
    # fixed-Δt baseline's from its Δt
    from torchrl_tawm import verdict

    fixed = [dict(model="baseline-repeat", role="fixed-dt", seed=s, dt=0.05, episode=e,
                  time_avg_reward=-1.0) for s in (0, 1) for e in (0, 1)]  # fmt: skip
    chosen = "tawm-euler-chosen0.02-0.2-c5"
    claim = verdict(
        merged + fixed, train_dt=0.05, family=[(chosen, "baseline-repeat", 0.05, "fewer-decisions")]
    ).claims[0]
    assert claim.baseline_mean == pytest.approx(20.0) and claim.n == 2
    assert claim.candidate_mean == pytest.approx(
        sum(float(r["decisions_per_second"]) for r in rows if r["model"] == chosen) / 4
    )
    by = {(p["model"], p["value"]): p for p in summary}
    free, costly = (
        by["tawm-euler-chosen0.02-0.2-c0", 0.0],
        by["tawm-euler-chosen0.02-0.2-c5", 5.0],
    )
    assert free["seeds"] == costly["seeds"] == 2
    assert costly["rate"] < free["rate"]  # a cost per decision buys fewer decisions
    fixed = by["baseline-repeat", 0.1]
    assert fixed["kind"] == "fixed" and fixed["rate"] == pytest.approx(10.0)
    assert fixed["reward"] == pytest.approx(-0.6)
    report = (tmp_path / "out" / "durations.md").read_text()
    assert "| tawm-euler-chosen0.02-0.2-c5 | c = 5 | 2 |" in report and "Commit:" in report
    assert (tmp_path / "out" / "durations.png").stat().st_size > 0
    # run again: each run's whole record is kept, the same rows come back
    assert durations_sweep.main(argv) == summary
    # the states of another Δt of the sweep: other episodes
    other = durations_sweep.main(
        [str(runs[0]), "--low", "0.02", "--high", "0.2", "--episodes", "2", "--paired-dt", "0.1",
         "--out", str(tmp_path / "other")]
    )  # fmt: skip
    assert other[0]["reward"] != pytest.approx(free["reward"], rel=1e-9)


def test_the_durations_sweep_refuses_what_cannot_choose(tmp_path):
    import durations_sweep
    from recipe.training import TrainingRun

    TrainingRun(
        compose_cfg("total_steps=60", "model=baseline", f"run_dir={tmp_path / 'base'}")
    ).run()
    out = ["--out", str(tmp_path / "out"), "--low", "0.02", "--high", "0.2", "--episodes", "1"]
    with pytest.raises(ValueError, match="cannot choose one"):
        durations_sweep.main([str(tmp_path / "base"), *out])
    TrainingRun(compose_cfg("total_steps=60", f"run_dir={tmp_path / 'tawm'}")).run()
    with pytest.raises(ValueError, match=r"--paired-dt 0.07 s is none of the task's eval_dts"):
        durations_sweep.main([str(tmp_path / "tawm"), *out, "--paired-dt", "0.07"])
    TrainingRun(compose_cfg("total_steps=60", f"run_dir={tmp_path / 'again'}")).run()
    with pytest.raises(ValueError, match="Two runs are both tawm-euler seed 0"):
        durations_sweep.main([str(tmp_path / "tawm"), str(tmp_path / "again"), *out])
    for argv in (
        ["run", "--out", "x", "--low", "0.2", "--high", "0.02"],
        ["run", "--out", "x", "--low", "0.02", "--high", "0.2", "--costs", "-1"],
        ["a/run", "b/run", "--out", "x", "--low", "0.02", "--high", "0.2"],
    ):
        with pytest.raises(SystemExit):
            durations_sweep.parse_args(argv)
