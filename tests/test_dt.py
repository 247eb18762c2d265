import math

import pytest
import torch
from scipy import stats

from torchrl_tawm import (
    ChoiceDt,
    FixedDt,
    LogUniformDt,
    PiecewiseConstantSchedule,
    UniformDt,
    check_dt,
    tau,
)


def test_tau_values():
    dt = torch.tensor([1e-7, 1e-5, 1e-4, 2.5e-3, 0.1, 1.0])
    expected = torch.tensor([0.0, 0.0, 1.0, math.log10(2.5e-3) + 5, 4.0, 5.0])
    torch.testing.assert_close(tau(dt), expected)
    assert tau(0.01).item() == pytest.approx(3.0)
    # tau(dt/2) is tau(dt) - log10(2), not tau(dt)/2
    assert (tau(torch.tensor(0.02)) - tau(torch.tensor(0.01))).item() == pytest.approx(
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
