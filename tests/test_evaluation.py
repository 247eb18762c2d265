import math

import pytest
import torch
from scipy import stats
from tensordict import TensorDict
from torchrl.collectors import RandomPolicy
from torchrl.envs import GymEnv, SerialEnv, TransformedEnv

from torchrl_tawm import FixedDt, VariableDtTransform, read_csv, write_csv
from torchrl_tawm.episodes import run_episodes
from torchrl_tawm.evaluation import SweepAgent, dt_sweep
from torchrl_tawm.report import (
    markdown_table,
    paired_difference,
    plot_sweep,
    summarize,
)
from torchrl_tawm.stats import confidence_interval


def make_env(dt, seed, num_envs=2):
    def worker():
        return TransformedEnv(
            GymEnv("Pendulum-v1", max_episode_steps=10_000),
            VariableDtTransform(FixedDt(dt), max_time=1.0),
        )

    env = SerialEnv(num_envs, worker)
    env.set_seed(seed)
    return env


def test_confidence_interval_matches_student_t():
    values = [1.0, 2.0, 4.0, 7.0]
    mean, half, n = confidence_interval(values)
    assert n == 4 and mean == pytest.approx(3.5)
    expected = stats.t.ppf(0.975, 3) * stats.sem(values)
    assert half == pytest.approx(expected)
    assert math.isnan(confidence_interval([2.0])[1])
    with pytest.raises(ValueError):
        confidence_interval([])


def test_sweep_records_csv_plot(tmp_path):
    env0 = make_env(0.05, 0)
    policy = RandomPolicy(env0.full_action_spec)
    env0.close()
    agents = [SweepAgent("random", lambda dt: policy, "none", 0, role="reference")]
    # 3 episodes with 2 environments side by side: the second batch contributes one episode
    records = dt_sweep(
        make_env, agents, [0.05, 0.1], episodes=3, max_steps=lambda dt: 1000, progress=False,
        episode_set="test",
    )  # fmt: skip
    assert len(records) == 6
    by_dt = {dt: [r for r in records if r.dt == dt] for dt in (0.05, 0.1)}
    assert [r.steps for r in by_dt[0.05]] == [20, 20, 20]
    assert [r.steps for r in by_dt[0.1]] == [10, 10, 10]
    for r in records:
        assert r.time_avg_reward == pytest.approx(r.return_ / r.steps)
    csv_path = write_csv(records, tmp_path / "sweep.csv")
    rows = read_csv(csv_path)
    assert len(rows) == 6 and set(rows[0]) >= {"model", "dt", "return", "time_avg_reward", "seed"}
    assert {(row["role"], row["episode_set"]) for row in rows} == {("reference", "test")}
    summary = summarize(rows)
    assert [s["n"] for s in summary] == [3, 3]
    values = [r.time_avg_reward for r in by_dt[0.1]]
    assert summary[1]["ci95"] == pytest.approx(confidence_interval(values)[1])
    png = plot_sweep(rows, tmp_path / "sweep.png", train_dt=0.05)
    assert png.stat().st_size > 10_000
    table = markdown_table(rows)
    assert "| 0.05 |" in table and "(n=3)" in table


def test_episode_ends_at_first_done():
    env = make_env(0.1, 0, num_envs=1)
    results = run_episodes(env, RandomPolicy(env.full_action_spec), max_steps=50)
    env.close()
    # max_time=1.0 at 0.1 s: 10 decisions; Pendulum has no success entry
    assert len(results) == 1 and results[0]["steps"] == 10
    assert "success" not in results[0]


def test_action_rms_is_over_the_episodes_own_steps():
    # episodes of 5 decisions (0.2 s for 1 s) rolled for 8 steps: the steps after the end do
    # not count, and a policy that answers 0.1 k at its k-th call gives sqrt(mean((0.1 k)^2))
    env = make_env(0.2, 0, num_envs=2)
    calls = [0]

    def policy(td):
        calls[0] += 1
        action = torch.full(td.shape + env.action_spec.shape[-1:], 0.1 * calls[0])
        td["action"] = action if calls[0] < 6 else action + 1.0  # past the end: must not count
        return td

    results = run_episodes(env, policy, max_steps=8)
    env.close()
    expected = math.sqrt(sum((0.1 * k) ** 2 for k in range(1, 6)) / 5)
    assert [r["steps"] for r in results] == [5, 5]
    assert [r["action_rms"] for r in results] == pytest.approx([expected, expected])


def test_report_tabulates_action_rms_only_where_recorded(tmp_path):
    from torchrl_tawm.report import write_report

    rows = [
        {
            "model": m,
            "role": r,
            "seed": 0,
            "dt": dt,
            "episode": e,
            "time_avg_reward": -1.0 + e,
            "action_rms": 0.25 * (1 + e) if m == "tawm" else None,
        }
        for m, r in (("tawm", "time-aware"), ("base", "fixed-dt"))
        for dt in (0.1, 0.2)
        for e in range(3)
    ]
    write_report(rows, tmp_path / "with", title="t", train_dt=0.1, echo=False)
    text = (tmp_path / "with" / "sweep.md").read_text()
    assert "How hard each model acts" in text and "| 0.1 | 0.500 ± " in text
    assert read_csv(tmp_path / "with" / "sweep.csv")[0]["action_rms"] == "0.25"
    for row in rows:
        row.pop("action_rms")
    write_report(rows, tmp_path / "without", title="t", train_dt=0.1, echo=False)
    assert "How hard" not in (tmp_path / "without" / "sweep.md").read_text()


def test_bad_sweep_arguments():
    with pytest.raises(ValueError, match="episodes must be at least 1"):
        dt_sweep(make_env, [], [0.05], episodes=0, max_steps=10)
    with pytest.raises(ValueError, match="eval_dts must hold"):
        dt_sweep(make_env, [], [], episodes=1, max_steps=10)


def test_paired_difference_matches_episodes_and_uses_their_n():
    rows = []
    for seed in (0, 1):
        for episode in range(4):
            start = -0.1 * episode - seed  # the initial state's share, common to both models
            rows.append(
                dict(
                    model="tawm",
                    seed=seed,
                    dt=0.1,
                    episode=episode,
                    time_avg_reward=start + 0.02 * episode,
                )
            )
            rows.append(
                dict(model="base", seed=seed, dt=0.1, episode=episode, time_avg_reward=start)
            )
    rows.append(dict(model="tawm", seed=2, dt=0.1, episode=0, time_avg_reward=5.0))  # unmatched
    rows.append(dict(model="base", seed=0, dt=0.2, episode=0, time_avg_reward=-9.0))  # other Δt
    d = paired_difference(rows, "tawm", "base", 0.1, unit="episode")
    diffs = [0.02 * e for _ in (0, 1) for e in range(4)]
    mean = sum(diffs) / 8
    half = stats.t.ppf(0.975, 7) * stats.tstd(diffs) / math.sqrt(8)
    assert d["n"] == 8 and d["unit"] == "episode"
    assert d["mean"] == pytest.approx(mean) and d["ci95"] == pytest.approx(half)
    # two training seeds: by default each seed's mean difference is one observation
    by_seed = paired_difference(rows, "tawm", "base", 0.1)
    assert (by_seed["n"], by_seed["unit"]) == (2, "seed")
    assert by_seed["mean"] == pytest.approx(mean) and by_seed["ci95"] == pytest.approx(0.0)
    assert paired_difference(rows, "tawm", "base", 0.05) is None
    # a reference swept once (zero action) pairs by episode with every training seed
    once = [dict(r, model="zero", seed=0) for r in rows if r["model"] == "base" and r["seed"] == 0]
    d = paired_difference(rows + once, "tawm", "zero", 0.1, unit="episode")
    assert d["n"] == 9  # seeds 0 and 1 (4 episodes each) and seed 2's episode 0
    with pytest.raises(ValueError, match="unit must be one of"):
        paired_difference(rows, "tawm", "base", 0.1, unit="run")


def sharing_agents(policy):
    """Agents "a" and "b" that run the same policy at Δt below 0.1 s and two policies above."""
    a = SweepAgent("a", lambda dt: policy, policy_key=lambda dt: "one", role="reference")
    b = SweepAgent(
        "b",
        lambda dt: policy,
        policy_key=lambda dt: "one" if dt < 0.1 else "two",
        role="reference",
    )
    return a, b


def test_agents_sharing_a_policy_at_a_dt_run_it_once():
    made = []

    def counting_env(dt, seed):
        made.append(dt)
        return make_env(dt, seed)

    env0 = make_env(0.05, 0)
    policy = RandomPolicy(env0.full_action_spec)
    env0.close()
    # "b" runs a's policy at 0.05 s only; "c" has no key and always runs
    a, b = sharing_agents(policy)
    c = SweepAgent("c", lambda dt: policy, role="reference")
    records = dt_sweep(
        counting_env, [a, b, c], [0.05, 0.1], episodes=3, max_steps=100, progress=False
    )
    assert len(records) == 3 * 2 * 3
    # two batches of two per (agent, Δt) actually run: a at both, b at 0.1, c at both
    assert sorted(made) == [0.05] * 4 + [0.1] * 6

    def returns(name, dt):
        return [r.return_ for r in records if r.model == name and r.dt == dt]

    assert returns("b", 0.05) == returns("a", 0.05)
    assert [r.episode for r in records if r.model == "b" and r.dt == 0.05] == [0, 1, 2]
    # c ran its own episodes, from the same seeds: the same random actions
    assert returns("c", 0.05) == returns("a", 0.05)


def test_sweep_is_seeded_and_leaves_the_global_generator_alone():
    env0 = make_env(0.05, 0)
    policy = RandomPolicy(env0.full_action_spec)  # draws from torch's global generator
    env0.close()
    agent = SweepAgent("random", lambda dt: policy, role="reference")

    def sweep(env_seed):
        records = dt_sweep(
            make_env, [agent], [0.05, 0.1], episodes=3, max_steps=100, env_seed=env_seed,
            progress=False,
        )  # fmt: skip
        return [r.return_ for r in records]

    torch.manual_seed(1)
    state = torch.get_rng_state()
    first = sweep(0)
    assert torch.equal(torch.get_rng_state(), state)
    torch.manual_seed(2)  # another global state: the same records
    assert sweep(0) == first
    assert sweep(1) != first


def test_sweep_keeps_the_thread_count():
    # TorchRL's batched envs raise the thread count when they close; the sweep must not
    threads = torch.get_num_threads()

    def make_env(dt, seed):
        env = SerialEnv(
            2, lambda: TransformedEnv(GymEnv("Pendulum-v1"), VariableDtTransform(FixedDt(dt)))
        )
        env.set_seed(seed)
        return env

    agent = SweepAgent(
        "random", lambda dt: RandomPolicy(make_env(dt, 0).full_action_spec), role="reference"
    )
    dt_sweep(make_env, [agent], [0.1, 0.2], episodes=2, max_steps=3, progress=False)
    assert torch.get_num_threads() == threads


def test_markdown_table_of_differences_from_a_reference():
    rows = [
        dict(model=m, seed=0, dt=dt, episode=e, time_avg_reward=-1.0 * e + bonus)
        for m, bonus in (("ref", 0.0), ("better", 0.25), ("worse", -0.5))
        for dt in (0.05, 0.1)
        for e in range(3)
    ]
    rows.append(dict(model="only-005", seed=0, dt=0.05, episode=0, time_avg_reward=0.0))
    table = markdown_table(rows, reference="ref")
    lines = table.splitlines()
    assert lines[0] == "| Δt [s] | better | only-005 | worse |"
    assert lines[2] == "| 0.05 | +0.250 ± 0.000 (n=3) | +0.000 (n=1) | -0.500 ± 0.000 (n=3) |"
    assert lines[3] == "| 0.1 | +0.250 ± 0.000 (n=3) |  | -0.500 ± 0.000 (n=3) |"
    with pytest.raises(ValueError, match="reference='nope' is not among the models"):
        markdown_table(rows, reference="nope")


class RecordingBar:
    """Stands in for tqdm: keeps what the sweep asked of its progress bar."""

    def __init__(self, **kwargs):
        self.kwargs, self.n, self.closed = kwargs, 0, False

    def update(self, n=1):
        self.n += n

    def set_postfix(self, **kwargs):
        pass

    def close(self):
        self.closed = True


def test_progress_counts_the_decisions_the_sweep_runs():
    env0 = make_env(0.05, 0)
    policy = RandomPolicy(env0.full_action_spec)
    env0.close()
    # "b" shares a's episodes at 0.05 s: they are not run again and not counted again
    a, b = sharing_agents(policy)
    bars = []

    def progress(**kwargs):
        bars.append(RecordingBar(**kwargs))
        return bars[-1]

    # 3 episodes, 2 side by side, 1-s episodes: 20 decisions at 0.05 s and 10 at 0.1 s
    records = dt_sweep(
        make_env, [a, b], [0.05, 0.1], episodes=3, max_steps=lambda dt: round(1.0 / dt),
        progress=progress,
    )  # fmt: skip
    run = [r for r in records if not (r.model == "b" and r.dt == 0.05)]
    decisions = sum(r.steps for r in run)
    assert decisions == 3 * (20 + 10) + 3 * 10 and len(records) == 12
    (bar,) = bars
    assert bar.kwargs["total"] == decisions and bar.n == decisions and bar.closed
    assert bar.kwargs["unit"] == "decision" and bar.kwargs["smoothing"] == 0


def test_progress_total_is_the_decision_budget_even_when_episodes_end_early():
    env0 = make_env(0.05, 0)
    policy = RandomPolicy(env0.full_action_spec)
    env0.close()
    bars = []

    def progress(**kwargs):
        bars.append(RecordingBar(**kwargs))
        return bars[-1]

    # 1-s episodes end after 10 decisions at 0.1 s, within a budget of 25: the bar still
    # reaches its total (3 episodes x 25) when the sweep ends
    dt_sweep(
        make_env, [SweepAgent("a", lambda dt: policy, role="reference")], [0.1], episodes=3, max_steps=25,
        progress=progress,
    )  # fmt: skip
    (bar,) = bars
    assert bar.kwargs["total"] == 75 and bar.n == 75


def tiny_planner(time_aware=True):
    from types import SimpleNamespace

    from torchrl.data import Bounded, Composite, Unbounded

    from torchrl_tawm import make_tawm

    observations = dict(observation=Unbounded(3), **({"dt": Unbounded(1)} if time_aware else {}))
    specs = SimpleNamespace(
        observation_spec=Composite(**observations),
        full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))),
    )
    return make_tawm(specs, preset="tiny", time_aware=time_aware).planner


def test_time_aware_agent_is_told_the_dt():
    from torchrl_tawm.evaluation import time_aware_agent

    planner = tiny_planner()
    planner.train()
    planner.model_steps_per_action = 3
    agent = time_aware_agent("tawm-rk4", planner, integrator="rk4", seed=2)
    assert not planner.training
    assert (agent.name, agent.integrator, agent.seed, agent.policy_key) == (
        "tawm-rk4", "rk4", 2, None,
    )  # fmt: skip
    assert agent.policy_for(0.2) is planner and planner.model_steps_per_action == 1
    assert agent.role == "time-aware"
    with pytest.raises(ValueError, match="integrator must be one of .*'euler'.*got 'none'"):
        time_aware_agent("x", planner, integrator="none")
    with pytest.raises(ValueError, match="name must be a non-empty string"):
        time_aware_agent("", planner, integrator="euler")


def test_fixed_dt_agents_repeat_or_adjust_the_model_steps():
    from torchrl_tawm.evaluation import fixed_dt_agents

    planner = tiny_planner(time_aware=False)
    repeat, adjusted = fixed_dt_agents("base", planner, 0.05, seed=1)
    assert (repeat.name, adjusted.name) == ("base-repeat", "base-adjusted")
    assert repeat.integrator == adjusted.integrator == "none" and repeat.seed == 1
    assert repeat.role == adjusted.role == "fixed-dt"
    (oracle,) = fixed_dt_agents("oracle", planner, 0.1, variants=["repeat"], role="reference")
    assert oracle.role == "reference"
    with pytest.raises(ValueError, match="role must be 'fixed-dt' .* got 'time-aware'"):
        fixed_dt_agents("base", planner, 0.05, role="time-aware")
    with pytest.raises(ValueError, match=r"role must be one of \['time-aware', 'fixed-dt', 'refe"):
        SweepAgent("x", lambda dt: None, role="baseline")

    def steps(agent, dt):
        assert agent.policy_for(dt) is planner
        return planner.model_steps_per_action

    # ceil(Δt / Δt_train), where a float32 Δt a hair above a multiple counts as that multiple
    assert [steps(adjusted, dt) for dt in (0.01, 0.05, 0.1, 0.15, 0.2, 0.21)] == [1, 1, 2, 3, 4, 5]
    assert steps(adjusted, float(torch.tensor(0.1, dtype=torch.float32))) == 2
    assert steps(adjusted, 0.1 * (1 + 1e-5)) == 3
    assert [steps(repeat, dt) for dt in (0.01, 0.2)] == [1, 1]
    # the same policy at or below the training Δt, two policies above it
    assert repeat.policy_key(0.05) == adjusted.policy_key(0.05)
    assert repeat.policy_key(0.01) == adjusted.policy_key(0.01)
    assert repeat.policy_key(0.1) != adjusted.policy_key(0.1)
    (only,) = fixed_dt_agents("base", planner, 0.05, variants=["adjusted"])
    assert only.name == "base-adjusted"
    with pytest.raises(ValueError, match=r"\['repeat', 'adjusted'\].*got \['hold'\]"):
        fixed_dt_agents("base", planner, 0.05, variants=["hold"])
    with pytest.raises(ValueError, match="variants must be distinct"):
        fixed_dt_agents("base", planner, 0.05, variants=["repeat", "repeat"])
    with pytest.raises(ValueError, match="at least one"):
        fixed_dt_agents("base", planner, 0.05, variants=[])
    with pytest.raises(ValueError, match="dt_train must be finite and positive"):
        fixed_dt_agents("base", planner, 0.0)


def test_fixed_dt_agents_plan_steps_plan_further_ahead():
    from torchrl_tawm.evaluation import fixed_dt_agents

    planner = tiny_planner(time_aware=False)
    repeat, adjusted = fixed_dt_agents("base", planner, 0.05, plan_steps=2)
    assert (repeat.name, adjusted.name) == ("base-repeat-plan_steps2", "base-adjusted-plan_steps2")

    def steps(agent, dt):
        agent.policy_for(dt)
        return planner.model_steps_per_action

    # at least two model steps per planning step; more where the decision spans more
    assert [steps(adjusted, dt) for dt in (0.01, 0.05, 0.1, 0.15, 0.2)] == [2, 2, 2, 3, 4]
    assert [steps(repeat, dt) for dt in (0.01, 0.05, 0.2)] == [2, 2, 2]
    # it changes the plan: the same state planned with one and with two steps per action (the
    # reward head starts at zero, as TD-MPC2's: give it weights, so that plans have values)
    torch.manual_seed(0)
    with torch.no_grad():
        for parameter in planner.world_model.reward_head.parameters():
            parameter.normal_()
    td = TensorDict({"observation": torch.randn(4, 3)}, [4])
    (own,) = fixed_dt_agents("base", planner, 0.05, variants=["adjusted"])
    torch.manual_seed(0)
    one = own.policy_for(0.05)(td.clone())["action"]
    torch.manual_seed(0)
    two = adjusted.policy_for(0.05)(td.clone())["action"]
    assert not torch.allclose(one, two)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="plan_steps must be a positive integer"):
            fixed_dt_agents("base", planner, 0.05, plan_steps=bad)


def test_each_reporting_name_has_one_import_path():
    import torchrl_tawm.claims as claims
    import torchrl_tawm.evaluation as evaluation
    import torchrl_tawm.records as records
    import torchrl_tawm.report as report

    for name in ("FIELDS", "write_csv", "read_csv", "summarize", "markdown_table", "verdict"):
        assert not hasattr(evaluation, name), name
    for name in ("FIELDS", "write_csv", "read_csv", "NOT_SHOWN", "Verdict", "verdict"):
        assert not hasattr(report, name), name
    assert records.FIELDS[:2] == ("model", "role") and records.FIELDS[-1] == "episode_set"
    assert claims.verdict.__module__ == "torchrl_tawm.claims"


def test_report_imports_none_of_its_extras():
    # (that report.py imports nothing of the runners is tests/test_layout.py's check; the
    # package root imports both)
    import subprocess
    import sys

    code = (
        "import sys, torchrl_tawm.report; "
        "print(sorted(m for m in ('matplotlib', 'scipy') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
