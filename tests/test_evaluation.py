import math

import pytest
import torch
from scipy import stats
from torchrl.collectors import RandomPolicy
from torchrl.envs import GymEnv, SerialEnv, TransformedEnv

from torchrl_tawm import FixedDt, VariableDtTransform
from torchrl_tawm.evaluation import (
    SweepAgent,
    confidence_interval,
    dt_sweep,
    markdown_table,
    paired_difference,
    plot_sweep,
    read_csv,
    run_episodes,
    summarize,
    write_csv,
)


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
    agents = [SweepAgent("random", lambda dt: policy, "none", 0)]
    # 3 episodes with 2 environments side by side: the second batch contributes one episode
    records = dt_sweep(
        make_env, agents, [0.05, 0.1], episodes=3, max_steps=lambda dt: 1000, progress=False
    )
    assert len(records) == 6
    by_dt = {dt: [r for r in records if r.dt == dt] for dt in (0.05, 0.1)}
    assert [r.steps for r in by_dt[0.05]] == [20, 20, 20]
    assert [r.steps for r in by_dt[0.1]] == [10, 10, 10]
    for r in records:
        assert r.time_avg_reward == pytest.approx(r.return_ / r.steps)
    csv_path = write_csv(records, tmp_path / "sweep.csv")
    rows = read_csv(csv_path)
    assert len(rows) == 6 and set(rows[0]) >= {"model", "dt", "return", "time_avg_reward", "seed"}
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
    d = paired_difference(rows, "tawm", "base", 0.1)
    diffs = [0.02 * e for _ in (0, 1) for e in range(4)]
    mean = sum(diffs) / 8
    half = stats.t.ppf(0.975, 7) * stats.tstd(diffs) / math.sqrt(8)
    assert d["n"] == 8
    assert d["mean"] == pytest.approx(mean) and d["ci95"] == pytest.approx(half)
    assert paired_difference(rows, "tawm", "base", 0.05) is None


def test_agents_sharing_a_policy_at_a_dt_run_it_once():
    made = []

    def counting_env(dt, seed):
        made.append(dt)
        return make_env(dt, seed)

    env0 = make_env(0.05, 0)
    policy = RandomPolicy(env0.full_action_spec)
    env0.close()
    # "b" runs a's policy at 0.05 s only; "c" has no key and always runs
    a = SweepAgent("a", lambda dt: policy, policy_key=lambda dt: "one")
    b = SweepAgent("b", lambda dt: policy, policy_key=lambda dt: "one" if dt < 0.1 else "two")
    c = SweepAgent("c", lambda dt: policy)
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
    agent = SweepAgent("random", lambda dt: policy)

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

    agent = SweepAgent("random", lambda dt: RandomPolicy(make_env(dt, 0).full_action_spec), "none")
    dt_sweep(make_env, [agent], [0.1, 0.2], episodes=2, max_steps=3, progress=False)
    assert torch.get_num_threads() == threads


def test_markdown_table_of_differences_from_a_reference():
    from torchrl_tawm.evaluation import markdown_table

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
