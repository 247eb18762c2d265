"""The lab's tools (studies/tools): merging a study's sweeps, the references, the arm rule,
the timing report and the probes, on small runs of the recipe."""

import pytest
import torch
from helpers import (
    EXAMPLES,
    compose_cfg,
)


def test_merge_sweeps_joins_studies_and_refuses_duplicates(tmp_path):
    import merge_sweeps

    from torchrl_tawm import write_csv

    def rows(model, role, offset):
        return [
            dict(model=model, role=role, integrator="", seed=s, dt=dt, episode=e, return_=0.0,
                 time_avg_reward=-1.0 + offset * (1 + 0.1 * s) + 0.01 * e, steps=10)
            for s in (0, 1, 2) for dt in (0.05, 0.1) for e in range(3)
        ]  # fmt: skip

    write_csv(rows("tawm-euler", "time-aware", 0.2), tmp_path / "a.csv")
    write_csv(rows("baseline-adjusted", "fixed-dt", 0.0), tmp_path / "b.csv")
    write_csv(rows("zero-action", "reference", 0.5), tmp_path / "c.csv")
    merge_sweeps.main(
        [str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--out", str(tmp_path / "m")]
    )
    report = (tmp_path / "m" / "sweep.md").read_text()
    assert report.startswith("# Pendulum-v1 Δt sweep (merged)\n")
    assert "| 0.1 | tawm-euler | baseline-adjusted | +0.220 | [+0.170, +0.270] |" in report
    assert "clearly above" in report and "(n=3 seeds)" in report
    # the margin is Pendulum's env config's
    assert "every claim shown (2 claims; unit: training seed, n=3; 95% intervals, " in report
    assert "margin 0.118" in report
    assert (tmp_path / "m" / "sweep.png").stat().st_size > 0
    assert report.splitlines()[2].startswith("Command: `python studies/tools/merge_sweeps.py ")
    with pytest.raises(ValueError, match="is in both"):
        merge_sweeps.merge_csvs([tmp_path / "a.csv", tmp_path / "a.csv"])
    merge_sweeps.main(
        [str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--out", str(tmp_path / "r")]
        + ["--reference", "baseline-adjusted"]
    )
    report = (tmp_path / "r" / "sweep.md").read_text()
    assert "Paired difference from baseline-adjusted" in report
    assert "| 0.1 | +0.220 ± 0.050 (n=3 seeds) |" in report
    # a reference (its role) is reported beside the verdict, never compared
    csvs = [str(tmp_path / f"{name}.csv") for name in "abc"]
    merge_sweeps.main([*csvs, "--out", str(tmp_path / "o"), "--reference", "zero-action"])
    report = (tmp_path / "o" / "sweep.md").read_text()
    assert "References (beside the comparison, not in it): zero-action." in report
    assert "| zero-action |" not in report.split("## Claims")[1]
    assert "every claim shown (2 claims;" in report
    # another task: its training Δt from its env config
    merge_sweeps.main([*csvs[:2], "--out", str(tmp_path / "w"), "--env", "pde-wave"])
    report = (tmp_path / "w" / "sweep.md").read_text()
    assert report.startswith("# pde-wave Δt sweep (merged)\n")
    assert "| 0.1 (train) | tawm-euler |" in report and "| 0.05 | tawm-euler |" in report
    with pytest.raises(SystemExit):
        merge_sweeps.main(
            [str(tmp_path / "a.csv"), "--out", str(tmp_path / "x"), "--reference", "nope"]
        )
    assert not (tmp_path / "x").exists()  # nothing written for a bad reference


def test_merge_sweeps_judges_meta_world_success_with_the_rate_interval(tmp_path):
    import merge_sweeps

    from torchrl_tawm import write_csv

    def rows(model, role, wins):
        return [
            dict(model=model, role=role, integrator="", seed=s, dt=dt, episode=e, return_=0.0,
                 time_avg_reward=1.0 + 0.1 * e + 0.01 * s, success=float(e < wins(dt)),
                 steps=100)
            for s in (100, 101, 102) for dt in (0.0025, 0.02) for e in range(10)
        ]  # fmt: skip

    write_csv(rows("tawm-euler", "time-aware", lambda dt: 10), tmp_path / "a.csv")
    write_csv(rows("baseline-repeat", "fixed-dt", lambda dt: 10 if dt < 0.01 else 0), tmp_path / "b.csv")  # fmt: skip
    csvs = [str(tmp_path / "a.csv"), str(tmp_path / "b.csv")]
    merge_sweeps.main(
        [*csvs, "--out", str(tmp_path / "m"), "--env", "metaworld"]
        + ["--overrides", "env.task=faucet-open"]
    )
    report = (tmp_path / "m" / "sweep.md").read_text()
    assert report.startswith("# metaworld-faucet-open Δt sweep (merged)\n")
    success = report.split("## Success")[1]
    # 10 of 10 against 0 of 10 on every seed is shown; the tie at 2.5 ms is not, by 0.0187
    assert "| 0.02 | tawm-euler | baseline-repeat | +1.000 | [+0.553, +1.114] |" in success
    assert (
        "| 0.0025 (train) | tawm-euler | baseline-repeat | +0.000 | [-0.280, +0.280] |" in success
    )
    assert "95% rate intervals, Holm over 2 claims, margin 0.0187" in success
    assert (tmp_path / "m" / "sweep-success.png").stat().st_size > 0
    # return keeps its t interval and margin 0 (no Meta-World baseline of ours on dev seeds)
    assert "margin" not in report.split("## Claims")[1].split("## Success")[0]
    # a task the config states no success margin for is judged with 0; a family without a
    # success flag gets no success verdict
    merge_sweeps.main(
        [
            *csvs,
            "--out",
            str(tmp_path / "h"),
            "--env",
            "metaworld",
            "--overrides",
            "env.task=hammer",
        ]
    )
    assert "95% rate intervals, Holm over 2 claims)" in (tmp_path / "h" / "sweep.md").read_text()
    merge_sweeps.main([*csvs, "--out", str(tmp_path / "p")])
    assert "## Success" not in (tmp_path / "p" / "sweep.md").read_text()


def test_reference_sweep_runs_the_evaluation_episodes_with_zero_or_random_actions(tmp_path):
    import reference_sweep

    from torchrl_tawm import read_csv

    common = ["env.episode_time=1.0", "--episodes", "3", "--num-envs", "2", "--dts", "0.1", "0.2"]
    reference_sweep.main([*common, "--out", str(tmp_path)])
    rows = read_csv(tmp_path / "zero-action.csv")
    assert [(r["model"], r["role"], r["dt"], r["episode"], r["steps"]) for r in rows] == [
        ("zero-action", "reference", dt, str(e), str(steps))
        for dt, steps in (("0.1", 10), ("0.2", 5))
        for e in range(3)
    ]
    assert {r["episode_set"] for r in rows} == {"dev"}
    # Pendulum's reward is -(θ² + 0.1 θ̇² + 0.001 u²): the episodes differ by their initial state
    assert len({r["return"] for r in rows}) == len(rows)
    # random actions, seeded by the sweep: the same records twice, other than zero action's
    for out in ("r1", "r2"):
        reference_sweep.main([*common, "--policy", "random", "--out", str(tmp_path / out)])
    first, again = (read_csv(tmp_path / out / "random-action.csv") for out in ("r1", "r2"))
    assert first == again and {r["model"] for r in first} == {"random-action"}
    assert [r["return"] for r in first] != [r["return"] for r in rows]
    # the test initial states are other initial states
    reference_sweep.main([*common, "--episode-set", "test", "--out", str(tmp_path / "t")])
    test = read_csv(tmp_path / "t" / "zero-action.csv")
    assert {r["episode_set"] for r in test} == {"test"}
    assert not {r["return"] for r in test} & {r["return"] for r in rows}
    for bad in (["--episodes", "0"], ["--policy", "noise"], ["--episode-set", "val"]):
        with pytest.raises(SystemExit):
            reference_sweep.main(["--out", str(tmp_path), *bad])


def test_choose_arm_applies_the_stated_rule(tmp_path):
    import choose_arm

    from torchrl_tawm.records import read_csv, write_csv

    dev = read_csv(EXAMPLES.parent / "results/dmc-cartpole-swingup/dev-seeds/sweep.csv")
    per_episode = [r for r in dev if r["model"] == "tawm-euler" and int(r["seed"]) in (0, 1)]

    def arm(name, shift, seeds=(0, 1)):
        return [
            {**r, "model": name, "time_avg_reward": float(r["time_avg_reward"]) + shift}
            for r in per_episode
            if int(r["seed"]) in seeds
        ]

    # a fixed-Δt model far ahead is not a candidate; an arm ahead by less than the margin loses
    # to the default, one ahead by more wins
    write_csv(dev + arm("close", 0.005) + arm("far", 0.01), tmp_path / "a.csv")
    out = tmp_path / "choice.md"
    args = ["--seeds", "0", "1", "--default", "tawm-euler", "--margin", "0.0074", "--out", str(out)]
    base = choose_arm.scores(dev, [0, 1])
    assert list(base) == ["tawm-euler"]  # the baselines (role fixed-dt) do not compete
    table = choose_arm.scores(read_csv(tmp_path / "a.csv"), [0, 1])
    for dt, value in table["tawm-euler"].items():
        assert table["far"][dt] == pytest.approx(value + 0.01)
    assert choose_arm.choose(table, "tawm-euler", 0.0074) == "far"
    assert choose_arm.choose(table, "tawm-euler", 0.02) == "tawm-euler"
    del table["far"]
    assert choose_arm.choose(table, "tawm-euler", 0.0074) == "tawm-euler"
    choose_arm.main([str(tmp_path / "a.csv"), *args])
    text = out.read_text()
    assert text.startswith("# The choice: `far`") and "| close |" in text
    # a candidate short of a seed is refused, not averaged over what it has
    write_csv(dev + arm("short", 1.0, seeds=(0,)), tmp_path / "b.csv")
    with pytest.raises(ValueError, match="'short' has no rows at Δt 0.01 for seeds \\[1\\]"):
        choose_arm.main([str(tmp_path / "b.csv"), *args])
    with pytest.raises(ValueError, match="--default 'tawm' is not among"):
        choose_arm.choose(table, "tawm", 0.0074)
    # the same model under two settings competes by tag
    write_csv(arm("tawm-euler", 0.02), tmp_path / "c.csv")
    choose_arm.main(
        [f"other={tmp_path / 'c.csv'}", f"paper={tmp_path / 'a.csv'}", "--seeds", "0", "1",
         "--default", "tawm-euler@paper", "--margin", "0.0074", "--out", str(out)]
    )  # fmt: skip
    text = out.read_text()
    assert text.startswith("# The choice: `tawm-euler@other`") and "| far@paper |" in text


def test_timing_report_sets_the_conditions_side_by_side(tmp_path):
    from timing_report import main as timing_report

    from torchrl_tawm import write_csv

    # two models, two seeds, two Δt; each condition moves the first model's mean by its value
    def rows(shift):
        return [
            {"model": model, "role": role, "integrator": "euler", "seed": seed, "dt": dt,
             "episode": episode, "return": 0.0, "time_avg_reward": base - shift + 0.01 * seed,
             "success": "", "steps": 10, "episode_set": "dev"}
            for model, role, base in (("tawm", "time-aware", -1.0), ("baseline", "fixed-dt", -2.0))
            for seed in (0, 1) for dt in (0.05, 0.1) for episode in range(2)
        ]  # fmt: skip

    for name, shift in (("nominal", 0.0), ("jitter0.25", 0.25), ("latency0.5", 0.5)):
        write_csv(rows(shift), tmp_path / "study" / name / "sweep.csv")
    write_csv(rows(9.0), tmp_path / "study" / "train" / "sweep.csv")  # not a condition
    timing_report([str(tmp_path / "study"), "--commit", "abc1234", "--wall-time", "10"])
    report = (tmp_path / "study" / "timing.md").read_text()
    assert report.startswith(
        "# Pendulum-v1: deployment timing\n\nCommand: `python studies/tools/timing_report.py "
    )
    assert "Commit: `abc1234`. Wall time: 10 s." in report
    assert "| model | nominal | jitter0.25 | latency0.5 |" in report
    # seed means -1.0 and -0.99 at the nominal condition: -0.995 over n = 2 seeds
    assert "| tawm | -0.995 ± " in report and "-1.495 ± " in report and "(n=2)" in report
    assert report.count("## Δt = ") == 2 and "-10.000" not in report  # train/ is left out
    assert (tmp_path / "study" / "timing.png").stat().st_size > 10_000
    write_csv(rows(0.0), tmp_path / "study" / "odd" / "sweep.csv")
    with pytest.raises(ValueError, match="odd is not a condition folder"):
        timing_report([str(tmp_path / "study")])


def test_plan_probe_world_rewards_replay_each_sequence_from_the_saved_state():
    from pde_plan_probe import world_rewards
    from tensordict import TensorDict

    from torchrl_tawm.envs.pde import make_pde_env

    def started():  # two Wave states one forced decision in, built the same way each time
        env = make_pde_env("wave", num_envs=2, seed=0)
        env.reset()
        env.step(TensorDict({"action": torch.full((2, 8), 0.5)}, [2]))
        return env

    actions = torch.rand(2, 3, 2, 8, generator=torch.Generator().manual_seed(0)) * 2 - 1
    twin = make_pde_env("wave", num_envs=2, seed=1)
    twin.reset()
    got = world_rewards(twin, started().simulator_state(), actions, 0.9)
    for k in range(2):
        env, expected = started(), torch.zeros(2)
        for index in range(3):
            step = env.step(TensorDict({"action": actions[:, index, k]}, [2]))
            expected += 0.9**index * step["next", "reward"].reshape(-1)
        torch.testing.assert_close(got[:, k], expected)
    assert not torch.equal(got[:, 0], got[:, 1])


def test_plan_probe_scores_a_trained_pde_planner_and_its_data(tmp_path):
    import pde_plan_probe
    from recipe.training import TrainingRun

    from torchrl_tawm import read_csv

    for model in ("tawm-euler", "baseline"):
        TrainingRun(
            compose_cfg("env=pde-wave", f"model={model}", "total_steps=60", "seed_steps=40",
                        "seed_updates=2", f"run_dir={tmp_path / model}")
        ).run()  # fmt: skip
    with pytest.raises(ValueError, match="fixed-Δt model"):
        pde_plan_probe.probe(str(tmp_path / "baseline"), 0.2, episodes=1, seed=0)
    pde_plan_probe.main(
        [str(tmp_path / "tawm-euler"), str(tmp_path / "baseline"), "--out", str(tmp_path / "out"),
         "--dts", "0.1", "1.0", "--episodes", "2"]
    )  # fmt: skip
    rows = read_csv(tmp_path / "out" / "plan_probe.csv")
    # TAWM at both Δt; the fixed-Δt model at its own 0.1 s only; 2 episodes of 100 decisions
    assert [(r["model"], r["dt"]) for r in rows] == [
        ("tawm-euler", "0.1"), ("tawm-euler", "1.0"), ("baseline", "0.1")
    ]  # fmt: skip
    assert {r["decisions"] for r in rows} == {"200"}
    for row in rows:
        for field in ("model_prefers_zero", "model_reward_prefers_zero", "world_prefers_zero"):
            assert 0.0 <= float(row[field]) <= 1.0
        assert 0.0 < float(row["action_rms"]) <= 1.0
        assert float(row["world_reward_zero"]) < 0  # a cost: −(xᵀx + aᵀa)
    data = read_csv(tmp_path / "out" / "plan_probe_data.csv")
    assert [(r["model"], r["transitions"]) for r in data] == [
        ("tawm-euler", "60"),
        ("baseline", "60"),
    ]
    for row in data:
        assert 0 < float(row["smallest_action_rms"]) <= float(row["action_rms"]) <= 1.0
    table = (tmp_path / "out" / "plan_probe.md").read_text()
    assert "| tawm-euler | 1 | 1 |" in table and "| baseline | 60 |" in table and "Commit:" in table
    assert (tmp_path / "out" / "plan_probe.png").stat().st_size > 0


def test_latency_model_error_scores_both_ways_on_late_command_data(tmp_path):
    import latency_model_error
    from recipe.training import TrainingRun

    from torchrl_tawm import read_csv

    TrainingRun(
        compose_cfg("total_steps=60", "progress=false", f"run_dir={tmp_path / 'run'}")
    ).run()
    latency_model_error.main(
        [str(tmp_path / "run"), "--out", str(tmp_path / "out"), "--dt", "0.1",
         "--fractions", "0.5", "--episodes", "1"]
    )  # fmt: skip
    rows = read_csv(tmp_path / "out" / "latency_model_error.csv")
    assert [r["way"] for r in rows] == list(latency_model_error.WAYS)
    # 2-s episodes at 0.1 s: 20 transitions, 18 sub-trajectories of the tiny preset's 3
    assert {r["slices"] for r in rows} == {"18"} and {r["latency_fraction"] for r in rows} == {
        "0.5"
    }
    one, two = (float(r["consistency"]) for r in rows)
    assert one > 0 and two > 0 and one != two
    table = (tmp_path / "out" / "latency_model_error.md").read_text()
    assert "| tawm-euler | 0.5 | two phases |" in table and "Commit:" in table


def _sweep_csv(path, values):
    """A sweep CSV of model m: ``values[(seed, dt)]`` the time-averaged rewards of its episodes."""
    import csv

    with path.open("w", newline="") as file:
        writer = csv.DictWriter(
            file, fieldnames=["model", "seed", "dt", "episode", "time_avg_reward"]
        )
        writer.writeheader()
        for (seed, dt), rewards in values.items():
            for episode, reward in enumerate(rewards):
                writer.writerow(
                    {
                        "model": "m",
                        "seed": seed,
                        "dt": dt,
                        "episode": episode,
                        "time_avg_reward": reward,
                    }
                )


def test_paired_arms_judges_the_seed_paired_difference_within_the_margin(tmp_path):
    from paired_arms import compare, main

    solo = {(s, dt): [-1.0 - s, -2.0 - s] for s in range(4) for dt in (0.05, 0.1)}
    # at 0.05 s each seed moves by 0.01 (within 0.1); at 0.1 s by 0.5 on average (not within)
    batched = {
        (s, dt): [r + (0.01 * (-1) ** s if dt == 0.05 else 0.5 + 0.05 * s) for r in rewards]
        for (s, dt), rewards in solo.items()
    }
    _sweep_csv(tmp_path / "a.csv", solo)
    _sweep_csv(tmp_path / "b.csv", batched)
    rows = {
        row["dt"]: row
        for row in compare(tmp_path / "a.csv", tmp_path / "b.csv", "time_avg_reward", 0.1)
    }
    assert rows[0.05]["shown"] and not rows[0.1]["shown"]
    assert rows[0.1]["difference"] == pytest.approx(0.575)
    assert rows[0.05]["seeds"] == 4
    main(
        [
            str(tmp_path / "a.csv"),
            str(tmp_path / "b.csv"),
            "--margin",
            "0.1",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    report = (tmp_path / "out" / "paired.md").read_text()
    assert (
        "1 of 2 claims not shown (2 claims; unit: training seed, n=4;" in report
        and (tmp_path / "out" / "paired.png").stat().st_size > 0
    )
    # sweeps of other seeds are not paired
    _sweep_csv(tmp_path / "c.csv", {(s + 1, dt): r for (s, dt), r in solo.items()})
    with pytest.raises(ValueError, match="other seeds or episodes"):
        compare(tmp_path / "a.csv", tmp_path / "c.csv", "time_avg_reward", 0.1)
    with pytest.raises(ValueError, match="margin must be positive"):
        compare(tmp_path / "a.csv", tmp_path / "b.csv", "time_avg_reward", 0.0)


def test_merge_sweeps_judges_the_designs_claims_alone(tmp_path):
    import merge_sweeps
    from design import EXAMPLE

    from torchrl_tawm import write_csv

    rows = [
        dict(model=m, role=r, integrator="", seed=s, dt=dt, episode=e, return_=0.0,
             time_avg_reward=-1.0 + off * (1 + 0.1 * s) + 0.01 * e, steps=10)
        for m, r, off in (("tawm-euler", "time-aware", 0.2), ("baseline-adjusted", "fixed-dt", 0.0))
        for s in (200, 201, 202) for dt in (0.05, 0.1) for e in range(3)
    ]  # fmt: skip
    write_csv(rows, tmp_path / "a.csv")
    (tmp_path / "design.yaml").write_text(EXAMPLE)
    merge_sweeps.main(
        [
            str(tmp_path / "a.csv"),
            "--out",
            str(tmp_path / "m"),
            "--design",
            str(tmp_path / "design.yaml"),
        ]
    )
    report = (tmp_path / "m" / "sweep.md").read_text()
    # the rows allow two claims (0.05 and 0.1 s); the design states one
    assert "every claim shown (1 claim;" in report
    assert "1 comparisons outside the stated family not judged" in report
    assert (
        f"Claims: the 1 stated in {tmp_path / 'design.yaml'} (not committed), judged alone."
        in report
    )
    with pytest.raises(SystemExit):  # a design of another task
        merge_sweeps.main(
            [str(tmp_path / "a.csv"), "--out", str(tmp_path / "x"), "--env", "pde-wave",
             "--design", str(tmp_path / "design.yaml")]
        )  # fmt: skip


@pytest.mark.parametrize(
    "change, match",
    [
        (("margin: 0.118", "margin: 0.2"), "not the env config's 0.118"),
        (("training_seeds: [200, 201, 202]", "training_seeds: [100, 101]"), "in no test set"),
        (("  - [tawm-euler, baseline-adjusted, 0.1]", "  - [tawm-euler, baseline-adjusted, 0.2]"),
         "among eval_dts"),
        (("budgets: {steps: 8000}\n", ""), r"missing \['budgets'\]"),
        (("episode_set: final", "episode_set: dev"), "is development"),
        (("episode_set: final", "episode_set: heldout"), "episode_set must be one of"),
        (("  - [tawm-euler, baseline-adjusted, 0.1]", "  - [tawm-euler, baseline-adjusted, 0.1, fewer]"),
         "fewer-decisions"),
    ],
)  # fmt: skip
def test_a_design_that_disagrees_with_the_configs_or_the_ledger_is_refused(tmp_path, change, match):
    from design import EXAMPLE, family, load_design

    (tmp_path / "design.yaml").write_text(EXAMPLE)
    assert family(load_design(tmp_path / "design.yaml")) == [
        ("tawm-euler", "baseline-adjusted", 0.1, "")
    ]
    decisions = EXAMPLE + "  - [tawm-euler, baseline-adjusted, 0.1, fewer-decisions]\n"
    (tmp_path / "decisions.yaml").write_text(decisions)
    assert family(load_design(tmp_path / "decisions.yaml"))[1] == (
        "tawm-euler",
        "baseline-adjusted",
        0.1,
        "fewer-decisions",
    )
    (tmp_path / "bad.yaml").write_text(EXAMPLE.replace(*change))
    with pytest.raises(ValueError, match=match):
        load_design(tmp_path / "bad.yaml")


def test_a_design_keeps_the_margin_its_env_config_stated_when_it_was_committed(tmp_path):
    # walker's development study measured the margin its env config states since: its design,
    # committed before with 0, still loads; the same design written today must state today's
    import yaml
    from design import first_commit, load_design, margin_when_stated
    from helpers import STUDIES
    from recipe.config import compose_config, env_margin

    path = STUDIES / "dmc-walker-walk" / "dev-seeds" / "design.yaml"
    design = yaml.safe_load(path.read_text())
    today = env_margin(compose_config(["env=dmc-walker-walk"]).env)
    assert design["margin"] == 0.0 and today > 0
    assert margin_when_stated(path, design) == (0.0, f"at {first_commit(path)[:7]}")
    assert load_design(path)["margin"] == 0.0
    (tmp_path / "design.yaml").write_text(path.read_text())
    with pytest.raises(ValueError, match=f"not the env config's {today} today"):
        load_design(tmp_path / "design.yaml")
    stated = path.read_text().replace("margin: 0.0\n", f"margin: {today}\n")
    (tmp_path / "design.yaml").write_text(stated)
    assert load_design(tmp_path / "design.yaml")["margin"] == today
    overridden = stated.replace("overrides: []", "overrides: [env.margin=0.01]")
    (tmp_path / "design.yaml").write_text(overridden)
    with pytest.raises(ValueError, match="not the env config's 0.01 today"):
        load_design(tmp_path / "design.yaml")


def test_every_design_is_committed_before_the_records_it_judges():
    from design import committed_before, load_design
    from helpers import STUDIES

    for path in sorted(STUDIES.rglob("design.yaml")):
        load_design(path)
        records = EXAMPLES.parent / "results" / path.parent.relative_to(STUDIES)
        for sweep in sorted(records.rglob("sweep.csv")):
            assert committed_before(path, sweep), f"{path} was committed after {sweep}"


def test_committed_before_reads_the_order_from_git():
    from design import committed_before

    # batched-vs-solo's design (its script's header) landed before its records, not after
    design = "studies/pendulum/batched-vs-solo/study.sh"
    records = "results/pendulum/batched-vs-solo/paired.md"
    assert committed_before(design, records)
    assert not committed_before(records, design)
    assert not committed_before("studies/no/such/design.yaml", records)


def test_budgets_report_sets_each_budgets_verdict_side_by_side(tmp_path):
    import budgets_report

    from torchrl_tawm import write_csv

    def sweep(path, gain):
        rows = [
            dict(model=m, role=r, integrator="", seed=s, dt=dt, episode=e, return_=0.0,
                 time_avg_reward=-1.0 + (gain if m == "tawm-euler" else 0.0) * (1 + 0.1 * s)
                 + 0.01 * e, steps=10)
            for m, r in (("tawm-euler", "time-aware"), ("baseline-adjusted", "fixed-dt"))
            for s in (0, 1, 2) for dt in (0.05, 0.1) for e in range(3)
        ]  # fmt: skip
        write_csv(rows, path)
        return str(path)

    # TAWM ahead at equal steps, behind at equal time with one update per step
    steps, time_1 = sweep(tmp_path / "steps.csv", 0.2), sweep(tmp_path / "time.csv", -0.5)
    budgets_report.main(
        [
            f"equal steps={steps}",
            f"equal time, one update per step={time_1}",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    report = (tmp_path / "o" / "budgets.md").read_text()
    assert (
        "| Δt (s) | candidate | baseline | equal steps (tawm-euler) | "
        "equal time, one update per step (tawm-euler) |" in report
    )
    (row,) = [line for line in report.splitlines() if line.startswith("| 0.1 |")]
    assert "| +0.220 [+0.170, +0.270] shown | -0.550 [-0.674, -0.426] not shown |" in row
    assert "- equal steps (a family of its own): every claim shown" in report
    assert (
        "- equal time, one update per step (a family of its own): 2 of 2 claims not shown" in report
    )
    with pytest.raises(SystemExit):
        budgets_report.main([f"no-path={''}", "--out", str(tmp_path / "x")])
    with pytest.raises(ValueError, match="its own label"):
        budgets_report.judge([("a", tmp_path / "steps.csv")] * 2, 0.05, 0.118)


def test_merge_sweeps_judges_the_time_aware_model_against_each_specialist(tmp_path):
    import merge_sweeps

    from torchrl_tawm import write_csv

    rows = [
        dict(model=m, role=r, integrator="", seed=s, dt=dt, episode=e, return_=0.0,
             time_avg_reward=-1.0 + off + 0.01 * e + 0.01 * s, steps=10)
        for m, r, off in (("tawm-euler", "time-aware", 0.2), ("baseline-adjusted", "fixed-dt", 0.0),
                          ("oracle-dt0.1", "reference", 0.19))
        for s in (0, 1, 2) for dt in (0.05, 0.1) for e in range(3)
    ]  # fmt: skip
    write_csv(rows, tmp_path / "a.csv")
    merge_sweeps.main(
        [str(tmp_path / "a.csv"), "--out", str(tmp_path / "m"), "--specialist", "oracle-dt0.1=0.1"]
    )
    report = (tmp_path / "m" / "sweep.md").read_text()
    assert "| 0.1 (specialist) | tawm-euler | oracle-dt0.1 | +0.010 |" in report
    assert "Best single fixed-Δt model over the sweep: oracle-dt0.1 (mean time_avg_reward" in report
    assert "every claim shown (3 claims;" in report
    with pytest.raises(SystemExit):
        merge_sweeps.main(
            [str(tmp_path / "a.csv"), "--out", str(tmp_path / "x"), "--specialist", "oracle"]
        )


def test_budgets_report_aligns_one_arm_per_budget_by_baseline_and_dt(tmp_path):
    import budgets_report

    from torchrl_tawm import write_csv

    for name, gain in (("tawm-euler", 0.2), ("tawm-euler-time-matched", -0.5)):
        write_csv(
            [
                dict(
                    model=m,
                    role=r,
                    integrator="",
                    seed=s,
                    dt=0.1,
                    episode=e,
                    return_=0.0,
                    time_avg_reward=-1.0 + (gain if r == "time-aware" else 0.0) + 0.01 * e * s,
                    steps=10,
                )
                for m, r in ((name, "time-aware"), ("baseline-adjusted", "fixed-dt"))
                for s in (0, 1, 2)
                for e in range(3)
            ],  # fmt: skip
            tmp_path / f"{name}.csv",
        )
    budgets_report.main(
        [f"equal steps={tmp_path / 'tawm-euler.csv'}",
         f"equal time={tmp_path / 'tawm-euler-time-matched.csv'}", "--out", str(tmp_path / "o")]
    )  # fmt: skip
    report = (tmp_path / "o" / "budgets.md").read_text()
    assert "| equal steps (tawm-euler) | equal time (tawm-euler-time-matched) |" in report
    (row,) = [line for line in report.splitlines() if line.startswith("| 0.1 |")]
    assert row.startswith("| 0.1 | each budget's | baseline-adjusted | +0.200")
    assert row.endswith("not shown |")


def test_budgets_report_reads_each_budgets_arm_from_one_merged_sweep(tmp_path):
    import budgets_report

    from torchrl_tawm import read_csv, write_csv

    rows = [
        dict(model=m, role=r, integrator="", seed=s, dt=0.1, episode=e, return_=0.0,
             time_avg_reward=-1.0 + gain + 0.01 * e * s, steps=10)
        for m, r, gain in (("tawm-euler", "time-aware", 0.2), ("tawm-euler-time-matched", "time-aware", -0.5),
                           ("baseline-adjusted", "fixed-dt", 0.0))
        for s in (0, 1, 2) for e in range(3)
    ]  # fmt: skip
    write_csv(rows, tmp_path / "all.csv")
    merged = tmp_path / "all.csv"
    judged, said = budgets_report.judge(
        [("steps", merged, "tawm-euler"), ("time", merged, "tawm-euler-time-matched")], 0.05, 0.118
    )
    assert [[c.candidate for c in claims] for _, claims in judged] == [
        ["tawm-euler"],
        ["tawm-euler-time-matched"],
    ]
    # one sweep: one family, Holm over both budgets' claims
    assert said == [s for s in said if s.startswith("one family over the budgets: ")]
    assert "Holm over 2 claims" in said[0]
    assert len(read_csv(merged)) == len(rows)
    with pytest.raises(ValueError, match="holds no time-aware 'tawm-rk4'"):
        budgets_report.judge([("x", merged, "tawm-rk4")], 0.05, 0.118)


def test_aggregate_report_scores_every_cell_in_margins_across_tasks(tmp_path):
    import aggregate_report

    from torchrl_tawm import write_csv

    def sweep(path, gain, dts):
        rows = [
            dict(model=m, role=r, integrator="", seed=s, dt=dt, episode=e, return_=0.0,
                 time_avg_reward=-1.0 + (gain * (1 + 0.1 * s) if r == "time-aware" else 0.0)
                 + 0.01 * e, steps=10)
            for m, r in (("tawm-euler", "time-aware"), ("baseline-repeat", "fixed-dt"))
            for s in (0, 1, 2, 3) for dt in dts for e in range(3)
        ]  # fmt: skip
        write_csv(rows, path)
        return path

    # Pendulum's margin 0.118: a gain of 0.118 scores about one margin; Wave's (18.9417) is huge
    pendulum = sweep(tmp_path / "p.csv", 0.118, (0.05, 0.1))
    wave = sweep(tmp_path / "w.csv", 18.9417, (0.1,))
    found = aggregate_report.cells(
        [("pendulum", pendulum), ("pde-wave", wave)], "tawm-euler", "baseline-repeat"
    )
    assert sorted(found) == [("pde-wave", 0.1), ("pendulum", 0.05), ("pendulum", 0.1)]
    assert found[("pendulum", 0.1)]["scores"] == pytest.approx([1.0, 1.1, 1.2, 1.3])
    aggregate_report.main(
        [f"pendulum={pendulum}", f"pde-wave={wave}", "--candidate", "tawm-euler",
         "--baseline", "baseline-repeat", "--reps", "500", "--out", str(tmp_path / "o")]
    )  # fmt: skip
    report = (tmp_path / "o" / "aggregate.md").read_text()
    assert "interquartile mean of the scores: +1.150" in report
    assert (
        "probability of improvement (a seed of tawm-euler above a seed of baseline-repeat in the same cell): 1.000"
        in report
    )
    assert "| pendulum | 0.1 | 4 | +1.150 |" in report
    with pytest.raises(ValueError, match="no paired rows"):
        aggregate_report.cells([("pendulum", pendulum)], "tawm-rk4", "baseline-repeat")


def test_dt_max_compare_judges_each_proposer_against_the_candidates_sweeps(tmp_path):
    import dt_max_compare
    from design import EXAMPLE

    from torchrl_tawm import write_csv

    design = (
        EXAMPLE.replace(
            "arms: {tawm-euler: tawm-euler, baseline: baseline}",
            "arms: {tawm-euler: tawm-euler, tawm-euler-dt-max0.4: tawm-euler-dt-max0.4, "
            "baseline: baseline}",
        )
        + "  - [tawm-euler-dt-max0.4, baseline-adjusted, 0.1]\n"
    )
    (tmp_path / "design.yaml").write_text(design)
    # both candidates clearly above at 0.1 s (one claim each): the tie goes to the higher mean
    rows = [
        dict(model=m, role=r, seed=s, dt=dt, episode=e,
             time_avg_reward=-1.0 + off * (1 + 0.1 * s) + 0.01 * e)
        for m, r, off in (("tawm-euler", "time-aware", 0.2), ("tawm-euler-dt-max0.4", "time-aware", 0.3),
                          ("baseline-adjusted", "fixed-dt", 0.0))
        for s in (200, 201, 202) for dt in (0.05, 0.1) for e in range(3)
    ]  # fmt: skip
    write_csv(rows, tmp_path / "sweep.csv")

    def reports(proposer, values):
        folders = []
        for i, value in enumerate(values):
            folder = tmp_path / f"{proposer}{i}"
            folder.mkdir()
            (folder / dt_max_compare.REPORTS[proposer]).write_text(
                f"# report\n\n| table |\n\nProposed Δt_max: {value:g} s (why).\n"
            )
            folders.append(str(folder))
        return folders

    argv = ["--design", str(tmp_path / "design.yaml"), "--sweep", str(tmp_path / "sweep.csv"),
            "--probes", *reports("probe", [0.2, 0.4, 0.4]),
            "--bandits", *reports("bandit", [0.2, 0.2, 0.8]), "--out", str(tmp_path / "c.md")]  # fmt: skip
    assert dt_max_compare.main(argv) == "probe"
    report = (tmp_path / "c.md").read_text()
    assert "| tawm-euler-dt-max0.4 | 0.4 | 1 of 1 |" in report.split("| tawm-euler | 0.2 |")[0]
    assert "Best candidate: tawm-euler-dt-max0.4." in report
    assert "| probe | 0.2, 0.4, 0.4 | 0.4 | 0.00 |" in report
    assert "| bandit | 0.2, 0.2, 0.8 | 0.2 | 1.00 |" in report
    # a tie in octaves goes to the probe; a bandit nearer the best is chosen
    table, summary, best, chosen = dt_max_compare.compare(
        dt_max_compare.load_design(tmp_path / "design.yaml"),
        rows,
        {"probe": [0.1], "bandit": [0.4]},
    )
    assert (best, chosen, summary["probe"]["octaves"]) == ("tawm-euler-dt-max0.4", "bandit", 2.0)
    assert (
        dt_max_compare.compare(
            dt_max_compare.load_design(tmp_path / "design.yaml"),
            rows,
            {"probe": [0.8], "bandit": [0.2]},
        )[3]
        == "probe"
    )
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "bandit.md").write_text("# a bandit still pulling\n")
    with pytest.raises(ValueError, match="states no 'Proposed"):
        dt_max_compare.read_proposal(tmp_path / "bad", "bandit")
    with pytest.raises(FileNotFoundError, match="examples/dt_max.py"):
        dt_max_compare.read_proposal(tmp_path / "bad", "probe")
