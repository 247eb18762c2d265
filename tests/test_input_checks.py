"""Bad inputs are refused with a message, and VariableDtTransform keeps TorchRL's transform contract
(clone, state_dict, one per simulator, an error without a parent)."""

import warnings

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict
from torchrl.envs import GymEnv, TransformedEnv

from torchrl_tawm import (
    FixedDt,
    LogUniformDt,
    TAWMLoss,
    TAWMPlanner,
    TAWMWorldModel,
    UniformDt,
    VariableDtTransform,
    check_dt,
    make_policy_prior,
    make_q_ensemble,
)
from torchrl_tawm.dt import episode_steps
from torchrl_tawm.envs import WaveEnv

OBS, ACT, LATENT, MLP, B, H = 3, 1, 16, 32, 4, 3
SEARCH = dict(num_samples=16, num_elites=4, num_pi_trajs=2, iterations=2, horizon=H)


def pendulum(sampler, **kwargs):
    return TransformedEnv(
        GymEnv("Pendulum-v1", max_episode_steps=10_000), VariableDtTransform(sampler, **kwargs)
    )


def sim_dt(env):
    return env.base_env._env.unwrapped.dt


def modules(seed=0):
    torch.manual_seed(seed)
    wm = TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP)
    return (
        wm,
        make_policy_prior(LATENT, ACT, mlp_dim=MLP),
        make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=2),
    )


def observation(dt, n=B):
    return TensorDict(
        {"observation": torch.randn(n, OBS, generator=torch.Generator().manual_seed(1)), "dt": dt},
        [n],
    )


def sample(dt, reward=None):
    g = torch.Generator().manual_seed(2)
    return TensorDict(
        {
            "observation": torch.randn(B, H, OBS, generator=g),
            "action": torch.rand(B, H, ACT, generator=g) * 2 - 1,
            "dt": dt,
            "next": {
                "observation": torch.randn(B, H, OBS, generator=g),
                "reward": torch.randn(B, H, 1, generator=g) if reward is None else reward,
                "terminated": torch.zeros(B, H, 1, dtype=torch.bool),
                "dt": dt,
            },
        },
        [B, H],
    )


# -- the transform contract -----------------------------------------------------------------
def test_clone_drives_its_own_simulator_with_its_own_sampler():
    first = pendulum(FixedDt(0.05))
    first.reset()
    clone = first.transform.clone()
    second = TransformedEnv(GymEnv("Pendulum-v1", max_episode_steps=10_000), clone)
    clone.set_dt(0.15)
    td = second.reset()
    assert td["dt"].item() == pytest.approx(0.15)
    assert sim_dt(second) == pytest.approx(0.15)  # the clone drives the new simulator
    assert sim_dt(first) == pytest.approx(0.05)  # and leaves the first one alone
    first.reset()
    assert sim_dt(first) == pytest.approx(0.05)


def test_clone_owns_its_sampler_and_generator():
    sampler = LogUniformDt(0.01, 0.2, seed=3)
    env = pendulum(sampler)
    env.reset()
    clone = env.transform.clone()
    assert clone.sampler is not env.transform.sampler
    assert clone.sampler.generator is not env.transform.sampler.generator
    # same state at the copy, then independent streams
    a = env.transform.sampler.sample((5,))
    b = clone.sampler.sample((5,))
    torch.testing.assert_close(a, b)
    # a shared generator would hand the clone the values after the original's
    c = env.transform.sampler.sample((3,))
    torch.testing.assert_close(clone.sampler.sample((3,)), c)


def test_state_dict_holds_the_sampler_and_restores_its_draws():
    env = pendulum(UniformDt(0.01, 0.2, seed=4), max_time=0.2)
    for _ in range(3):
        env.rollout(100)
    state, steps_at_save = env.state_dict(), env.transform.num_steps
    assert any(key.endswith("_extra_state") for key in state)
    later = [env.rollout(100)["dt"][0].item() for _ in range(3)]
    fresh = pendulum(UniformDt(0.01, 0.2, seed=99), max_time=0.2)
    fresh.load_state_dict(state)
    assert fresh.transform.num_steps == steps_at_save > 0
    assert [fresh.rollout(100)["dt"][0].item() for _ in range(3)] == later


def test_a_second_transform_on_one_simulator_is_refused():
    env = TransformedEnv(pendulum(FixedDt(0.1)), VariableDtTransform(FixedDt(0.02)))
    with pytest.raises(ValueError, match="already has a VariableDtTransform"):
        env.reset()


def test_without_a_parent_the_error_says_where_the_transform_goes():
    transform = VariableDtTransform(FixedDt(0.1))
    td = TensorDict({"observation": torch.zeros(3)}, [])
    with pytest.raises(RuntimeError, match="must be appended to a TransformedEnv"):
        transform._step(td, td.clone())
    with pytest.raises(RuntimeError, match="must be appended to a TransformedEnv"):
        transform._reset(td, td.clone())


# -- one rule for the dtype of "dt" ----------------------------------------------------------
@pytest.mark.parametrize("bad", [torch.tensor([1]), torch.tensor([True]), True])
def test_check_dt_refuses_integers_and_booleans(bad):
    with pytest.raises(TypeError, match="floating-point seconds"):
        check_dt(bad)


def test_planner_casts_float64_dt_and_refuses_integer_dt():
    planner = TAWMPlanner(*modules(), **SEARCH)
    torch.manual_seed(5)
    a = planner(observation(torch.full((B, 1), 0.05)))["action"]
    torch.manual_seed(5)
    b = planner(observation(torch.full((B, 1), 0.05, dtype=torch.float64)))["action"]
    torch.testing.assert_close(a, b)
    for bad in (torch.ones(B, 1, dtype=torch.int64), torch.ones(B, 1, dtype=torch.bool)):
        with pytest.raises(
            TypeError, match=r"dt must hold floating-point seconds, got torch\.(int64|bool)"
        ):
            planner(observation(bad))


def test_loss_casts_float64_dt_and_refuses_integer_dt():
    loss = TAWMLoss(*modules(), discount=0.97)
    torch.manual_seed(6)
    a = loss(sample(torch.full((B, H, 1), 0.05)))
    torch.manual_seed(6)
    b = loss(sample(torch.full((B, H, 1), 0.05, dtype=torch.float64)))
    for key in a.keys():
        torch.testing.assert_close(a[key], b[key])
    with pytest.raises(
        TypeError, match=r"dt must hold floating-point seconds, got torch\.(int64|bool)"
    ):
        loss(sample(torch.ones(B, H, 1, dtype=torch.int64)))


# -- non-finite inputs -------------------------------------------------------------------------
def test_planner_refuses_a_nan_observation():
    planner = TAWMPlanner(*modules(), **SEARCH)
    td = observation(torch.full((B, 1), 0.05))
    td["observation"][1, 0] = float("nan")
    with pytest.raises(ValueError, match="'observation' holds non-finite values .*1 of"):
        planner(td)


def test_loss_refuses_a_nan_reward_and_names_nan_weights():
    loss = TAWMLoss(*modules(), discount=0.97)
    reward = torch.zeros(B, H, 1)
    reward[0, 1] = float("nan")
    with pytest.raises(ValueError, match=r"\('next', 'reward'\) holds non-finite values"):
        loss(sample(torch.full((B, H, 1), 0.05), reward=reward))
    with torch.no_grad():
        loss.q_ensemble.target_q_params.apply_(lambda p: p.fill_(float("nan")))
    with pytest.raises(FloatingPointError, match="value targets hold NaN"):
        loss(sample(torch.full((B, H, 1), 0.05)))


# -- property-based ------------------------------------------------------------------------
positive = st.floats(min_value=1e-4, max_value=10.0, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(low=positive, ratio=st.floats(1.0, 100.0), seed=st.integers(0, 2**31 - 1))
def test_range_samplers_stay_in_range_and_replay_by_seed(low, ratio, seed):
    high = low * ratio
    for cls in (LogUniformDt, UniformDt):
        draws = cls(low, high, seed=seed).sample((64,))
        assert draws.dtype == torch.float32
        assert (draws >= low * (1 - 1e-6)).all() and (draws <= high * (1 + 1e-6)).all()
        torch.testing.assert_close(draws, cls(low, high, seed=seed).sample((64,)), rtol=0, atol=0)


@settings(max_examples=30, deadline=None)
@given(value=st.one_of(st.floats(width=32), st.integers(-5, 5)))
def test_check_dt_accepts_exactly_the_finite_positive_numbers(value):
    if value > 0 and value != float("inf"):
        assert check_dt(value).item() == pytest.approx(value)
    else:
        with pytest.raises(ValueError, match="must be finite and positive"):
            check_dt(value)


@settings(max_examples=20, deadline=None)
@given(dt=st.floats(1e-3, 5.0), bad=st.sampled_from(["nan", "inf", "zero", "negative"]))
def test_planner_refuses_every_bad_dt(dt, bad):
    planner = TAWMPlanner(*modules(), **SEARCH)
    values = torch.full((B, 1), dt)
    values[2, 0] = {"nan": float("nan"), "inf": float("inf"), "zero": 0.0, "negative": -dt}[bad]
    with pytest.raises(ValueError, match="dt must be finite and positive"):
        planner(observation(values))


@settings(max_examples=15, deadline=None)
@given(dt=st.floats(0.01, 0.5))
def test_transform_writes_the_dt_the_pendulum_runs_at(dt):
    env = pendulum(FixedDt(dt), max_time=1.0)
    td = env.rollout(1000)
    assert sim_dt(env) == pytest.approx(dt, rel=1e-6)
    assert (td["dt"] == td["dt"][0]).all() and td["dt"][0].item() == pytest.approx(dt, rel=1e-6)
    # as many decisions as one second holds at the float32 Δt it ran at (the one rule)
    assert td.shape[0] == episode_steps(td["dt"][0].item(), 1.0)


# -- arguments of the wrong type or shape ------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, message",
    [
        (
            {"jitter": "0.1"},
            r"jitter must be a real number \(the relative spread.*got '0\.1' \(str\)",
        ),
        ({"jitter": True}, r"jitter must be a real number .*got True \(bool\)"),
        ({"jitter": 0.1, "jitter_bound": "2"}, r"jitter_bound must be a real number .*got '2'"),
        ({"jitter_bound": None}, r"jitter_bound must be a real number .*got None"),
        ({"max_time": "10"}, r"max_time must be a real number \(an episode's length in seconds\)"),
        ({"segment_time": "0.5"}, r"segment_time must be a real number .*got '0\.5' \(str\)"),
        ({"latency": "0.01"}, r"latency must be a number of seconds or a DtSampler, got '0\.01'"),
        ({"latency": 0.01, "initial_action": "0"}, r"initial_action must be a number or a tensor"),
        ({"latency": 0.01, "initial_action": True}, r"initial_action must be .*got True"),
        ({"latency": 0.01, "initial_action": torch.tensor([True])}, r"got a tensor of torch\.bool"),
    ],
)
def test_transform_refuses_arguments_that_are_not_numbers(kwargs, message):
    with pytest.raises(TypeError, match=message):
        VariableDtTransform(FixedDt(0.05), **kwargs)


def test_transform_takes_numbers_of_any_real_type():
    transform = VariableDtTransform(
        FixedDt(0.05), jitter=np.float32(0.1), jitter_bound=2, max_time=np.float64(1.0)
    )
    assert (transform.jitter, transform.jitter_bound, transform.max_time) == pytest.approx(
        (0.1, 2.0, 1.0)
    )


def test_an_initial_action_of_the_wrong_shape_names_both_shapes():
    env = pendulum(FixedDt(0.05), latency=0.01, initial_action=torch.zeros(3))
    with pytest.raises(ValueError, match=r"initial_action has shape \[3\], .* shape \[1\]: pass"):
        env.reset()
    env = pendulum(FixedDt(0.05), latency=0.01, initial_action=torch.full((1,), 0.5))
    assert env.reset()["prev_action"].tolist() == [0.5]
    # batched: one action for every element, or one each
    for shape in ((8,), (2, 8)):
        env = TransformedEnv(
            WaveEnv(batch_size=2, seed=0),
            VariableDtTransform(FixedDt(0.1), latency=0.01, initial_action=torch.full(shape, 0.5)),
        )
        assert (env.reset()["prev_action"] == 0.5).all()
    env = TransformedEnv(
        WaveEnv(batch_size=2, seed=0),
        VariableDtTransform(FixedDt(0.1), latency=0.01, initial_action=torch.zeros(3)),
    )
    with pytest.raises(
        ValueError, match=r"shape \[3\].*tensor of shape \[8\] \(the same .*\[2, 8\]"
    ):
        env.reset()


# -- the PDE envs' actions ----------------------------------------------------------------------
@pytest.mark.parametrize("dtype", [torch.int64, torch.bool])
def test_pde_envs_refuse_an_action_that_is_not_floating_point(dtype):
    env = WaveEnv(batch_size=2, seed=0)
    td = env.reset().set("action", torch.ones(2, env.n_action, dtype=dtype))
    with pytest.raises(
        TypeError, match=rf"WaveEnv: the action must be floating point .*float32\), got {dtype}"
    ):
        env.step(td)
    env.step(td.set("action", torch.ones(2, env.n_action, dtype=torch.float64)))  # floats run


# -- the planner far outside its training range --------------------------------------------------
def test_planner_warns_once_per_dt_outside_its_training_range():
    planner = TAWMPlanner(*modules(), train_dt_range=(0.01, 0.2), **SEARCH)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # inside the range: no warning
        planner(observation(torch.tensor([[0.01], [0.05], [0.2], [0.1]])))
    far = torch.tensor([[1e4], [0.05], [1e4], [0.05]])
    with pytest.warns(
        UserWarning,
        match=r"plans at Δt = 10000 s, outside the model's training range train_dt_range = "
        r"\[0\.01, 0\.2\] s: its predictions there are extrapolation",
    ):
        planner(observation(far))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the same Δt again: reported once
        planner(observation(far))
    with pytest.warns(UserWarning, match=r"Δt = 0\.001, 0\.5 s"):  # only the new ones
        planner(observation(torch.tensor([[1e4], [0.001], [0.5], [0.5]])))
    for bad in (float("inf"), 0.0, -1e4):  # not a time step at all: refused
        with pytest.raises(ValueError, match="dt must be finite and positive"):
            planner(observation(torch.tensor([[0.05], [bad], [0.05], [0.05]])))


def test_planner_checks_the_dt_it_plans_with_and_refuses_a_bad_range():
    # plan_dt plans a 1 ms control step at 0.05 s, inside the range
    planner = TAWMPlanner(*modules(), plan_dt=0.05, train_dt_range=(0.01, 0.2), **SEARCH)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        planner(observation(torch.full((B, 1), 0.001)))
    for bad, error in (((0.2, 0.01), "low <= high"), ((0.01,), "a pair"), ((0.0, 1.0), "positive")):
        with pytest.raises(ValueError, match=error):
            TAWMPlanner(*modules(), train_dt_range=bad, **SEARCH)
    with pytest.raises(TypeError, match="real number of seconds"):
        TAWMPlanner(*modules(), train_dt_range=("0.01", 0.2), **SEARCH)
    fixed = [TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, time_aware=False)]
    fixed += [make_policy_prior(LATENT, ACT, mlp_dim=MLP, time_aware=False)]
    fixed += [make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=2, time_aware=False)]
    with pytest.raises(ValueError, match="modules read none"):
        TAWMPlanner(*fixed, train_dt_range=(0.01, 0.2), **SEARCH)


# -- the loss without the next states' Δt --------------------------------------------------------
def test_loss_without_the_next_dt_names_the_key_the_keys_present_and_the_fix():
    loss = TAWMLoss(*modules(), discount=0.97)
    data = sample(torch.full((B, H, 1), 0.05))
    del data["next", "dt"]
    with pytest.raises(
        KeyError,
        match=r"needs \('next', 'dt'\) in the sample \(the Δt at each next state.*its keys are "
        r"\[.*\('next', 'observation'\).*VariableDtTransform.*loss\.set_keys\(dt=\.\.\.\)",
    ):
        loss(data)
    with pytest.raises(KeyError, match=r"needs 'dt' in the sample \(the span of each transition"):
        loss(sample(torch.full((B, H, 1), 0.05)).exclude("dt"))
    # under another name, set_keys points the loss at it
    loss.set_keys(dt="tau")
    renamed = sample(torch.full((B, H, 1), 0.05)).rename_key_("dt", "tau")
    renamed.rename_key_(("next", "dt"), ("next", "tau"))
    assert set(loss(renamed).keys()) >= {"loss_consistency", "loss_pi"}
    # a loss that reads Δt for its discount only needs no next Δt
    fixed = [TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, time_aware=False)]
    fixed += [make_policy_prior(LATENT, ACT, mlp_dim=MLP, time_aware=False)]
    fixed += [make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=2, time_aware=False)]
    discounting = TAWMLoss(*fixed, discount=0.97, discount_dt_ref=0.05)
    assert set(discounting(data).keys()) >= {"loss_consistency", "loss_pi"}
