import math

import metaworld  # noqa: F401  (CI installs the extra: the tests must run)
import pytest
import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from torchrl_tawm import (
    ChoiceDt,
    FixedDt,
    LogUniformDt,
    PiecewiseConstantSchedule,
    VariableDtTransform,
)
from torchrl_tawm.envs.metaworld import (
    EPISODE_DECISIONS,
    EVAL_DTS,
    PAPER_TASKS,
    MetaWorldDtAdapter,
    make_metaworld_base_env,
    make_metaworld_env,
    make_metaworld_gym_env,
    metaworld_task_id,
    simulated_time,
)

# One task runs the whole Δt grid by default; the other eight are marked slow.
FAST_TASK = "assembly"


def wrapped(task, sampler, seed=0, max_steps=EPISODE_DECISIONS):
    """The bare environment with the Δt transform and the episode limit the recipe adds."""
    env = TransformedEnv(
        make_metaworld_env(task, seed=seed), VariableDtTransform(sampler, max_steps=max_steps)
    )
    if seed is not None:
        env.set_seed(seed)  # seeds the Δt sampler too
    return env


def run_episode(env, dt):
    """One full episode at ``dt``: the rollout and the MuJoCo clock before each decision and after."""
    env.transform.set_dt(dt)
    times = []

    def policy(td):
        times.append(simulated_time(env))
        return td.set("action", env.action_spec.rand())

    td = env.rollout(10_000, policy=policy)
    times.append(simulated_time(env))
    return td, torch.tensor(times, dtype=torch.float64)


@pytest.mark.parametrize("task", PAPER_TASKS)
def test_paper_task_constructs_and_passes_check_env_specs(task):
    env = make_metaworld_env(task, seed=0)
    check_env_specs(env)
    spec = env.observation_spec
    assert "dt" not in spec.keys() and "step_count" not in spec.keys()  # the bare simulator
    assert spec["observation"].dtype == torch.float32 and spec["observation"].shape == (39,)
    assert spec["success"].dtype == torch.bool
    # The goal dimensions are bounded by the task's goal space, not low == high == 0.
    goal = spec["observation"].space
    assert (goal.high[-3:] >= goal.low[-3:]).all() and (goal.high[-3:] > goal.low[-3:]).any()
    env.close()


@pytest.mark.parametrize(
    "task",
    [pytest.param(t, marks=() if t == FAST_TASK else pytest.mark.slow) for t in PAPER_TASKS],
)
def test_full_episode_at_every_eval_dt(task):
    env = wrapped(task, LogUniformDt(0.001, 0.05))
    obs_spec = env.observation_spec["observation"]
    for dt in EVAL_DTS:
        td, times = run_episode(env, dt)
        assert td.shape == (100,), f"{task} at {dt}: {td.shape}"
        assert td["next", "truncated"][-1].item() and not td["next", "done"][:-1].any()
        assert torch.allclose(td["dt"], torch.tensor(dt, dtype=torch.float32))
        # One decision spans 10·Δt of simulated time (2 action repeats × frame skip 5).
        torch.testing.assert_close(
            times.diff(), torch.full((100,), 10 * dt, dtype=torch.float64), rtol=1e-6, atol=0
        )
        assert obs_spec.is_in(td["next", "observation"]) and obs_spec.is_in(td["observation"])
        assert torch.isfinite(td["next", "reward"]).all()
        assert td["next", "success"].dtype == torch.bool
    env.close()


@pytest.mark.parametrize("dt", [0.001, 0.0025, 0.006, 0.05, 0.0123])
def test_frame_timesteps(dt):
    env = wrapped("reach", FixedDt(dt))
    env.reset()
    adapter = env.transform.adapter
    assert isinstance(adapter, MetaWorldDtAdapter)
    steps = adapter.frame_timesteps(float(torch.tensor(dt, dtype=torch.float32)))
    assert math.fsum(steps) == pytest.approx(dt, rel=1e-6)
    assert max(steps) <= 0.0025 * (1 + 1e-9)
    if dt <= 0.0025:
        assert steps == [pytest.approx(dt, rel=1e-6)]
        assert env.base_env._env.unwrapped.model.opt.timestep == pytest.approx(dt, rel=1e-6)
    else:
        assert steps[: math.floor(dt / 0.0025 + 1e-6)] == [0.0025] * math.floor(dt / 0.0025 + 1e-6)
    if dt == 0.0025:  # the default runs exactly at Meta-World's own timestep
        assert steps == [0.0025]


def test_reset_runs_at_default_timestep():
    # The initial state does not depend on Δt: the same seed gives the same first observation.
    env = wrapped("assembly", FixedDt(0.001))
    first = {}
    for dt in (0.001, 0.05):
        env.transform.set_dt(dt)
        env.set_seed(3)
        first[dt] = env.reset()["observation"]
    torch.testing.assert_close(first[0.001], first[0.05], rtol=0, atol=0)


def test_goals_rerandomized_and_seeded():
    env = wrapped("reach", LogUniformDt(0.001, 0.05))

    def draws(seed, n=4):
        env.set_seed(seed)  # seeds Meta-World's goals and the Δt sampler
        tds = [env.reset() for _ in range(n)]
        return torch.stack([td["observation"][-3:] for td in tds]), torch.cat(
            [td["dt"] for td in tds]
        )

    (goals_a, dts_a), (goals_b, dts_b), (goals_c, dts_c) = draws(0), draws(0), draws(1)
    torch.testing.assert_close(goals_a, goals_b, rtol=0, atol=0)
    torch.testing.assert_close(dts_a, dts_b, rtol=0, atol=0)
    assert len({tuple(g.tolist()) for g in goals_a}) == len(goals_a)  # a new goal per reset
    assert not torch.equal(goals_a, goals_c) and not torch.equal(dts_a, dts_c)


def test_step_limit_raised():
    # 260 decisions are 520 raw Meta-World steps, past its max_path_length of 500.
    env = wrapped("reach", FixedDt(0.0025), max_steps=260)
    td = env.rollout(1000)
    assert td.shape == (260,) and td["next", "truncated"][-1].item()


def test_reward_is_sum_over_action_repeats_and_success_from_last():
    one = make_metaworld_gym_env("reach", seed=0, action_repeat=1)
    two = make_metaworld_gym_env("reach", seed=0, action_repeat=2)
    one.reset(seed=0)
    two.reset(seed=0)
    for action in two.action_space.sample(), two.action_space.sample():
        r1 = one.step(action)[1]
        obs1, r1b, _, _, info1 = one.step(action)
        obs2, r2, _, _, info2 = two.step(action)
        assert r2 == pytest.approx(r1 + r1b, rel=1e-12)
        assert (obs1 == obs2).all() and info1 == info2
        assert info2["success"].dtype == bool and info2["success"].shape == (1,)


def test_success_key_at_reset_and_step():
    env = wrapped("reach", FixedDt(0.0025))
    td = env.rollout(5)
    assert td["success"].shape == (5, 1) and not td["success"][0].item()
    assert td["next", "success"].dtype == torch.bool


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_action_refused(bad):
    env = wrapped("reach", FixedDt(0.0025))
    td = env.reset()
    td["action"] = torch.tensor([0.0, bad, 0.0, 0.0])
    with pytest.raises(ValueError, match="the action contains NaN or infinite values"):
        env.step(td)


def test_bare_env_under_the_transform():
    base = make_metaworld_env("reach", seed=0)
    assert "dt" not in base.observation_spec.keys()
    env = TransformedEnv(base, VariableDtTransform(FixedDt(0.01), max_steps=EPISODE_DECISIONS))
    check_env_specs(env)
    td = env.rollout(1000)
    assert td.shape == (EPISODE_DECISIONS,) == (100,)
    assert td["next", "truncated"][-1].item() and not td["next", "done"][:-1].any()
    assert (td["dt"] == torch.tensor(0.01, dtype=torch.float32)).all()
    assert (td["next", "dt"] == td["dt"]).all()
    assert type(env.transform.adapter) is MetaWorldDtAdapter  # adapter="auto"
    assert simulated_time(env) == simulated_time(base) > 0  # bare or transformed


def test_seed_seeds_the_env():
    """seed= seeds the environment as env.set_seed(seed) does."""
    seeded = make_metaworld_env("reach", seed=3).reset()["observation"]
    by_hand = make_metaworld_base_env("reach", seed=3)
    by_hand.set_seed(3)
    torch.testing.assert_close(by_hand.reset()["observation"], seeded, rtol=0, atol=0)
    other = make_metaworld_env("reach", seed=4).reset()["observation"]
    assert not torch.equal(seeded, other)


@pytest.mark.parametrize(
    "sampler, value",
    [
        (FixedDt(0.0004), "0.0004"),
        (FixedDt(0.2), "0.2"),
        (LogUniformDt(0.001, 0.2), "0.2"),
        # the schedule's current high is 20 ms, but the sampler may widen to 200 ms
        (LogUniformDt(0.001, 0.2, schedule=PiecewiseConstantSchedule({0: 0.02})), "0.2"),
    ],
)
def test_dt_out_of_range_refused(sampler, value):
    env = TransformedEnv(make_metaworld_env("reach"), VariableDtTransform(sampler))
    with pytest.raises(
        ValueError,
        match=rf"Δt={value} s .* outside the range \[0\.0005, 0\.1\] s that MetaWorldDtAdapter",
    ) as info:
        env.reset()
    # the adapter says it in Meta-World's terms, in the message and in its cause
    for error in (info.value, info.value.__cause__):
        assert "Meta-World takes Δt (its MuJoCo timestep) in [0.5 ms, 100 ms]" in str(error)


def test_dt_out_of_range_refused_later():
    env = wrapped("reach", FixedDt(0.0025))
    env.reset()
    with pytest.raises(ValueError, match="outside the range"):
        env.transform.set_sampler(ChoiceDt([0.01, 0.5]))


@pytest.mark.parametrize(
    "task, close", [("asembly", "assembly"), ("box_close", "box-close"), ("hammer-v2", "hammer")]
)
def test_unknown_task_lists_close_matches(task, close):
    with pytest.raises(ValueError, match=f"no v3 task .*Close matches: .*{close}"):
        make_metaworld_env(task)


def test_task_id():
    assert metaworld_task_id("sweep-into") == "sweep-into-v3"
    assert metaworld_task_id("Sweep-Into-v3") == "sweep-into-v3"
    with pytest.raises(TypeError):
        metaworld_task_id(3)
