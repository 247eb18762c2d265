import math

import pytest
import torch

from torchrl_tawm import log_time
from torchrl_tawm.integrators import INTEGRATORS, euler, get_integrator, none, rk4, rk4_classic

A = torch.tensor([[-0.5, 1.0], [-1.0, -0.5]], dtype=torch.float64)
B = torch.tensor([[0.0], [1.0]], dtype=torch.float64)


def linear_d(z, a, dt):
    return z @ A.T + a @ B.T


def exact(z, a, t):
    # z(t) = e^{At} z0 + A^{-1} (e^{At} - I) B a for a constant action
    expm = torch.linalg.matrix_exp(A * t)
    forced = torch.linalg.solve(A, (expm - torch.eye(2, dtype=A.dtype)) @ (B @ a.T)).T
    return z @ expm.T + forced


def identity_span(dt):
    return dt


@pytest.fixture
def state():
    z = torch.tensor([[1.0, -0.5], [0.2, 0.3]], dtype=torch.float64)
    a = torch.tensor([[0.7], [-1.0]], dtype=torch.float64)
    return z, a


def test_euler_is_one_linear_step(state):
    z, a = state
    dt = torch.full((2, 1), 0.1, dtype=torch.float64)
    expected = z + 0.1 * (z @ A.T + a @ B.T)
    torch.testing.assert_close(euler(linear_d, z, a, dt, tau=identity_span), expected)
    # first-order: error against the exact flow is O(dt^2), well above RK4's
    err = (euler(linear_d, z, a, dt, tau=identity_span) - exact(z, a, 0.1)).abs().max()
    assert 1e-4 < err < 1e-2


@pytest.mark.parametrize("integrator", [rk4, rk4_classic])
def test_rk4_forms_match_the_exact_flow(state, integrator):
    z, a = state
    for step in (0.05, 0.1, 0.2):
        dt = torch.full((2, 1), step, dtype=torch.float64)
        out = integrator(linear_d, z, a, dt, tau=identity_span)
        err = (out - exact(z, a, step)).abs().max().item()
        # local error of a 4th-order method: C * step^5
        assert err < 0.02 * step**5, (step, err)


def test_paper_rk4_with_log_time_span_and_its_evaluations():
    lam = -0.3
    z = torch.tensor([[1.5]], dtype=torch.float64)
    a = torch.zeros(1, 1, dtype=torch.float64)
    dt = torch.tensor([[0.01]], dtype=torch.float64)
    calls = []

    def d(z, a, dt):
        calls.append(float(dt))
        return lam * z

    out = rk4(d, z, a, dt, tau=log_time)
    # closed form of the paper's scheme for d = lam * z
    big, half = 3.0, 3.0 - math.log10(2.0)
    k1 = lam
    k2 = lam * (1 + lam * half)
    k3 = lam * (1 + lam * half + lam**2 * half**2)
    k4 = lam * (1 + lam * big * (1 + lam * half + lam**2 * half**2))
    expected = 1.5 * (1 + big / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    assert out.item() == pytest.approx(expected, rel=1e-12)
    assert calls == pytest.approx([0.01, 0.005, 0.01, 0.005, 0.01, 0.01])
    calls.clear()
    classic = rk4_classic(d, z, a, dt, tau=log_time)
    assert calls == pytest.approx([0.01] * 4)
    assert abs(classic.item() - out.item()) > 1e-3  # they are different methods


@pytest.mark.parametrize("name", ["euler", "rk4", "rk4_classic"])
def test_zero_span_returns_the_state(state, name):
    z, a = state
    dt = torch.full((2, 1), 1e-6, dtype=torch.float64)  # tau(1e-6) = 0
    assert (log_time(dt) == 0).all()
    out = get_integrator(name)(linear_d, z, a, dt, tau=log_time)
    assert torch.equal(out, z)


def test_none_returns_the_network_output(state):
    z, a = state
    dt = torch.full((2, 1), 0.1, dtype=torch.float64)
    torch.testing.assert_close(none(linear_d, z, a, dt, tau=log_time), linear_d(z, a, dt))


def test_unknown_integrator_lists_the_valid_ones():
    with pytest.raises(ValueError, match="rk4_classic") as err:
        get_integrator("rk45")
    assert "'rk45'" in str(err.value)
    assert set(INTEGRATORS) == {"none", "euler", "rk4", "rk4_classic"}
