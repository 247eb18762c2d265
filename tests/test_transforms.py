import pytest
import torch
from helpers import assert_seeded_and_resumed
from torchrl.envs import GymEnv, ParallelEnv, SerialEnv, TransformedEnv
from torchrl.envs.utils import check_env_specs, step_mdp

from torchrl_tawm import ChoiceDt, FixedDt, LogUniformDt, VariableDtTransform
from torchrl_tawm.adapters import (
    AttributeAdapter,
    MuJoCoSubstepAdapter,
    MuJoCoTimestepAdapter,
)


def pendulum(sampler, **kwargs):
    # Gymnasium's TimeLimit of 200 steps is lifted so that max_time alone ends episodes.
    return TransformedEnv(
        GymEnv("Pendulum-v1", max_episode_steps=10_000), VariableDtTransform(sampler, **kwargs)
    )


def inverted_pendulum(sampler, **kwargs):
    return TransformedEnv(GymEnv("InvertedPendulum-v5"), VariableDtTransform(sampler, **kwargs))


def zero_steps(env, n, keys=("dt", "next")):
    """Step n times with zero actions, returning the MuJoCo clock after each step."""
    sim = env.base_env._env.unwrapped
    td = env.reset()
    times, tds = [], []
    for _ in range(n):
        td = env.step(td.set("action", torch.zeros(env.action_spec.shape)))
        times.append(sim.data.time)
        tds.append(td.select(*keys).clone())
        td = step_mdp(td)
    return times, torch.stack(tds)


def test_pendulum_specs_and_dt_key():
    env = pendulum(LogUniformDt(0.01, 0.2, seed=0))
    env.set_seed(0)
    check_env_specs(env)
    td = env.rollout(10)
    assert td["dt"].dtype == torch.float32 and td["dt"].shape == (10, 1)
    assert td["next", "dt"].shape == (10, 1)
    spec = env.observation_spec["dt"]
    assert spec.space.low.item() == pytest.approx(0.01) and spec.space.high.item() == pytest.approx(
        0.2
    )
    # The simulator runs at the Δt written in the tensordict.
    assert env.base_env._env.unwrapped.dt == pytest.approx(td["dt"][0].item())


def test_mujoco_specs():
    env = inverted_pendulum(LogUniformDt(0.005, 0.2, seed=0))
    env.set_seed(0)
    check_env_specs(env)
    assert isinstance(env.transform.adapter, MuJoCoSubstepAdapter)


def test_dt_constant_within_episode_resampled_across():
    env = pendulum(LogUniformDt(0.01, 0.2, seed=1), max_time=0.5)
    env.set_seed(1)
    td = env.rollout(200, break_when_any_done=False)
    starts = torch.nonzero(td["next", "done"].squeeze(-1)).squeeze(-1) + 1
    episodes = torch.tensor_split(td["dt"].squeeze(-1), starts.tolist())
    episodes = [e for e in episodes if len(e)]
    assert len(episodes) >= 3
    for episode in episodes:
        assert torch.all(episode == episode[0])
    assert len({e[0].item() for e in episodes}) == len(episodes)
    # Within an episode, next/dt is the dt in force for the following decision.
    not_done = ~td["next", "done"].squeeze(-1)
    assert torch.equal(td["next", "dt"][not_done], td["dt"][not_done])


def test_reset_runs_at_new_dt():
    env = pendulum(ChoiceDt([0.01, 0.1], seed=0))
    for _ in range(5):
        td = env.reset()
        assert env.base_env._env.unwrapped.dt == pytest.approx(td["dt"].item())


@pytest.mark.parametrize("dt", [0.004, 0.04, 0.1, 0.137])
def test_mujoco_substep_time_per_step(dt):
    env = inverted_pendulum(FixedDt(dt))
    times, _ = zero_steps(env, 4)
    sim = env.base_env._env.unwrapped
    steps = torch.diff(torch.tensor([0.0, *times], dtype=torch.float64))
    torch.testing.assert_close(
        steps, torch.full((4,), dt, dtype=torch.float64), rtol=1e-6, atol=1e-9
    )
    # integration never runs above the model's stable timestep (0.02 s)
    assert max(env.transform.adapter.substep_timesteps(dt)) <= 0.02 + 1e-12
    assert sim.model.opt.timestep <= 0.02 + 1e-12


def test_mujoco_timestep_adapter():
    env = inverted_pendulum(FixedDt(0.01), adapter=MuJoCoTimestepAdapter())
    times, _ = zero_steps(env, 3)
    torch.testing.assert_close(
        torch.tensor(times), torch.tensor([0.01, 0.02, 0.03]), rtol=1e-5, atol=1e-7
    )
    assert env.base_env._env.unwrapped.model.opt.timestep == pytest.approx(0.005)
    with pytest.raises(ValueError, match="outside the range"):
        inverted_pendulum(FixedDt(0.1), adapter=MuJoCoTimestepAdapter()).reset()


@pytest.mark.parametrize("reduction", ["last", "sum", "mean"])
def test_substep_reward_reduction(reduction):
    # InvertedPendulum pays 1 per base step while upright: 0.1 s is 3 base steps.
    env = inverted_pendulum(FixedDt(0.1), adapter=MuJoCoSubstepAdapter(reward=reduction))
    _, td = zero_steps(env, 2)
    expected = {"last": 1.0, "sum": 3.0, "mean": 1.0}[reduction]
    torch.testing.assert_close(td["next", "reward"], torch.full((2, 1), expected))


def test_per_step_mode():
    env = pendulum(LogUniformDt(0.01, 0.2, seed=0), per_step=True)
    env.set_seed(0)
    td = env.rollout(20)
    dts = td["dt"].squeeze(-1)
    assert (dts[1:] != dts[:-1]).all()
    # the dt drawn for the next decision is the one written under "next"
    torch.testing.assert_close(td["next", "dt"][:-1], td["dt"][1:])
    assert env.base_env._env.unwrapped.dt == pytest.approx(td["next", "dt"][-1].item())
    check_env_specs(env)


@pytest.mark.parametrize("dt, steps", [(0.05, 20), (0.03, 34), (0.2, 5)])
def test_max_time_truncates(dt, steps):
    env = pendulum(FixedDt(dt), max_time=1.0)
    td = env.rollout(1000)
    assert td.shape[0] == steps
    assert td["next", "truncated"][-1].item() and not td["next", "truncated"][:-1].any()
    check_env_specs(env)


@pytest.mark.parametrize("dt, steps", [(0.5, 6), (0.1, 10), (0.01, 15)])
def test_episode_steps_clipped(dt, steps):
    # clip(ceil(max_time / dt), min_steps, max_steps) decisions, as TAWM's PDE episodes
    env = pendulum(FixedDt(dt), max_time=1.0, min_steps=6, max_steps=15)
    assert env.rollout(1000).shape[0] == steps
    check_env_specs(env)


def test_max_time_on_mujoco():
    env = inverted_pendulum(FixedDt(0.01), max_time=0.05)
    times, td = zero_steps(env, 5)
    assert td["next", "truncated"].squeeze(-1).tolist() == [False] * 4 + [True]
    assert times[-1] == pytest.approx(0.05)


def test_set_dt_for_evaluation():
    env = pendulum(LogUniformDt(0.01, 0.2, seed=0))
    env.rollout(3)
    env.transform.set_dt(0.5)
    td = env.rollout(3)
    assert torch.allclose(td["dt"], torch.tensor(0.5))
    assert env.observation_spec["dt"].space.high.item() == pytest.approx(0.5)
    check_env_specs(env)


def _make_worker():
    return pendulum(LogUniformDt(0.01, 0.2))


@pytest.mark.parametrize("batched_cls", [SerialEnv, ParallelEnv])
def test_batched_workers_draw_their_own_dt(batched_cls):
    env = batched_cls(2, _make_worker)
    try:
        env.set_seed(0)
        td = env.rollout(3)
        assert td["dt"].shape == (2, 3, 1)
        assert td["dt"][0, 0].item() != td["dt"][1, 0].item()
        env.set_seed(0)
        torch.testing.assert_close(env.rollout(3)["dt"], td["dt"])
    finally:
        env.close()


def test_transform_outside_batched_env_raises():
    env = TransformedEnv(
        SerialEnv(2, lambda: GymEnv("Pendulum-v1")), VariableDtTransform(FixedDt(0.05))
    )
    with pytest.raises(TypeError, match="Put the transform inside each worker"):
        env.reset()


def test_unknown_environment_raises():
    # CartPole's integration step is called `tau`: no adapter recognises it.
    env = TransformedEnv(GymEnv("CartPole-v1"), VariableDtTransform(FixedDt(0.02)))
    with pytest.raises(TypeError, match="No Δt adapter understands CartPoleEnv.*subclass"):
        env.reset()
    # ... but an explicit adapter can drive it.
    env = TransformedEnv(
        GymEnv("CartPole-v1"), VariableDtTransform(FixedDt(0.01), adapter=AttributeAdapter("tau"))
    )
    env.reset()
    assert env.base_env._env.unwrapped.tau == pytest.approx(0.01)


def test_bad_arguments():
    with pytest.raises(TypeError, match="sampler must be a DtSampler"):
        VariableDtTransform(0.05)
    with pytest.raises(ValueError, match="Unknown adapter 'mujoco'"):
        VariableDtTransform(FixedDt(0.05), adapter="mujoco")
    with pytest.raises(ValueError, match="min_steps only applies with max_time"):
        VariableDtTransform(FixedDt(0.05), min_steps=3)
    with pytest.raises(ValueError, match="max_steps must be a positive integer"):
        VariableDtTransform(FixedDt(0.05), max_steps=0)
    with pytest.raises(ValueError, match="min_steps=5 must not exceed max_steps=4"):
        VariableDtTransform(FixedDt(0.05), max_time=1.0, min_steps=5, max_steps=4)
    with pytest.raises(ValueError, match="max_time must be finite and positive"):
        VariableDtTransform(FixedDt(0.05), max_time=0.0)
    with pytest.raises(ValueError, match="outside the range"):
        pendulum(FixedDt(5.0)).reset()
    env = pendulum(FixedDt(0.05))
    with pytest.raises(ValueError, match="outside the range"):
        env.transform.set_dt(2.0)
    with pytest.raises(ValueError, match="reward must be one of"):
        MuJoCoSubstepAdapter(reward="max")
    with pytest.raises(RuntimeError, match="only be used inside a TransformedEnv"):
        from tensordict import TensorDict

        VariableDtTransform(FixedDt(0.05))(TensorDict())


def test_inside_compose_built_before_the_env():
    # Compose(...) sets its children's container before it has a parent itself.
    from torchrl.envs import Compose, StepCounter

    env = TransformedEnv(
        GymEnv("Pendulum-v1"),
        Compose(VariableDtTransform(LogUniformDt(0.01, 0.2)), StepCounter(max_steps=5)),
    )
    env.set_seed(0)  # seeds the sampler too: the hook is installed once the Compose is attached
    first = env.reset()["dt"]
    env.set_seed(0)
    torch.testing.assert_close(env.reset()["dt"], first)
    assert env.rollout(10).shape == (5,)


def segments(dt):
    """The runs of equal Δt in a 1-D tensor, as (value, length) pairs."""
    values, counts = torch.unique_consecutive(dt, return_counts=True)
    return list(zip(values.tolist(), counts.tolist(), strict=True))


def test_segment_steps_redraw_within_the_episode_and_reach_the_simulator():
    env = inverted_pendulum(LogUniformDt(0.005, 0.05, seed=0), segment_steps=3)
    env.set_seed(0)
    times, td = zero_steps(env, 10)
    dt = td["dt"].squeeze(-1)
    assert [n for _, n in segments(dt)] == [3, 3, 3, 1]
    assert len({v for v, _ in segments(dt)}) == 4
    # each decision ran the Δt written for it, and "next" names the Δt of the next decision
    steps = torch.diff(torch.tensor([0.0, *times], dtype=torch.float64))
    torch.testing.assert_close(steps, dt.double(), rtol=1e-5, atol=1e-9)
    torch.testing.assert_close(td["next", "dt"][:-1], td["dt"][1:])
    check_env_specs(env)


def test_segment_time_redraws_after_its_span_and_the_episode_ends_at_max_time():
    env = pendulum(LogUniformDt(0.01, 0.2, seed=2), segment_time=0.3, max_time=2.0)
    env.set_seed(2)
    td = env.rollout(1000)
    dt = td["dt"].squeeze(-1).double()
    runs = segments(td["dt"].squeeze(-1))
    assert len(runs) >= 4
    for value, length in runs[:-1]:
        # the first decision whose elapsed time reaches 0.3 s ends the segment
        assert value * length >= 0.3 * (1 - 1e-6) and value * (length - 1) < 0.3
    # the episode (several Δt) still ends at the first decision that reaches 2 s
    assert dt.sum() >= 2.0 * (1 - 1e-6) and dt[:-1].sum() < 2.0
    assert td["next", "truncated"][-1].item() and not td["next", "truncated"][:-1].any()


def test_segments_restart_at_reset_and_draw_reproducibly():
    def rollout(seed):
        env = pendulum(LogUniformDt(0.01, 0.2, seed=0), segment_steps=4, max_time=0.5)
        env.set_seed(seed)
        return env.rollout(120, break_when_any_done=False)

    td = rollout(1)
    torch.testing.assert_close(td["dt"], rollout(1)["dt"], rtol=0, atol=0)
    assert not torch.equal(td["dt"], rollout(2)["dt"])
    starts = torch.nonzero(td["next", "done"].squeeze(-1)).squeeze(-1) + 1
    for episode in torch.tensor_split(td["dt"].squeeze(-1), starts.tolist()):
        if len(episode) > 4:
            lengths = [n for _, n in segments(episode)]
            assert all(n == 4 for n in lengths[:-1]) and lengths[-1] <= 4


def test_batched_segment_time_redraws_each_element_on_its_own_clock():
    from torchrl_tawm.envs.pde import make_pde_env

    env = TransformedEnv(
        make_pde_env("burgers", num_envs=3, seed=0),
        VariableDtTransform(LogUniformDt(0.01, 0.2, seed=0), segment_time=0.25),
    )
    env.set_seed(0)
    td = env.rollout(40)
    dt = td["dt"].squeeze(-1)  # [3, 40]
    for row in dt:
        runs = segments(row)
        assert len(runs) >= 3
        for value, length in runs[:-1]:
            assert value * length >= 0.25 * (1 - 1e-6) and value * (length - 1) < 0.25
    # elements change Δt at different steps, and the simulator runs each element's own
    changes = dt[:, 1:] != dt[:, :-1]
    assert (changes.any(0) & ~changes.all(0)).any()
    torch.testing.assert_close(env.base_env.sample_time, td["next", "dt"][:, -1, 0].double())


def test_balanced_sampler_must_count_what_the_transform_runs():
    target = LogUniformDt(0.01, 0.2, seed=0)
    from torchrl_tawm import TransitionBalancedDt

    env = pendulum(TransitionBalancedDt(target, max_time=10.0), max_time=10.0)
    assert env.reset()["dt"].item() >= 0.01
    with pytest.raises(ValueError, match="runs the episode limits max_time=5.0"):
        pendulum(TransitionBalancedDt(target, max_time=10.0), max_time=5.0)
    with pytest.raises(ValueError, match="every 1 decision"):
        pendulum(TransitionBalancedDt(target, max_time=10.0), per_step=True, max_time=10.0)
    # balanced segments: the sampler's span is the segment's
    pendulum(TransitionBalancedDt(target, max_time=0.5), segment_time=0.5, max_time=10.0)
    transform = pendulum(target, segment_time=0.5).transform
    with pytest.raises(ValueError, match="segment_time=0.5"):
        transform.set_sampler(TransitionBalancedDt(target, max_time=10.0))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"per_step": True, "segment_steps": 2}, "at most one of per_step, segment_steps"),
        ({"segment_steps": 2, "segment_time": 0.5}, "at most one of per_step, segment_steps"),
        ({"segment_steps": 0}, "segment_steps must be a positive integer"),
        ({"segment_time": -1.0}, "segment_time must be finite and positive"),
    ],
)
def test_segment_bad_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        VariableDtTransform(FixedDt(0.05), **kwargs)


# ---------------------------------------------------------------- jitter


def test_jitter_runs_each_decision_for_its_realized_dt_on_the_simulator():
    env = inverted_pendulum(FixedDt(0.02), jitter=0.25)
    env.set_seed(0)
    times, td = zero_steps(env, 40, keys=("dt", "dt_nominal", "next"))
    dt = td["dt"].squeeze(-1).double()
    assert torch.equal(td["dt_nominal"], torch.full_like(td["dt_nominal"], 0.02))
    assert dt.unique().numel() == 40  # a new interval at every decision
    assert ((dt - 0.02).abs() <= 0.02 * 0.25 * 2.0 * (1 + 1e-6)).all()
    # the MuJoCo clock advanced by the realized Δt written for each decision
    steps = torch.diff(torch.tensor([0.0, *times], dtype=torch.float64))
    torch.testing.assert_close(steps, dt, rtol=1e-5, atol=1e-9)
    torch.testing.assert_close(td["next", "dt"][:-1], td["dt"][1:])
    check_env_specs(env)


def test_jitter_spread_is_the_truncated_normals():
    env = pendulum(FixedDt(0.05), jitter=0.1, max_time=1000.0)
    env.set_seed(3)
    relative = env.rollout(4000)["dt"].double().flatten() / 0.05 - 1
    # a standard normal truncated to ±2 has standard deviation 0.8796 and mean 0
    assert relative.std().item() == pytest.approx(0.1 * 0.8796, rel=0.05)
    assert abs(relative.mean().item()) < 0.1 * 0.05
    assert relative.abs().max().item() <= 0.2 * (1 + 1e-6)


def test_jitter_episode_ends_at_max_time_of_realized_time_and_keeps_segments():
    env = pendulum(LogUniformDt(0.01, 0.2, seed=1), jitter=0.3, segment_steps=5, max_time=3.0)
    env.set_seed(1)
    td = env.rollout(2000)
    dt, nominal = td["dt"].squeeze(-1).double(), td["dt_nominal"].squeeze(-1)
    assert dt.sum() >= 3.0 * (1 - 1e-6) and dt[:-1].sum() < 3.0
    assert td["next", "truncated"][-1].item()
    lengths = [n for _, n in segments(nominal)]
    assert all(n == 5 for n in lengths[:-1])  # the nominal Δt is redrawn every 5 decisions
    assert ((dt / nominal.double() - 1).abs() <= 0.6 * (1 + 1e-6)).all()


def test_jitter_is_seeded_and_resumes_from_state_dict():
    def make():
        return pendulum(FixedDt(0.05), jitter=0.2, max_time=100.0)

    assert_seeded_and_resumed(make, "dt")


def test_batched_jitter_draws_each_element_its_own_interval():
    from torchrl_tawm.envs.pde import make_pde_env

    env = TransformedEnv(
        make_pde_env("burgers", num_envs=3, seed=0),
        VariableDtTransform(FixedDt(0.1), jitter=0.2),
    )
    env.set_seed(0)
    td = env.rollout(10)
    dt = td["dt"].squeeze(-1)
    assert (dt[0] != dt[1]).all() and (dt[1] != dt[2]).all()
    torch.testing.assert_close(env.base_env.sample_time, td["next", "dt"][:, -1, 0].double())
    spec = env.observation_spec["dt"]
    assert spec.space.low.min().item() == pytest.approx(0.1 * 0.6)
    assert spec.space.high.max().item() == pytest.approx(0.1 * 1.4)
    check_env_specs(env)


def test_without_jitter_no_nominal_key():
    env = pendulum(FixedDt(0.05))
    assert "dt_nominal" not in env.rollout(3).keys()
    assert "dt_nominal" not in env.observation_spec.keys()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"jitter": -0.1}, "jitter must be a finite spread >= 0, got -0.1"),
        ({"jitter": float("nan")}, "jitter must be a finite spread"),
        ({"jitter": 0.5, "jitter_bound": 2.0}, "which is not positive: keep jitter × jitter_bound"),
        ({"jitter": 0.1, "jitter_bound": 0.0}, "jitter_bound must be positive"),
        ({"jitter": 0.1, "nominal_dt_key": "dt"}, "the nominal and the realized Δt need two keys"),
    ],
)
def test_jitter_bad_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        VariableDtTransform(FixedDt(0.05), **kwargs)


def test_jitter_outside_the_adapters_range_is_refused():
    from torchrl_tawm.envs.pde import make_pde_env

    env = TransformedEnv(make_pde_env("burgers", seed=0), VariableDtTransform(FixedDt(0.1)))
    env.reset()
    top = env.transform.adapter.high  # the nominal Δt at the top of the range is accepted...
    env = TransformedEnv(
        make_pde_env("burgers", seed=0), VariableDtTransform(FixedDt(top), jitter=0.2)
    )
    with pytest.raises(ValueError, match="with jitter=0.2 can draw Δt=.* outside the range"):
        env.reset()  # ...but not jittered above it


class _ChoosingPolicy:
    """Zero actions, each decision's Δt from ``choices`` in turn (per batch element)."""

    def __init__(self, env, choices):
        self.env, self.choices, self.calls = env, torch.as_tensor(choices), 0

    def __call__(self, td):
        td.set("action", torch.zeros(self.env.action_spec.shape))
        choice = self.choices[self.calls % len(self.choices)]
        td.set("dt", choice.expand(td["dt"].shape).clone())
        self.calls += 1
        return td


def test_policy_dt_runs_each_decision_for_the_policys_choice():
    env = pendulum(LogUniformDt(0.01, 0.2), policy_dt=True, max_time=1.0)
    assert "dt" in env.full_state_spec.keys() and "dt" in env.observation_spec.keys()
    check_env_specs(env)
    sim = env.base_env._env.unwrapped
    choices = [0.2, 0.01, 0.05, 0.13]
    policy = _ChoosingPolicy(env, choices)
    td = env.reset()
    seen = []
    for _ in range(20):
        td = policy(td)
        td = env.step(td)
        seen.append(sim.dt)  # what the simulator integrated this decision with
        assert td["next", "dt"].item() == td["dt"].item()  # the span run, in force until changed
        if td["next", "done"].item():
            break
        td = step_mdp(td)
    spans = [choices[i % 4] for i in range(len(seen))]
    assert seen == pytest.approx(spans, rel=1e-6)
    # the episode ends at the first decision whose chosen spans reach max_time
    assert sum(spans) >= 1.0 * (1 - 1e-6) and sum(spans[:-1]) < 1.0 and len(seen) == 11
    # a policy that leaves dt as it found it keeps the Δt in force: the reset's draw
    td = env.reset()
    drawn = td["dt"].clone()
    rollout = env.rollout(3, auto_reset=False, tensordict=td)
    assert (rollout["dt"] == drawn).all() and sim.dt == pytest.approx(drawn.item(), rel=1e-6)


def test_policy_dt_data_holds_each_transitions_span_for_the_loss():
    from torchrl.collectors import Collector

    env = pendulum(LogUniformDt(0.01, 0.2), policy_dt=True, max_time=0.5)
    env.set_seed(0)
    policy = _ChoosingPolicy(env, [0.1, 0.02, 0.2])
    collector = Collector(env, policy, frames_per_batch=12, total_frames=12)
    data = next(iter(collector))
    collector.shutdown()
    # the loss's "dt" is each transition's span: the policy's choice, in turn
    dt = data["dt"].flatten()
    cycle = torch.tensor([0.1, 0.02, 0.2])
    start = int((cycle == dt[0]).nonzero())
    torch.testing.assert_close(dt, cycle.roll(-start).repeat(4))
    torch.testing.assert_close(data["next", "dt"], data["dt"])
    # episodes end on the clock of the chosen spans (0.5 s)
    ends = data["next", "truncated"].flatten().nonzero().flatten().tolist()
    assert ends and all(dt[: ends[0] + 1].sum() >= 0.5 * (1 - 1e-6) for _ in ends)
    assert dt[: ends[0]].sum() < 0.5


def test_policy_dt_batched_elements_choose_their_own_and_resume_exactly():
    from torchrl_tawm.envs.pde import make_pde_env

    def make():
        return TransformedEnv(
            make_pde_env("burgers", num_envs=2, seed=0),
            VariableDtTransform(LogUniformDt(0.01, 0.2, seed=0), policy_dt=True, max_time=0.6),
        )

    def run(env, td, steps):
        """Step ``steps`` decisions: element 0 chooses 0.2 s, element 1 keeps its Δt."""
        ends = []
        for _ in range(steps):
            td.set("action", env.action_spec.zero())
            td.set("dt", torch.stack([torch.tensor([0.2]), td["dt"][1]]))
            stepped, td = env.step_and_maybe_reset(td)  # a truncated element restarts
            torch.testing.assert_close(
                stepped["next", "dt"][:, 0], stepped["dt"][:, 0]
            )  # the span each element ran
            ends.append(stepped["next", "truncated"][:, 0].clone())
        return td, torch.stack(ends)

    env = make()
    env.set_seed(0)
    td, _ = run(env, env.reset(), 1)
    assert td["dt"][0].item() == pytest.approx(0.2) and td["dt"][1].item() != td["dt"][0].item()
    state = env.transform.state_dict()  # mid-episode: the chosen Δt and the clocks
    copy = make()
    copy.set_seed(0)
    copy.reset()
    copy.transform.load_state_dict(state)
    torch.testing.assert_close(copy.base_env.sample_time, env.base_env.sample_time)
    td, ends = run(env, td.clone(), 5)
    _, copied = run(copy, td.clone(), 5)
    assert torch.equal(ends, copied)
    # element 0 spans 0.6 s in three decisions of 0.2 s: truncated at its third, on its own clock
    assert ends[:, 0].tolist() == [False, True, False, False, True]
    # the restarted element runs its reset's draw until its policy chooses again
    torch.testing.assert_close(env.base_env.sample_time, td["dt"][:, 0].double())


@pytest.mark.parametrize(
    "dt, error, match",
    [
        (0.3, ValueError, r"outside \[0\.01.*0\.2.*widen the sampler"),
        (0.005, ValueError, "outside"),
        (float("nan"), ValueError, "must be finite and positive"),
        (None, KeyError, "lacks it"),
    ],
)
def test_policy_dt_refuses_a_choice_outside_the_range_or_missing(dt, error, match):
    env = pendulum(LogUniformDt(0.01, 0.2), policy_dt=True)
    td = env.reset().set("action", torch.zeros(1))
    if dt is None:
        del td["dt"]
    else:
        td["dt"] = torch.tensor([dt])
    with pytest.raises(error, match=match):
        env.step(td)
    td = env.reset().set("action", torch.zeros(1)).set("dt", torch.full((2, 1), 0.05))
    with pytest.raises(ValueError, match="shape"):
        env.step(td)


@pytest.mark.parametrize(
    "kwargs",
    [dict(jitter=0.1), dict(latency=0.005), dict(per_step=True), dict(segment_steps=3),
     dict(segment_time=0.5)],
)  # fmt: skip
def test_policy_dt_refuses_what_decides_the_interval_itself(kwargs):
    with pytest.raises(ValueError, match="policy_dt=True lets the policy decide"):
        VariableDtTransform(LogUniformDt(0.01, 0.2), policy_dt=True, **kwargs)
