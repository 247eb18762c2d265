"""The planner that chooses how long each decision lasts, and the environment that runs it."""

import pytest
import torch
from test_planner import ACT, SEARCH, obs_td, parts
from torchrl.envs import GymEnv, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_tawm import DurationSearch, LogUniformDt, TAWMPlanner, VariableDtTransform


def chooser(search, seed=0, **kwargs):
    wm, pi, q = parts(seed=seed)
    return TAWMPlanner(wm, pi, q, durations=search, **SEARCH, **kwargs)


def plan(planner, td, seed=3):
    torch.manual_seed(seed)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        return planner(td)


def test_the_planner_writes_each_decisions_duration_within_the_range_or_the_grid():
    planner = chooser(DurationSearch(0.01, 0.2, ref=0.05))
    assert planner.out_keys == ["action", ("next", "_tdmpc2_prev_mean"), "dt"]
    td = obs_td(16, [0.05] * 16)
    td["_tdmpc2_prev_mean"] = torch.zeros(16, 3, ACT + 1)  # the duration's coordinate last
    out = plan(planner, td)
    dt = out["dt"]
    assert dt.shape == (16, 1) and dt.dtype == torch.float32
    assert ((dt >= 0.01) & (dt <= 0.2)).all() and dt.unique().numel() > 1
    assert out["next", "_tdmpc2_prev_mean"].shape == (16, 3, ACT + 1)
    assert out["action"].shape == (16, ACT)
    primer = planner.make_tensordict_primer()
    assert primer.primers[planner.prev_mean_key].shape == (3, ACT + 1)
    with pytest.raises(ValueError, match="holds steps of 2 values; this planner's search has 3"):
        planner(obs_td(16, [0.05] * 16))  # a warm start of the action alone
    grid = [0.01, 0.05, 0.2]
    td = obs_td(16, [0.05] * 16).exclude("_tdmpc2_prev_mean")
    out = plan(chooser(DurationSearch(0.01, 0.2, grid=grid, ref=0.05)), td)
    assert set(out["dt"].flatten().tolist()) <= {torch.tensor(g).item() for g in grid}


def test_the_objective_at_the_reference_step_is_the_fixed_step_search():
    # every step at ref, no cost: the return in time is the planner's usual value at ref
    planner = chooser(DurationSearch(0.01, 0.2, ref=0.05)).eval()
    fixed = chooser(None).eval()  # the same modules' weights (one seed), no dropout
    latent = torch.randn(2, 7, 16)
    actions = torch.rand(2, 3, 7, ACT) * 2 - 1
    u = planner.durations.u(torch.tensor(0.05)).expand(2, 3, 7, 1)
    torch.manual_seed(5)  # the prior's action at the horizon is a draw
    ours = planner._value_in_time(latent, torch.cat([actions, u], -1))
    torch.manual_seed(5)
    theirs = fixed._estimate_value(latent, actions, torch.full((2, 1, 1), 0.05))
    torch.testing.assert_close(ours, theirs, rtol=1e-5, atol=1e-5)
    # a step twice as long earns its reward twice and is discounted twice
    search = planner.durations
    latent1 = latent[:, :1]
    one = torch.cat([actions[:, :1, :1], search.u(torch.tensor(0.1)).expand(2, 1, 1, 1)], -1)
    planner.horizon = 1
    fixed.horizon = 1
    torch.manual_seed(6)
    value = planner._value_in_time(latent1, one)
    next_latent, logits = fixed._step(latent1, actions[:, 0, :1], torch.full((2, 1, 1), 0.1))
    torch.manual_seed(6)
    from torchrl.modules.models.tdmpc2 import symlog_two_hot_decode

    q = fixed.q_ensemble
    reward = symlog_two_hot_decode(logits, q.vmin, q.vmax, q.num_bins)
    terminal = fixed._terminal_value(next_latent, torch.full((2, 1, 1), 0.05))
    torch.testing.assert_close(
        value, 2 * reward + planner.discount**2 * terminal, rtol=1e-5, atol=1e-5
    )


def test_a_cost_per_decision_makes_the_planner_decide_less_often():
    td = obs_td(32, [0.05] * 32).exclude("_tdmpc2_prev_mean")
    free = plan(chooser(DurationSearch(0.01, 0.2, ref=0.05)), td.clone())
    costly = plan(chooser(DurationSearch(0.01, 0.2, ref=0.05, decision_cost=100.0)), td.clone())
    assert costly["dt"].mean() > free["dt"].mean()
    assert (costly["dt"] > 0.15).float().mean() > 0.9  # a cost this large: the longest steps


def test_the_environment_runs_what_the_planner_chose():
    env = TransformedEnv(
        GymEnv("Pendulum-v1"),
        VariableDtTransform(LogUniformDt(0.01, 0.2), policy_dt=True, max_time=2.0),
    )
    env.set_seed(0)
    torch.manual_seed(0)
    from torchrl_tawm import TAWMWorldModel, make_policy_prior, make_q_ensemble

    wm = TAWMWorldModel(3, 1, 16, encoder_dim=32, mlp_dim=32)
    planner = TAWMPlanner(
        wm,
        make_policy_prior(16, 1, mlp_dim=32),
        make_q_ensemble(16, 1, mlp_dim=32, num_q=2),
        num_samples=32,
        num_elites=4,
        num_pi_trajs=4,
        iterations=2,
        durations=DurationSearch(0.02, 0.2, ref=0.05),
    )
    sim = env.base_env._env.unwrapped
    ran = []
    original = env.base_env._step

    def step(td):
        ran.append(sim.dt)
        return original(td)

    env.base_env._step = step
    rollout = env.rollout(100, planner, break_when_any_done=True)
    chosen = rollout["dt"].flatten()
    # each decision ran for the planner's choice, and the episode lasted 2 s of those spans
    assert ran == pytest.approx(chosen.tolist(), rel=1e-6)
    assert ((chosen >= 0.02 * (1 - 1e-6)) & (chosen <= 0.2 * (1 + 1e-6))).all()
    assert chosen.sum() >= 2.0 * (1 - 1e-6) and chosen[:-1].sum() < 2.0
    torch.testing.assert_close(rollout["next", "dt"], rollout["dt"])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(plan_dt=0.05), "no plan_dt"),
        (dict(model_steps_per_action=2), "one model step per action"),
        (dict(mpc=False), "mpc=True"),
        (dict(discount_dt_ref=0.1), "must be the planner's discount_dt_ref"),
    ],
)
def test_the_planner_refuses_what_a_duration_search_cannot_plan(kwargs, match):
    with pytest.raises(ValueError, match=match):
        chooser(DurationSearch(0.01, 0.2, ref=0.05), **kwargs)
    wm, pi, q = parts(time_aware=False)
    with pytest.raises(ValueError, match="lacks dynamics that read Δt, a reward that reads Δt"):
        TAWMPlanner(wm, pi, q, durations=DurationSearch(0.01, 0.2, ref=0.05), **SEARCH)
    planner = chooser(DurationSearch(0.01, 0.2, ref=0.05))
    with pytest.raises(ValueError, match="latency=True with a duration search"):
        planner.latency = True
    with pytest.raises(TypeError, match="must be a DurationSearch"):
        planner.durations = (0.01, 0.2)


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        ((0.2, 0.01), dict(ref=0.05), "needs low < high"),
        ((0.01, 0.01), dict(ref=0.05), "needs low < high"),
        ((0.01, 0.2), dict(ref=0.05, grid=[0.05, 0.3]), r"\[0.3\] outside"),
        ((0.01, 0.2), dict(ref=0.05, grid=[0.05]), "at least two"),
        ((0.01, 0.2), dict(ref=0.05, decision_cost=-1.0), "must be >= 0"),
        ((0.01, 0.2), dict(ref=0.0), "ref"),
        ((-0.01, 0.2), dict(ref=0.05), "low"),
    ],
)
def test_a_duration_search_refuses_bad_bounds(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        DurationSearch(*args, **kwargs)


def test_stacked_seeds_choose_what_each_seed_alone_chooses():
    import copy

    from torchrl_tawm import StackedPlanner

    planners = [chooser(DurationSearch(0.01, 0.2, ref=0.05), seed=s) for s in (0, 1)]
    generators = [torch.Generator().manual_seed(10 + s) for s in (0, 1)]
    stacked = StackedPlanner(planners, generators=[copy.deepcopy(g) for g in generators])
    td = torch.stack([obs_td(4, [0.05] * 4, seed=s).exclude("_tdmpc2_prev_mean") for s in (0, 1)])
    with set_exploration_type(ExplorationType.RANDOM):
        out = stacked(td.clone())
        for k, planner in enumerate(planners):
            torch.set_rng_state(generators[k].get_state())
            solo = planner(td[k].clone())
            torch.testing.assert_close(out["dt"][k], solo["dt"], rtol=1e-5, atol=1e-6)
            torch.testing.assert_close(out["action"][k], solo["action"], rtol=1e-5, atol=1e-5)


def test_episodes_of_chosen_spans_are_averaged_over_simulated_time():
    from torchrl_tawm import run_episodes

    env = TransformedEnv(
        GymEnv("Pendulum-v1"),
        VariableDtTransform(LogUniformDt(0.01, 0.2), policy_dt=True, max_time=1.0),
    )
    env.set_seed(0)
    spans = [0.2, 0.02, 0.05]

    def policy(td):
        policy.calls = getattr(policy, "calls", -1) + 1
        td.set("action", torch.zeros(1))
        return td.set("dt", torch.tensor([spans[policy.calls % 3]]))

    (result,) = run_episodes(env, policy, max_steps=100, dt_key="dt")
    env.set_seed(0)
    policy.calls = -1
    rollout = env.rollout(100, policy, break_when_any_done=True)
    reward, dt = rollout["next", "reward"].flatten().double(), rollout["dt"].flatten().double()
    assert result["steps"] == len(dt) and result["time"] == pytest.approx(float(dt.sum()))
    assert result["time_avg_reward"] == pytest.approx(float((reward * dt).sum() / dt.sum()))
    assert result["time_avg_reward"] != pytest.approx(float(reward.mean()), rel=1e-3)
    assert result["decisions_per_second"] == pytest.approx(len(dt) / float(dt.sum()))
    with pytest.raises(KeyError, match="holds no 'tau'"):
        run_episodes(env, policy, max_steps=5, dt_key="tau")


def test_dt_max_proposes_the_largest_dt_within_the_tolerance(tmp_path):
    import dt_max
    from helpers import compose_cfg  # puts examples/ on the path
    from recipe.training import TrainingRun

    from torchrl_tawm import read_csv

    TrainingRun(
        compose_cfg("total_steps=60", "progress=false", f"run_dir={tmp_path / 'run'}")
    ).run()
    proposal = dt_max.main(
        [str(tmp_path / "run"), "--out", str(tmp_path / "out"), "--dts", "0.1", "0.2", "0.4",
         "--episodes", "1", "--tolerance", "1e9"]
    )  # fmt: skip
    rows = read_csv(tmp_path / "out" / "dt_max.csv")
    # the run's default Δt (Pendulum's 0.05 s) is the reference, probed too
    assert [float(r["dt"]) for r in rows] == [0.05, 0.1, 0.2, 0.4]
    assert float(rows[0]["consistency_ratio"]) == 1.0 and all(int(r["slices"]) > 0 for r in rows)
    assert proposal == 0.4  # a tolerance nothing exceeds: the largest Δt probed
    report = (tmp_path / "out" / "dt_max.md").read_text()
    assert "Proposed Δt_max: 0.4 s" in report and "Commit:" in report
    from dt_max_compare import read_proposal  # the lab's comparison reads it back

    assert read_proposal(tmp_path / "out", "probe") == 0.4
    assert (tmp_path / "out" / "dt_max.png").stat().st_size > 0
    # the first Δt whose error exceeds the tolerance ends the range, later ones do not count
    made = [dict(dt=0.05, within=True), dict(dt=0.1, within=True), dict(dt=0.2, within=False),
            dict(dt=0.4, within=True), dict(dt=0.02, within=False)]  # fmt: skip
    assert dt_max.propose(made, 0.05, 0.5) == 0.1
    assert (
        dt_max.propose([dict(dt=0.05, within=True), dict(dt=0.1, within=False)], 0.05, 0.5) == 0.05
    )
    with pytest.raises(SystemExit):
        dt_max.parse_args([str(tmp_path / "run"), "--out", "x", "--dts", "0.1", "--tolerance", "0"])
    with pytest.raises(SystemExit):
        dt_max.parse_args([str(tmp_path / "run"), "--out", "x", "--dts", "-0.1"])


def test_make_tawm_builds_a_planner_that_chooses_durations():
    from torchrl_tawm import make_tawm

    env = TransformedEnv(
        GymEnv("Pendulum-v1"), VariableDtTransform(LogUniformDt(0.01, 0.2), policy_dt=True)
    )
    from torchrl.envs import ActionScaling

    env.append_transform(ActionScaling())
    search = DurationSearch(0.01, 0.2, ref=0.05)
    parts = make_tawm(env, preset="tiny", integrator="euler", durations=search)
    assert parts.planner.durations is search and "dt" in parts.planner.out_keys
    with pytest.raises(ValueError, match="lacks dynamics that read Δt"):
        make_tawm(env, preset="tiny", time_aware=False, durations=search)


def test_a_chosen_duration_outside_the_training_range_is_warned_about():
    planner = chooser(DurationSearch(0.01, 0.4, ref=0.05, decision_cost=100.0))
    planner.train_dt_range = (0.01, 0.2)
    td = obs_td(4, [0.05] * 4).exclude("_tdmpc2_prev_mean")
    with pytest.warns(UserWarning, match="outside the model's training range"):
        out = plan(planner, td)
    assert (out["dt"] > 0.2).any()
