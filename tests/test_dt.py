import math

import pytest
import torch
from scipy import stats

from torchrl_tawm import (
    ChoiceDt,
    FixedDt,
    LogUniformDt,
    PiecewiseConstantSchedule,
    TransitionBalancedDt,
    UniformDt,
    check_dt,
    log_time,
)
from torchrl_tawm.dt import episode_steps


def test_log_time_values():
    dt = torch.tensor([1e-7, 1e-5, 1e-4, 2.5e-3, 0.1, 1.0])
    expected = torch.tensor([0.0, 0.0, 1.0, math.log10(2.5e-3) + 5, 4.0, 5.0])
    torch.testing.assert_close(log_time(dt), expected)
    assert log_time(0.01).item() == pytest.approx(3.0)
    # log_time(dt/2) is log_time(dt) - log10(2), not log_time(dt)/2
    assert (log_time(torch.tensor(0.02)) - log_time(torch.tensor(0.01))).item() == pytest.approx(
        math.log10(2), rel=1e-6
    )


@pytest.mark.parametrize("cls", [LogUniformDt, UniformDt])
def test_range_samplers_are_seeded_and_bounded(cls):
    a = cls(0.01, 0.2, seed=3).sample((500,))
    b = cls(0.01, 0.2, seed=3).sample((500,))
    c = cls(0.01, 0.2, seed=4).sample((500,))
    assert a.dtype == torch.float32 and a.shape == (500,)
    torch.testing.assert_close(a, b)
    assert not torch.equal(a, c)
    assert a.min() >= 0.01 and a.max() <= 0.2


def test_log_uniform_distribution():
    draws = LogUniformDt(0.001, 0.1, seed=0).sample((4000,)).double()
    # log10 of a log-uniform draw is uniform on [-3, -1]
    result = stats.kstest(draws.log10().numpy(), stats.uniform(loc=-3, scale=2).cdf)
    assert result.pvalue > 0.01
    # ... and the draws themselves are not uniform
    assert stats.kstest(draws.numpy(), stats.uniform(loc=0.001, scale=0.099).cdf).pvalue < 1e-6


def test_uniform_distribution():
    draws = UniformDt(0.01, 1.0, seed=0).sample((4000,)).double()
    assert stats.kstest(draws.numpy(), stats.uniform(loc=0.01, scale=0.99).cdf).pvalue > 0.01


def test_generator_state_round_trip():
    sampler = LogUniformDt(0.01, 0.2, seed=1)
    sampler.sample((3,))
    state = sampler.state_dict()
    first = sampler.sample((5,))
    other = LogUniformDt(0.01, 0.2, seed=99)
    other.load_state_dict(state)
    torch.testing.assert_close(other.sample((5,)), first)


def test_unseeded_samplers_differ():
    assert not torch.equal(
        LogUniformDt(0.01, 0.2).sample((8,)), LogUniformDt(0.01, 0.2).sample((8,))
    )


def test_fixed_and_choice():
    assert torch.equal(FixedDt(0.05).sample((2, 1)), torch.full((2, 1), 0.05))
    choice = ChoiceDt([0.01, 0.05, 0.1], probs=[0.0, 1.0, 3.0], seed=0)
    draws = choice.sample((4000,))
    values = torch.tensor([0.01, 0.05, 0.1])
    assert torch.isin(draws, values).all()
    assert not (draws == values[0]).any()
    assert (draws == values[2]).float().mean().item() == pytest.approx(0.75, abs=0.03)
    assert choice.low == pytest.approx(0.05) and choice.high == pytest.approx(0.1)


def test_schedule_widens_dt_max():
    schedule = PiecewiseConstantSchedule({0: 0.02, 100_000: 0.03, 200_000: 0.05})
    sampler = LogUniformDt(0.001, 0.05, schedule=schedule, seed=0)
    assert sampler.high == 0.02
    assert sampler.sample((1000,)).max() <= 0.02
    sampler.set_progress(150_000)
    assert sampler.high == 0.03
    sampler.set_progress(250_000)
    draws = sampler.sample((1000,))
    assert draws.max() > 0.03 and draws.max() <= 0.05


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dt_min": 0.0, "dt_max": 0.1}, "dt_min must be positive.*0.0"),
        ({"dt_min": -1.0, "dt_max": 0.1}, "dt_min must be positive.*-1.0"),
        ({"dt_min": 0.2, "dt_max": 0.1}, "dt_min must not exceed dt_max.*0.2.*0.1"),
        ({"dt_min": float("nan"), "dt_max": 0.1}, "dt_min must be finite.*nan"),
        ({"dt_min": 0.01, "dt_max": float("inf")}, "dt_max must be finite.*inf"),
    ],
)
@pytest.mark.parametrize("cls", [LogUniformDt, UniformDt])
def test_bad_bounds(cls, kwargs, match):
    with pytest.raises(ValueError, match=match):
        cls(**kwargs)


def test_bad_inputs():
    with pytest.raises(ValueError, match="values must hold at least one"):
        ChoiceDt([])
    with pytest.raises(ValueError, match=r"values\[1\] must be positive"):
        ChoiceDt([0.1, -0.1])
    with pytest.raises(ValueError, match="dt must be positive"):
        FixedDt(0.0)
    with pytest.raises(ValueError, match="above the sampler's dt_max"):
        LogUniformDt(0.01, 0.02, schedule=lambda step: 0.05)
    with pytest.raises(ValueError, match="must start at progress 0"):
        PiecewiseConstantSchedule({10: 0.02})
    with pytest.raises(ValueError, match="must be finite and positive.*nan"):
        check_dt(torch.tensor([0.1, float("nan")]))
    with pytest.raises(ValueError, match="must be finite and positive.*-0.5"):
        check_dt(-0.5)


@pytest.mark.parametrize("bad", [0, -3, 1.5, 2.0, True, "2", None])
def test_check_positive_int_refuses_what_is_not_a_positive_int(bad):
    from torchrl_tawm.dt import check_positive_int

    assert check_positive_int("steps", 3) == 3
    with pytest.raises(ValueError, match=r"steps must be a positive integer, got "):
        check_positive_int("steps", bad)


def transitions_cdf(episode_dt, limits, grid):
    """The fraction of the transitions of episodes at ``episode_dt`` that lie at or below each Δt."""
    steps = torch.tensor(
        [episode_steps(d, **limits) for d in episode_dt.tolist()], dtype=torch.float64
    )
    return torch.stack([steps[episode_dt.double() <= g].sum() / steps.sum() for g in grid])


@pytest.mark.parametrize(
    "target, limits",
    [
        (LogUniformDt(0.01, 0.16, seed=0), {"max_time": 10.0}),
        (UniformDt(0.01, 0.2, seed=1), {"max_time": 10.0}),
        # the PDE rule: clip(ceil(T / dt), min, max) decisions
        (LogUniformDt(0.01, 1.0, seed=2), {"max_time": 10.0, "min_steps": 100, "max_steps": 500}),
    ],
)
def test_transition_balanced_draws_make_the_transitions_follow_the_target(target, limits):
    draws = TransitionBalancedDt(target, **limits).sample((6000,))
    assert draws.dtype == torch.float32 and draws.min() >= target.low and draws.max() <= target.high
    grid = torch.linspace(target.low, target.high, 9, dtype=torch.float64)[1:-1]
    reference = type(target)(target.low, target.high, seed=7).sample((200_000,)).double()
    expected = torch.stack([(reference <= g).double().mean() for g in grid])
    balanced = transitions_cdf(draws, limits, grid)
    torch.testing.assert_close(balanced, expected, atol=0.02, rtol=0)
    # the target's own per-episode draws do not: the top of the range is rare among transitions
    plain = transitions_cdf(
        type(target)(target.low, target.high, seed=3).sample((6000,)), limits, grid
    )
    assert (plain - expected).abs().max() > 0.05


def test_transition_balanced_log_uniform_is_uniform_episodes():
    # with T / dt decisions an episode at dt weighs dt: log-uniform transitions, uniform episodes
    draws = TransitionBalancedDt(LogUniformDt(0.01, 0.2, seed=0), max_time=10.0).sample((4000,))
    assert (
        stats.kstest(draws.double().numpy(), stats.uniform(loc=0.01, scale=0.19).cdf).pvalue > 0.01
    )


def test_transition_balanced_shares_the_target_state():
    a = TransitionBalancedDt(LogUniformDt(0.01, 0.2, seed=5), max_time=10.0)
    b = TransitionBalancedDt(LogUniformDt(0.01, 0.2, seed=5), max_time=10.0)
    torch.testing.assert_close(a.sample((50,)), b.sample((50,)))
    state = a.state_dict()
    first = a.sample((20,))
    a.load_state_dict(state)
    torch.testing.assert_close(a.sample((20,)), first)
    a.set_seed(6)
    assert a.target._seed == 6 and not torch.equal(a.sample((20,)), b.sample((20,)))
    schedule = PiecewiseConstantSchedule({0: 0.05, 100: 0.2})
    c = TransitionBalancedDt(LogUniformDt(0.01, 0.2, seed=0, schedule=schedule), max_time=10.0)
    assert (c.high, c.dt_max) == (0.05, 0.2) and c.sample((200,)).max() <= 0.05
    c.set_progress(100)
    assert c.target.progress == 100 and c.high == 0.2


def test_transition_balanced_bad_inputs():
    with pytest.raises(TypeError, match="target must be a DtSampler"):
        TransitionBalancedDt(0.05, max_time=10.0)
    with pytest.raises(ValueError, match="balance it once"):
        TransitionBalancedDt(TransitionBalancedDt(FixedDt(0.1), max_time=1.0), max_time=1.0)
    with pytest.raises(ValueError, match="max_time must be positive"):
        TransitionBalancedDt(FixedDt(0.1), max_time=0.0)
    with pytest.raises(ValueError, match="min_steps=5 must not exceed max_steps=4"):
        TransitionBalancedDt(FixedDt(0.1), max_time=1.0, min_steps=5, max_steps=4)
